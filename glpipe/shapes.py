"""The parts of a scene's [[shapes]] both backends share: the curves' samples in pixel space."""
from __future__ import annotations

import numpy as np


def to_pixels(x, y, view, size):
    """Curve coordinates to pixel coordinates (origin at the image's bottom-left corner)."""
    xmin, ymin, xmax, ymax = view
    width, height = size
    return (np.asarray(x) - xmin) / (xmax - xmin) * width, (np.asarray(y) - ymin) / (ymax - ymin) * height


def explicit_columns(f, view, size) -> tuple[np.ndarray, np.ndarray]:
    """y = f(x) at every pixel column's edges, and where the curve breaks.

    Returns ``y`` (W + 1,) float64, the pixel-space heights at x = 0, 1, ..., W pixels, and
    ``broken`` (W,) bool: the columns where the curve is not one continuous piece, because f is
    not finite at an edge or somewhere inside (a pole such as 1/x at 0, a domain's end such as
    sqrt's), or jumps across a pole between the two edges (1/(x - 0.01)). A broken column is
    drawn by neither backend: joining its edges would draw a line the curve does not have.
    """
    xmin, _, xmax, _ = view
    width, height = size[0], size[1]
    x = xmin + np.arange(width + 1) / width * (xmax - xmin)
    _, y = to_pixels(x, f.evaluate(x=x), view, size)
    y = np.asarray(y, dtype=np.float64)
    broken = ~(np.isfinite(y[:-1]) & np.isfinite(y[1:]))
    # a column is suspect when its ends differ by more than a pixel or its middle is off the chord
    # by more than one; halving it towards the half that changes more finds a pole (the change
    # grows, or f stops being finite) and leaves a continuous piece's change shrinking to nothing
    k = np.flatnonzero(~broken)
    lo, hi, flo, fhi = x[:-1][k], x[1:][k], y[:-1][k], y[1:][k]
    mid_y = to_pixels(0, f.evaluate(x=(lo + hi) / 2), view, size)[1]
    jump = np.abs(fhi - flo)
    suspect = (jump > 1.0) | ~(np.abs(mid_y - (flo + fhi) / 2) <= 1.0)
    k, lo, hi, flo, fhi, jump = k[suspect], lo[suspect], hi[suspect], flo[suspect], fhi[suspect], jump[suspect]
    pole = np.zeros(len(k), dtype=bool)
    # once a pole is found its ends may be infinite: inf - inf is NaN, which is no longer tested
    with np.errstate(invalid="ignore"):
        for _ in range(64 if len(k) else 0):  # enough halvings to reach float64's resolution of any column
            mid = (lo + hi) / 2
            fm = np.asarray(to_pixels(0, f.evaluate(x=mid), view, size)[1], dtype=np.float64)
            pole |= ~np.isfinite(fm)
            left = np.abs(fm - flo) >= np.abs(fhi - fm)
            hi, fhi = np.where(left, mid, hi), np.where(left, fm, fhi)
            lo, flo = np.where(left, lo, mid), np.where(left, flo, fm)
        pole |= ~(np.abs(fhi - flo) <= np.maximum(2 * jump, 1.0))
    broken[k[pole]] = True
    return y, broken


def explicit_points(f, view, size) -> np.ndarray:
    """(n, 2) pixel-space points of y = f(x), joined in order by GL_LINE_STRIP: the curve's height
    at every pixel column's edges, with the strip broken at each broken column of
    :func:`explicit_columns`.

    A break between two ends that both lie off the image (beyond a pixel above or below it, as at
    most poles) is a detour around the outside of the image, which draws nothing. Any other break
    is a row of NaN, which the strip has to be split at.
    """
    width, height = size[0], size[1]
    y, broken = explicit_columns(f, view, size)
    x = np.arange(width + 1, dtype=np.float64)  # the column edges, in pixels
    far = 4.0 * (width + height) + 16.0           # well outside the image on every side

    def level(v):
        return -far if v < -1.0 else (height + far if v > height + 1.0 else None)

    cuts = np.flatnonzero(broken)
    out = []
    # the pieces of the curve: samples joined by unbroken columns (a non-finite sample is alone)
    for first, last in zip([0, *(cuts + 1)], [*cuts, width]):
        if not np.isfinite(y[first]):
            continue
        if out:
            (ax, ay), (bx, by) = out[-1], (x[first], y[first])
            la, lb = level(ay), level(by)
            if la is not None and lb is not None:
                out += [(ax, la)] + ([(-far, la), (-far, lb)] if la != lb else []) + [(bx, lb)]
            else:
                out.append((np.nan, np.nan))
        out += [(x[j], y[j]) for j in range(first, last + 1)]
    return np.array(out, dtype=np.float64).reshape(-1, 2)


def parametric_points(x, y, t_range, view, size, max_step: float = 0.5) -> np.ndarray:
    """(n, 2) pixel-space points of (x(t), y(t)), t0 <= t <= t1, with adaptive steps: an interval
    whose ends land more than ``max_step`` pixels apart is halved until they do not."""
    t = np.linspace(t_range[0], t_range[1], 65)
    for _ in range(24):
        px, py = to_pixels(x.evaluate(t=t), y.evaluate(t=t), view, size)
        gaps = np.hypot(np.diff(px), np.diff(py))
        split = ~(gaps <= max_step) & np.isfinite(gaps)
        if not split.any():
            break
        t = np.sort(np.concatenate([t, 0.5 * (t[:-1][split] + t[1:][split])]))
    px, py = to_pixels(x.evaluate(t=t), y.evaluate(t=t), view, size)
    return np.stack([px, py], axis=1)


def circle_expression(shape) -> str:
    """A circle as the implicit F = (x - cx)^2 + (y - cy)^2 - r^2 over pixel indices (drawn under
    ``pixel_index_view``): OpenGL has no circle primitive, so the GPU draws this implicit curve,
    which the reference's midpoint circle matches within one pixel."""
    cx, cy = shape.center
    return f"(x - {cx})^2 + (y - {cy})^2 - {shape.radius}^2"


def pixel_index_view(size) -> tuple:
    """The view under which pixel (i, j)'s centre has curve coordinates (i, j)."""
    width, height = size
    return (-0.5, -0.5, width - 0.5, height - 0.5)
