"""The seed's polygon algorithms: scanline fill and flood fill (and, from glpipe/triangulate.py,
convexity and triangulation, which the GPU path uses too).

Polygons are (n, 2) float vertex lists in pixel units, GL's window convention (origin at the
bottom-left corner of the image, y up); pixel (i, j) covers [i, i+1) x [j, j+1) and is filled
when its centre (i + 1/2, j + 1/2) is inside, with GL's rule for centres exactly on an edge
(left and bottom edges own them), so a fill equals the polygon's triangles drawn by GL.
Masks are (H, W) bool in GL row order (row 0 at the bottom).
"""
from __future__ import annotations

import numpy as np

from ..triangulate import (_cross, is_convex, is_simple, signed_area, triangulate_ear_clipping,  # noqa: F401
                           triangulate_fan)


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
