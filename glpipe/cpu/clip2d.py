"""2D clipping against a window [xmin, ymin, xmax, ymax]: the seed's Cohen-Sutherland for lines
and for convex polygons, and Sutherland-Hodgman. Points are (x, y) floats."""
from __future__ import annotations

import numpy as np

# the seed's outcode bits: 1 y < ymin, 2 y > ymax, 3 x > xmax, 4 x < xmin
BELOW, ABOVE, RIGHT, LEFT = 1, 2, 4, 8


def outcode(x: float, y: float, window) -> int:
    xmin, ymin, xmax, ymax = window
    return (BELOW if y < ymin else 0) | (ABOVE if y > ymax else 0) | (RIGHT if x > xmax else 0) | (LEFT if x < xmin else 0)


def _leftmost_bit(code: int) -> int:
    """The boundary the seed clips first: the leftmost (highest) non-zero bit of the code."""
    for bit in (LEFT, RIGHT, ABOVE, BELOW):
        if code & bit:
            return bit
    return 0


def _intersect(p, q, bit: int, window):
    """Where segment p-q meets the window boundary of ``bit``."""
    xmin, ymin, xmax, ymax = window
    (x0, y0), (x1, y1) = p, q
    if bit in (LEFT, RIGHT):
        x = xmin if bit == LEFT else xmax
        return (x, y0 + (y1 - y0) * (x - x0) / (x1 - x0))
    y = ymin if bit == BELOW else ymax
    return (x0 + (x1 - x0) * (y - y0) / (y1 - y0), y)


def cohen_sutherland(p0, p1, window):
    """The seed's C-S-Clip for a segment: ((x0, y0), (x1, y1)) inside the window, or None.

    Both codes zero: draw it. Codes sharing a bit: both ends beyond one boundary, reject. Else
    cut the end that is outside at the boundary of its code's leftmost bit, and try again.
    """
    p0, p1 = tuple(map(float, p0)), tuple(map(float, p1))
    while True:
        c0, c1 = outcode(*p0, window), outcode(*p1, window)
        if c0 & c1:
            return None
        if not (c0 | c1):
            return p0, p1
        if c0:
            p0 = _intersect(p0, p1, _leftmost_bit(c0), window)
        else:
            p1 = _intersect(p0, p1, _leftmost_bit(c1), window)


def sutherland_hodgman(polygon, window) -> list:
    """Clip a polygon by each window boundary in turn; returns the vertex list (maybe empty)."""
    points = [tuple(map(float, p)) for p in polygon]
    for bit in (LEFT, RIGHT, BELOW, ABOVE):
        if not points:
            break
        out = []
        for k, current in enumerate(points):
            previous = points[k - 1]
            inside_now = not (outcode(*current, window) & bit)
            inside_before = not (outcode(*previous, window) & bit)
            if inside_now != inside_before:
                out.append(_intersect(previous, current, bit, window))
            if inside_now:
                out.append(current)
        points = out
    return points


def cohen_sutherland_polygon(polygon, window) -> list:
    """The seed's Cohen-Sutherland variant for convex polygons.

    All codes share a bit: nothing is left. All codes zero: the polygon is inside. Otherwise
    the boundary of the leftmost bit of the first outside vertex's code is taken, and every
    vertex beyond it is replaced by the points where its edges cross that boundary (P_{i-1,i}
    and P_{i,i+1}; where a neighbour is beyond it too there is no crossing and the neighbour
    stays, as the seed says), and the polygon is clipped again. All vertices beyond the boundary
    go at once: replacing one at a time can chase a window corner forever, each new point just
    outside the next boundary.
    """
    points = [tuple(map(float, p)) for p in polygon]
    for _ in range(8):  # each pass clears one boundary for good, and there are four
        if not points:
            return []
        codes = [outcode(*p, window) for p in points]
        common = codes[0]
        for c in codes[1:]:
            common &= c
        if common:
            return []
        if not any(codes):
            return points
        bit = _leftmost_bit(next(c for c in codes if c))
        out = []
        n = len(points)
        for i, here in enumerate(points):
            if not codes[i] & bit:
                out.append(here)
                continue
            before, after = points[i - 1], points[(i + 1) % n]
            if not codes[i - 1] & bit:
                out.append(_intersect(before, here, bit, window))   # P_{i-1,i}
            if not codes[(i + 1) % n] & bit:
                out.append(_intersect(here, after, bit, window))    # P_{i,i+1}
        points = out
    return points


def same_polygon(a, b, tolerance: float = 1e-9) -> bool:
    """True when two vertex lists describe the same polygon (up to rotation and repeated points)."""
    def clean(points):
        out = []
        for p in points:
            if not out or max(abs(p[0] - out[-1][0]), abs(p[1] - out[-1][1])) > tolerance:
                out.append(p)
        if len(out) > 1 and max(abs(out[0][0] - out[-1][0]), abs(out[0][1] - out[-1][1])) <= tolerance:
            out.pop()
        return np.array(out, dtype=np.float64).reshape(-1, 2)
    pa, pb = clean(a), clean(b)
    if len(pa) != len(pb):
        return False
    if len(pa) == 0:
        return True
    for shift in range(len(pb)):
        if np.abs(pa - np.roll(pb, shift, axis=0)).max() <= tolerance:
            return True
    return False
