"""The seed's line and circle algorithms, in their textbook forms.

Coordinates are integer pixel indices (i, j) with (0, 0) the bottom-left pixel and j growing
upwards (GL's window convention); a pixel's centre is at (i + 1/2, j + 1/2). Every function
returns an (n, 2) int64 array of the pixels it plots, in drawing order.
"""
from __future__ import annotations

import numpy as np


def dda(x1: int, y1: int, x2: int, y2: int) -> np.ndarray:
    """The seed's floating-point line: step one pixel along the major axis, y += slope, Round(y).

    The seed states it for x1 < x2 and |slope| <= 1; the other octants swap the axes or the ends.
    Round is round half up: floor(y + 1/2).
    """
    steep = abs(y2 - y1) > abs(x2 - x1)
    if steep:  # step along y instead
        x1, y1, x2, y2 = y1, x1, y2, x2
    if x1 > x2:
        x1, y1, x2, y2 = x2, y2, x1, y1
    dx, dy = x2 - x1, y2 - y1
    slope = dy / dx if dx else 0.0
    points = []
    y = float(y1)
    for x in range(x1, x2 + 1):
        rounded = int(np.floor(y + 0.5))
        points.append((rounded, x) if steep else (x, rounded))
        y += slope
    return np.array(points, dtype=np.int64).reshape(-1, 2)


def bresenham(x1: int, y1: int, x2: int, y2: int) -> np.ndarray:
    """The midpoint (Bresenham) line in all eight octants, with integer arithmetic only.

    The seed's decision variable d = 2((x + 1) dy - (y + 1/2) dx + c), kept as an integer and
    updated incrementally: d < 0 steps east (along the major axis), else north-east (both axes).
    The other octants are the first one with the axes swapped and the steps' signs flipped.
    Answering the seed's question: yes, it needs no floating point at all.
    """
    dx, dy = abs(x2 - x1), abs(y2 - y1)
    sx, sy = (1 if x2 >= x1 else -1), (1 if y2 >= y1 else -1)
    steep = dy > dx
    if steep:
        dx, dy = dy, dx
    d = 2 * dy - dx          # d at the first midpoint, (1, 1/2) from the start, times 2
    east, north_east = 2 * dy, 2 * (dy - dx)
    x, y = x1, y1
    points = [(x, y)]
    for _ in range(dx):
        if d < 0:
            d += east
        else:
            d += north_east
            if steep:
                x += sx
            else:
                y += sy
        if steep:
            y += sy
        else:
            x += sx
        points.append((x, y))
    return np.array(points, dtype=np.int64)


def midpoint_circle(cx: int, cy: int, r: int) -> np.ndarray:
    """The implicit circle F = x^2 + y^2 - r^2 by the midpoint rule, integers only, 8-way symmetric.

    In the octant from (0, r) to x = y, step x by one and keep y while F at the midpoint
    (x + 1, y - 1/2) is negative (inside), else step y down too.
    """
    x, y = 0, r
    d = 1 - r  # F(1, r - 1/2) with the constant 1/4 dropped: integers stay exact
    octant = []
    while x <= y:
        octant.append((x, y))
        if d < 0:
            d += 2 * x + 3
        else:
            d += 2 * (x - y) + 5
            y -= 1
        x += 1
    points = []
    for x, y in octant:
        for px, py in ((x, y), (y, x), (-x, y), (-y, x), (x, -y), (y, -x), (-x, -y), (-y, -x)):
            points.append((cx + px, cy + py))
    return np.unique(np.array(points, dtype=np.int64), axis=0)


def plot(points: np.ndarray, size) -> np.ndarray:
    """(H, W) bool in GL row order: the pixels of ``points`` that fall inside the image."""
    width, height = size
    mask = np.zeros((height, width), dtype=bool)
    p = np.asarray(points, dtype=np.int64).reshape(-1, 2)
    inside = (p[:, 0] >= 0) & (p[:, 0] < width) & (p[:, 1] >= 0) & (p[:, 1] < height)
    mask[p[inside, 1], p[inside, 0]] = True
    return mask
