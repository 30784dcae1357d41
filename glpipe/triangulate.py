"""Polygon geometry both backends use: orientation, simplicity, convexity and the seed's
triangulations (a fan for convex polygons, ear clipping for any simple one).

Polygons are (n, 2) float vertex lists.
"""
from __future__ import annotations

import numpy as np

from .errors import GlpipeError


def signed_area(polygon) -> float:
    """Twice the signed area (shoelace): positive for counter-clockwise vertices."""
    p = np.asarray(polygon, dtype=np.float64)
    return float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def is_convex(polygon) -> bool:
    """The seed's definition, for a simple polygon: every segment between two of its points stays
    inside, which holds exactly when every turn along the boundary goes the same way."""
    p = np.asarray(polygon, dtype=np.float64)
    n = len(p)
    if n < 3 or not is_simple(p):
        return False
    turns = [_cross(p[k - 1], p[k], p[(k + 1) % n]) for k in range(n)]
    return all(t >= 0 for t in turns) or all(t <= 0 for t in turns)


def _segments_cross(a, b, c, d) -> bool:
    """Do the closed segments a-b and c-d share a point?"""
    d1, d2, d3, d4 = _cross(c, d, a), _cross(c, d, b), _cross(a, b, c), _cross(a, b, d)
    if ((d1 > 0 and d2 < 0) or (d1 < 0 and d2 > 0)) and ((d3 > 0 and d4 < 0) or (d3 < 0 and d4 > 0)):
        return True

    def on(p, q, r):  # r on segment p-q, given collinear
        return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])

    return (d1 == 0 and on(c, d, a)) or (d2 == 0 and on(c, d, b)) or (d3 == 0 and on(a, b, c)) or (d4 == 0 and on(a, b, d))


def is_simple(polygon) -> bool:
    """No two non-adjacent edges meet (O(n^2); polygons in scenes are small)."""
    p = np.asarray(polygon, dtype=np.float64)
    n = len(p)
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue
            if _segments_cross(p[i], p[(i + 1) % n], p[j], p[(j + 1) % n]):
                return False
    return True


def triangulate_fan(polygon) -> np.ndarray:
    """(n - 2, 3) vertex indices: a convex polygon as a fan from its first vertex."""
    n = len(polygon)
    return np.stack([np.zeros(n - 2, dtype=np.int64), np.arange(1, n - 1), np.arange(2, n)], axis=1)


def triangulate_ear_clipping(polygon) -> np.ndarray:
    """(n - 2, 3) vertex indices of any simple polygon, counter-clockwise, by clipping ears.

    An ear is a convex corner whose triangle holds no other vertex; cutting it off leaves a
    simple polygon with one vertex fewer, so the loop always ends.
    """
    p = np.asarray(polygon, dtype=np.float64)
    n = len(p)
    if n < 3:
        raise GlpipeError(f"a polygon needs at least 3 points, got {n}")
    if not is_simple(p):
        raise GlpipeError("the polygon intersects itself: expected a simple polygon for triangulation")
    order = list(range(n)) if signed_area(p) > 0 else list(range(n))[::-1]
    triangles = []
    guard = 0
    while len(order) > 3:
        m = len(order)
        for k in range(m):
            a, b, c = order[k - 1], order[k], order[(k + 1) % m]
            if _cross(p[a], p[b], p[c]) <= 0:
                continue  # a reflex (or flat) corner is no ear
            inside = False
            for v in order:
                if v in (a, b, c):
                    continue
                if _cross(p[a], p[b], p[v]) >= 0 and _cross(p[b], p[c], p[v]) >= 0 and _cross(p[c], p[a], p[v]) >= 0:
                    inside = True
                    break
            if not inside:
                triangles.append((a, b, c))
                order.pop(k)
                break
        else:
            guard += 1
            if guard > 2:  # only collinear corners are left: drop one
                order.pop(0)
    triangles.append(tuple(order))
    return np.array(triangles, dtype=np.int64)
