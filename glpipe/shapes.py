"""The parts of a scene's [[shapes]] both backends share."""
from __future__ import annotations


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
