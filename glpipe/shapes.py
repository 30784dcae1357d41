"""The parts of a scene's [[shapes]] both backends share: the curves' samples in pixel space."""
from __future__ import annotations

import numpy as np


def to_pixels(x, y, view, size):
    """Curve coordinates to pixel coordinates (origin at the image's bottom-left corner)."""
    xmin, ymin, xmax, ymax = view
    width, height = size
    return (np.asarray(x) - xmin) / (xmax - xmin) * width, (np.asarray(y) - ymin) / (ymax - ymin) * height


def explicit_points(f, view, size) -> np.ndarray:
    """(W + 1, 2) pixel-space points of y = f(x) at every pixel column's edges."""
    xmin, _, xmax, _ = view
    width = size[0]
    x = xmin + np.arange(width + 1) / width * (xmax - xmin)
    px, py = to_pixels(x, f.evaluate(x=x), view, size)
    return np.stack([px, py], axis=1)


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
