"""The reference's [[shapes]]: each drawn with the seed's algorithm into the colour buffer,
clipped first to the scene's [clip] window when it has one."""
from __future__ import annotations

import numpy as np

from ..expressions import parse
from . import clip2d, curves, lines, polygons
from .state import float_to_unorm8


def window_mask(window, size) -> np.ndarray:
    """(H, W) bool: the pixels of a [xmin, ymin, xmax, ymax] window (all of them for None)."""
    width, height = size
    mask = np.zeros((height, width), dtype=bool)
    xmin, ymin, xmax, ymax = window if window is not None else (0, 0, width, height)
    mask[max(ymin, 0):max(ymax, 0), max(xmin, 0):max(xmax, 0)] = True
    return mask


def shape_mask(shape, size, clip=None) -> np.ndarray:
    """(H, W) bool, GL row order: the pixels the shape's algorithm sets, after clipping."""
    window = clip.window if clip is not None else None
    if shape.type in ("line", "polyline"):
        draw = lines.bresenham if shape.algorithm == "bresenham" else lines.dda
        mask = np.zeros((size[1], size[0]), dtype=bool)
        points = [tuple(int(v) for v in p) for p in shape.points]
        for a, b in zip(points[:-1], points[1:]):
            if window is not None:
                # Cohen-Sutherland decides whether the segment can touch the window (grown by a
                # pixel: the line's pixels lie up to half a pixel off the segment). The clipped
                # ends are not redrawn from: rounded back onto whole pixels they start a different
                # line, up to tens of pixels off the unclipped one. GL clips by the scissor, which
                # keeps the unclipped line's own pixels inside the window, and so does this.
                xmin, ymin, xmax, ymax = window
                if clip2d.cohen_sutherland(a, b, (xmin - 1, ymin - 1, xmax, ymax)) is None:
                    continue
            mask |= lines.plot(draw(*a, *b), size)
        return mask & window_mask(window, size)
    if shape.type == "polygon":
        points = [tuple(map(float, p)) for p in shape.points]
        if window is not None:
            clipper = clip2d.sutherland_hodgman if clip.algorithm == "sutherland-hodgman" else clip2d.cohen_sutherland_polygon
            points = clipper(points, window)
            if len(points) < 3:
                return np.zeros((size[1], size[0]), dtype=bool)
        return polygons.scanline_fill(np.array(points, dtype=np.float64), size, shape.fill)
    if shape.type == "circle":
        mask = lines.plot(lines.midpoint_circle(*shape.center, shape.radius), size)
    elif shape.type == "explicit":
        mask = curves.explicit(parse(shape.expression, allowed=("x",)), shape.view, size)
    elif shape.type == "parametric":
        mask = curves.parametric(parse(shape.expression_x, allowed=("t",)), parse(shape.expression_y, allowed=("t",)),
                                 shape.t_range, shape.view, size)
    else:
        curve = curves.implicit_distance if shape.method == "distance" else curves.implicit
        mask = curve(parse(shape.expression, allowed=("x", "y")), shape.view, size)
    # a curve has no geometry to cut: the window keeps its pixels inside
    return mask & window_mask(window, size)


def draw_shape(shape, color: np.ndarray, size, clip=None) -> np.ndarray:
    """Draw one shape over ``color`` ((H, W, 4) uint8, GL row order), no depth test; returns the
    (H, W) bool mask of the pixels it set."""
    if shape.type == "partition":
        # the seed's partition of the plane: F > 0, F < 0 and the curve F = 0 between them
        part = curves.partition(parse(shape.expression, allowed=("x", "y")), shape.view, size)
        inside = window_mask(clip.window if clip is not None else None, size)
        for value, rgba in ((1, shape.positive_color), (-1, shape.negative_color), (0, shape.color)):
            color[(part == value) & inside] = float_to_unorm8(np.asarray(rgba, dtype=np.float32))
        return inside
    mask = shape_mask(shape, size, clip)
    color[mask] = float_to_unorm8(np.asarray(shape.color, dtype=np.float32))
    return mask
