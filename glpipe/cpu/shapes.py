"""The reference's [[shapes]]: each drawn with the seed's algorithm into the colour buffer."""
from __future__ import annotations

import numpy as np

from ..expressions import parse
from . import curves, lines, polygons
from .state import float_to_unorm8


def shape_mask(shape, size) -> np.ndarray:
    """(H, W) bool, GL row order: the pixels the shape's algorithm sets."""
    if shape.type in ("line", "polyline"):
        draw = lines.bresenham if shape.algorithm == "bresenham" else lines.dda
        mask = np.zeros((size[1], size[0]), dtype=bool)
        points = [tuple(int(v) for v in p) for p in shape.points]
        for a, b in zip(points[:-1], points[1:]):
            mask |= lines.plot(draw(*a, *b), size)
        return mask
    if shape.type == "polygon":
        return polygons.scanline_fill(np.array(shape.points, dtype=np.float64), size, shape.fill)
    if shape.type == "circle":
        return lines.plot(lines.midpoint_circle(*shape.center, shape.radius), size)
    return curves.implicit(parse(shape.expression, allowed=("x", "y")), shape.view, size)


def draw_shapes(shapes, color: np.ndarray, size) -> None:
    """Draw ``shapes`` in order over ``color`` ((H, W, 4) uint8, GL row order), no depth test."""
    for shape in shapes:
        mask = shape_mask(shape, size)
        color[mask] = float_to_unorm8(np.asarray(shape.color, dtype=np.float32))

