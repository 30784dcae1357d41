"""The seed's polygon algorithms: convexity, triangulation, scanline fill and flood fill.

Polygons are (n, 2) float vertex lists in pixel units, GL's window convention (origin at the
bottom-left corner of the image, y up); pixel (i, j) covers [i, i+1) x [j, j+1) and is filled
when its centre (i + 1/2, j + 1/2) is inside, with GL's rule for centres exactly on an edge
(left and bottom edges own them), so a fill equals the polygon's triangles drawn by GL.
Masks are (H, W) bool in GL row order (row 0 at the bottom).
"""
from __future__ import annotations

import numpy as np

from ..errors import GlpipeError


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


def scanline_fill(polygons, size, rule: str = "even-odd") -> np.ndarray:
    """The seed's scanline algorithm: on each row of pixel centres, the crossings with the
    boundary switch in and out of the shape. ``polygons`` is one vertex list or several
    (contours of one shape); ``rule`` is "even-odd" or "non-zero" (winding number)."""
    width, height = size
    contours = [np.asarray(polygons, dtype=np.float64)] if np.ndim(polygons[0]) == 1 else \
        [np.asarray(c, dtype=np.float64) for c in polygons]
    mask = np.zeros((height, width), dtype=bool)
    edges = []
    for c in contours:
        for k in range(len(c)):
            a, b = c[k], c[(k + 1) % len(c)]
            if a[1] != b[1]:
                edges.append((a, b))
    centres_x = np.arange(width) + 0.5
    for j in range(height):
        y = j + 0.5
        crossings = []
        for a, b in edges:
            low, high = (a, b) if a[1] < b[1] else (b, a)
            # half-open in y: an edge owns the rows from its bottom up to (not including) its top
            if low[1] <= y < high[1]:
                x = low[0] + (y - low[1]) * (high[0] - low[0]) / (high[1] - low[1])
                crossings.append((x, 1 if b[1] > a[1] else -1))
        if not crossings:
            continue
        crossings.sort()
        xs = np.array([c[0] for c in crossings])
        # the winding (or crossing count) to the left of each pixel centre; a centre exactly on
        # a crossing counts as right of it: left edges own their centres, right edges do not
        passed = np.searchsorted(xs, centres_x, side="right")
        if rule == "even-odd":
            mask[j] = passed % 2 == 1
        else:
            winding = np.concatenate([[0], np.cumsum([c[1] for c in crossings])])
            mask[j] = winding[passed] != 0
    return mask


def flood_fill(region: np.ndarray, seed, connectivity: int = 4) -> np.ndarray:
    """Fill from ``seed`` = (i, j) through the connected True pixels of ``region`` (H, W) bool.

    Iterative, span by span: a stack of seeds, each grown left and right along its row, the rows
    above and below searched for new spans (with the corners too for 8-connectivity). No
    recursion, so no recursion limit, whatever the size of the region.
    """
    height, width = region.shape
    filled = np.zeros_like(region, dtype=bool)
    i0, j0 = seed
    if not (0 <= i0 < width and 0 <= j0 < height) or not region[j0, i0]:
        return filled
    reach = 1 if connectivity == 8 else 0
    stack = [(i0, j0)]
    while stack:
        i, j = stack.pop()
        if filled[j, i] or not region[j, i]:
            continue
        row = region[j]
        left = i
        while left > 0 and row[left - 1] and not filled[j, left - 1]:
            left -= 1
        right = i
        while right < width - 1 and row[right + 1] and not filled[j, right + 1]:
            right += 1
        filled[j, left:right + 1] = True
        for nj in (j - 1, j + 1):
            if not 0 <= nj < height:
                continue
            lo, hi = max(left - reach, 0), min(right + reach, width - 1)
            candidates = region[nj, lo:hi + 1] & ~filled[nj, lo:hi + 1]
            # one seed per run of candidates
            starts = np.flatnonzero(candidates & ~np.r_[False, candidates[:-1]])
            stack.extend((lo + int(s), nj) for s in starts)
    return filled
