"""The seed's curves: explicit y = f(x), parametric (x(t), y(t)) and implicit F(x, y) = 0.

Curves are given by glpipe.expressions and drawn into pixel masks, in GL's window convention
(pixel (i, j) covers [i, i+1) x [j, j+1), row 0 at the bottom). ``view`` maps the curve's
coordinates onto the image: (xmin, ymin, xmax, ymax) in curve units covers the whole image.
"""
from __future__ import annotations

import numpy as np

from ..expressions import Expression
from ..shapes import explicit_columns, parametric_points


def _from_pixels(px, py, view, size):
    xmin, ymin, xmax, ymax = view
    width, height = size
    return xmin + np.asarray(px) / width * (xmax - xmin), ymin + np.asarray(py) / height * (ymax - ymin)


def _mark(mask, px, py):
    height, width = mask.shape
    i, j = np.floor(px).astype(np.int64), np.floor(py).astype(np.int64)
    keep = np.isfinite(px) & np.isfinite(py) & (i >= 0) & (i < width) & (j >= 0) & (j < height)
    mask[j[keep], i[keep]] = True


def explicit(f: Expression, view, size) -> np.ndarray:
    """y = f(x) without gaps: each pixel column is filled between the curve's heights at the
    column's two edges, so where the curve is steep it steps along its local major axis, as a
    line does, and where it is gentle it takes one pixel per column. A column where the curve
    breaks (not finite, or a pole inside: glpipe.shapes.explicit_columns) is left empty."""
    width, height = size
    mask = np.zeros((height, width), dtype=bool)
    y_px, broken = explicit_columns(f, view, size)
    for i in np.flatnonzero(~broken):
        low, high = sorted((y_px[i], y_px[i + 1]))
        # the rows the heights [low, high) cross: a height exactly on a row's lower edge belongs
        # to the next column, whose range starts there (GL's line rule draws it once, there too)
        top = np.floor(high) if high == low else np.ceil(high) - 1
        j0, j1 = max(int(np.floor(low)), 0), min(int(top), height - 1)
        if j0 <= j1:
            mask[j0:j1 + 1, i] = True
    return mask


def parametric(x: Expression, y: Expression, t_range, view, size, max_step: float = 0.5) -> np.ndarray:
    """(x(t), y(t)) for t in [t0, t1]: the pixels of adaptively spaced samples (no two more than
    ``max_step`` pixels apart), so the curve has no gaps where it is fast and no wasted samples
    where it is slow."""
    width, height = size
    mask = np.zeros((height, width), dtype=bool)
    points = parametric_points(x, y, t_range, view, size, max_step)
    _mark(mask, points[:, 0], points[:, 1])
    return mask


def implicit_field(F: Expression, view, size) -> np.ndarray:
    """(H, W) F at the pixel centres."""
    width, height = size
    i, j = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    x, y = _from_pixels(i, j, view, size)
    return F.evaluate(x=x, y=y)


def implicit(F: Expression, view, size) -> np.ndarray:
    """F(x, y) = 0 by sign changes: a pixel is on the curve when F at its centre and at a right or
    upper neighbour's centre have different signs (or F is exactly 0 there)."""
    f = implicit_field(F, view, size)
    sign = np.sign(f)
    mask = sign == 0
    horizontal = sign[:, :-1] * sign[:, 1:] < 0
    vertical = sign[:-1, :] * sign[1:, :] < 0
    mask[:, :-1] |= horizontal
    mask[:-1, :] |= vertical
    return mask


def implicit_distance(F: Expression, view, size) -> np.ndarray:
    """F(x, y) = 0 as a one-pixel curve by distance: a pixel is on it when |F| / |grad F|, the
    first-order distance from its centre to the curve, is below half a pixel. The gradient is
    F's central difference over one pixel in each direction."""
    width, height = size
    xmin, ymin, xmax, ymax = view
    hx, hy = (xmax - xmin) / width, (ymax - ymin) / height
    i, j = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    x, y = _from_pixels(i, j, view, size)
    f = F.evaluate(x=x, y=y)
    # the gradient in pixel units: F's change over one pixel
    gx = (F.evaluate(x=x + hx, y=y) - F.evaluate(x=x - hx, y=y)) / 2
    gy = (F.evaluate(x=x, y=y + hy) - F.evaluate(x=x, y=y - hy)) / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        distance = np.abs(f) / np.hypot(gx, gy)
    return distance < 0.5


def partition(F: Expression, view, size) -> np.ndarray:
    """The seed's partition of the plane: (H, W) int8, +1 where F > 0, -1 where F < 0, 0 on the curve."""
    f = implicit_field(F, view, size)
    out = np.sign(f).astype(np.int8)
    out[implicit(F, view, size)] = 0
    return out
