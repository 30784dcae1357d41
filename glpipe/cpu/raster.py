"""Viewport transform, triangle setup, culling and rasterization (spec 13.8, 14.6).

The rules are those of the implementation the GPU path runs on (measured against llvmpipe):

- window coordinates in float32: ``x_w = fma(x_c * (1/w), W/2, X0 + W/2)`` (one rounding);
- vertices snapped to SUBPIXEL_BITS fractional bits, round half to even;
- edge functions evaluated exactly, in integers, at pixel centres (x + 1/2, y + 1/2);
- a centre exactly on an edge belongs to the triangle when, with the triangle made
  counter-clockwise in GL's y-up window, the edge a->b has ``dy < 0`` or ``dy == 0 and dx > 0``;
- a triangle whose snapped area is zero draws nothing.

Snapped coordinates are integers in 1/256 pixel with the origin at the centre of pixel (0, 0):
``X = rint(x_w * 256) - 128``, so the centre of pixel (i, j) is (256 i, 256 j).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernels
from .state import SUBPIXEL_BITS, RasterState, Viewport

ONE = 1 << SUBPIXEL_BITS
HALF = ONE >> 1
# fragments generated per rasterization batch: bounds the memory of huge triangles
BATCH_FRAGMENTS = 1 << 22


def viewport_transform(clip: np.ndarray, viewport: Viewport) -> np.ndarray:
    """(n, 4) float32 clip coordinates -> (n, 3) float32 window coordinates (spec 13.8.1).

    The perspective divide multiplies by the float32 reciprocal of w, as the GPU does; the scale
    and offset are one fused multiply-add, formed exactly in float64 and rounded once to float32.
    """
    clip = np.asarray(clip, dtype=np.float32)
    half = np.array([viewport.width / 2, viewport.height / 2, (viewport.depth_far - viewport.depth_near) / 2], dtype=np.float32)
    centre = np.array([viewport.x + viewport.width / 2, viewport.y + viewport.height / 2,
                       (viewport.depth_near + viewport.depth_far) / 2], dtype=np.float32)
    if kernels.enabled() and clip.ndim == 2:
        return kernels.get().viewport_transform(clip, half, centre)
    inv_w = np.float32(1.0) / clip[:, 3]
    ndc = clip[:, :3] * inv_w[:, None]
    return (ndc.astype(np.float64) * half.astype(np.float64) + centre.astype(np.float64)).astype(np.float32)


def snap(window_xy: np.ndarray) -> np.ndarray:
    """Window x or y (float32) to sub-pixel integers relative to pixel centres (round half to even)."""
    return np.rint(window_xy.astype(np.float64) * ONE).astype(np.int64) - HALF


@dataclass
class Triangles:
    """Triangles after setup, counter-clockwise in window space.

    X, Y    : (m, 3) int64    snapped vertex positions (centre of pixel (i, j) = (256 i, 256 j))
    window  : (m, 3, 3) float32 unsnapped window coordinates, in SUBMITTED vertex order
    corner  : (m, 3) int64    which input corner each vertex is (setup may swap two of them)
    index   : (m,) int64      input triangle index of each
    area2   : (m,) int64      twice the snapped area (> 0)
    front   : (m,) bool       front-facing (for gl_FrontFacing and culling)
    """

    X: np.ndarray
    Y: np.ndarray
    window: np.ndarray
    corner: np.ndarray
    index: np.ndarray
    area2: np.ndarray
    front: np.ndarray

    def __len__(self) -> int:
        return len(self.index)


def edge(Xa, Ya, Xb, Yb, Px, Py):
    """Edge function E_ab(P) = (b - a) x (P - a): positive inside a counter-clockwise triangle."""
    return (Xb - Xa) * (Py - Ya) - (Yb - Ya) * (Px - Xa)


def setup_triangles(window: np.ndarray, raster: RasterState) -> Triangles:
    """(m, 3, 3) window coordinates -> oriented, culled :class:`Triangles` (spec 14.6.1)."""
    m = len(window)
    return setup_indexed(window.reshape(3 * m, 3), np.arange(3 * m, dtype=np.int64).reshape(m, 3), raster)


def setup_indexed(window: np.ndarray, faces: np.ndarray, raster: RasterState) -> Triangles:
    """:func:`setup_triangles` of triangles given as (m, 3) indices of (n, 3) window vertices:
    each vertex is snapped once, however many triangles share it."""
    with np.errstate(invalid="ignore"):  # a vertex no triangle uses may be anything, even NaN
        Xv = snap(window[:, 0])
        Yv = snap(window[:, 1])
    if kernels.enabled():
        culled = raster.cull_face if raster.cull_enabled else None
        index, X, Y, corner, area2, front = kernels.get().setup_triangles(
            Xv, Yv, *fragment_arrays(faces), raster.front_face == "ccw", culled in ("front", "front_and_back"),
            culled in ("back", "front_and_back"))
        return Triangles(X, Y, np.take(window, np.take(faces, index, axis=0), axis=0), corner, index, area2, front)
    X, Y = Xv[faces], Yv[faces]
    area2 = edge(X[:, 0], Y[:, 0], X[:, 1], Y[:, 1], X[:, 2], Y[:, 2])
    # GL: the polygon is front-facing when its window-space area has the sign glFrontFace asks for
    ccw = area2 > 0
    front = ccw if raster.front_face == "ccw" else ~ccw
    keep = area2 != 0
    if raster.cull_enabled:
        if raster.cull_face == "back":
            keep &= front
        elif raster.cull_face == "front":
            keep &= ~front
        else:  # front_and_back
            keep &= False
    index = np.flatnonzero(keep)
    # clockwise triangles are rasterized as counter-clockwise ones: swap their last two vertices
    cw = ~ccw[index]
    corner = np.tile(np.arange(3), (len(index), 1))
    corner[cw, 1:] = [2, 1]
    X, Y = X[index], Y[index]
    X[cw, 1:], Y[cw, 1:] = X[cw, :0:-1], Y[cw, :0:-1]
    return Triangles(X, Y, np.take(window, np.take(faces, index, axis=0), axis=0), corner, index, np.abs(area2[index]),
                     front[index])


@dataclass
class Fragments:
    """Covered pixel centres.

    triangle : (k,) int64   index into the Triangles that produced them
    x, y     : (k,) int64   window pixel coordinates (y up)
    """

    triangle: np.ndarray
    x: np.ndarray
    y: np.ndarray


def _owns_ties(Xa, Ya, Xb, Yb):
    """The tie rule: edge a->b owns centres exactly on it when dy < 0, or dy == 0 and dx > 0."""
    dx, dy = Xb - Xa, Yb - Ya
    return (dy < 0) | ((dy == 0) & (dx > 0))


def bounding_boxes(tris: Triangles, size):
    """Per-triangle pixel ranges [x0, x1] x [y0, y1] of centres inside the box, clipped to the viewport."""
    width, height = size
    x0 = np.maximum(-(-_least(tris.X) // ONE), 0)   # ceil(min / 256)
    x1 = np.minimum(_greatest(tris.X) // ONE, width - 1)
    y0 = np.maximum(-(-_least(tris.Y) // ONE), 0)
    y1 = np.minimum(_greatest(tris.Y) // ONE, height - 1)
    return x0, x1, y0, y1


# a triangle's three columns compared pairwise: many times faster than a reduction along rows of 3
def _least(a: np.ndarray) -> np.ndarray:
    return np.minimum(np.minimum(a[:, 0], a[:, 1]), a[:, 2])


def _greatest(a: np.ndarray) -> np.ndarray:
    return np.maximum(np.maximum(a[:, 0], a[:, 1]), a[:, 2])


def edge_coefficients(tris: Triangles):
    """(m, 3) int64 A, B, C with E(i, j) = A i + B j + C at the centre of pixel (i, j), per edge.

    Edge k is the edge opposite vertex k (b->c, c->a, a->b). The tie rule is folded into C: an
    edge that does not own its ties has C lowered by one, so "inside" is E >= 0 on all three
    edges, for integers exactly "E > 0, or E == 0 on an owning edge".
    """
    X, Y = tris.X, tris.Y
    A = np.empty((len(tris), 3), dtype=np.int64)
    B = np.empty_like(A)
    C = np.empty_like(A)
    for k, (a, b) in enumerate(((1, 2), (2, 0), (0, 1))):
        dx, dy = X[:, b] - X[:, a], Y[:, b] - Y[:, a]
        A[:, k] = -dy * ONE
        B[:, k] = dx * ONE
        C[:, k] = dy * X[:, a] - dx * Y[:, a] - ~_owns_ties(X[:, a], Y[:, a], X[:, b], Y[:, b])
    return A, B, C


# bounding boxes up to these sides are rasterized as fixed-size grids, broadcast over triangles;
# larger ones as row spans (measured: spans beat 16- and 32-pixel grids by 10-15%)
GRID_SIDES = (4, 8)
SMALL_EXTENT = 64


def rasterize(tris: Triangles, size):
    """Yield :class:`Fragments` batches: every pixel centre inside a triangle, by GL's rules.

    All triangles at once. A small triangle contributes the centres of its bounding box as a
    fixed-size grid, the three edge functions are evaluated on all of them and the centres
    inside are kept; a large one is cut into rows, each row's span solved from the edges.
    """
    if len(tris) == 0:
        return
    x0, x1, y0, y1 = bounding_boxes(tris, size)
    box_w = x1 - x0 + 1
    box_h = y1 - y0 + 1
    nonempty = (box_w > 0) & (box_h > 0)
    A, B, C = edge_coefficients(tris)
    side = np.maximum(box_w, box_h)
    # a triangle reaching far past the viewport can have a small box yet huge edge values
    extent = np.maximum(_greatest(tris.X) - _least(tris.X), _greatest(tris.Y) - _least(tris.Y)) // ONE
    done = ~nonempty
    if kernels.enabled():
        yield from _kernel_fragments(done, side, x0, y0, box_w, box_h, A, B, C)
    for grid in GRID_SIDES:
        for compact in (True, False):
            sel = np.flatnonzero(~done & (side <= grid) & ((extent <= SMALL_EXTENT) == compact))
            done[sel] = True
            for chunk in np.array_split(sel, max(1, len(sel) * grid * grid // BATCH_FRAGMENTS + 1)):
                if len(chunk):
                    yield _grid_fragments(chunk, grid, x0, y0, box_w, box_h, A, B, C,
                                          np.int32 if compact else np.int64)
    rest = np.flatnonzero(~done)
    if len(rest):
        yield from _span_fragments(rest, x0, y0, box_w, box_h, A, B, C)


# boxes up to this side are scanned whole by the compiled kernel when it is on (kernels.py)
KERNEL_SIDE = 128


def _kernel_fragments(done, side, x0, y0, box_w, box_h, A, B, C):
    """The compiled form of the grid test, for every box up to KERNEL_SIDE: each centre of the
    box tested against the three edges; batches of at most BATCH_FRAGMENTS box pixels."""
    sel = np.flatnonzero(~done & (side <= KERNEL_SIDE))
    done[sel] = True
    box_fragments = kernels.get().box_fragments
    batch = np.cumsum(box_w[sel] * box_h[sel]) // BATCH_FRAGMENTS
    for b in np.unique(batch):
        chunk = sel[batch == b]
        yield Fragments(*box_fragments(chunk, x0, y0, box_w, box_h, A, B, C))


def _grid_fragments(sel, grid, x0, y0, box_w, box_h, A, B, C, dtype) -> Fragments:
    """Fragments of triangles whose boxes fit a grid x grid square; int32 arithmetic for those
    spanning at most SMALL_EXTENT pixels (their edge values stay below 2^30), int64 otherwise."""
    offsets = np.arange(grid, dtype=dtype)
    inside = (offsets < box_w[sel, None])[:, None, :] & (offsets < box_h[sel, None])[:, :, None]
    for k in range(3):
        corner = (A[sel, k] * x0[sel] + B[sel, k] * y0[sel] + C[sel, k]).astype(dtype)  # at the box's corner
        row = B[sel, k, None].astype(dtype) * offsets + corner[:, None]          # (m, g) per row
        e = A[sel, k, None, None].astype(dtype) * offsets + row[:, :, None]      # (m, g, g)
        inside &= e >= 0
    t, j, i = np.nonzero(inside)
    return Fragments(sel[t], x0[sel][t] + i, y0[sel][t] + j)


def _span_fragments(sel, x0, y0, box_w, box_h, A, B, C):
    """Fragments of large triangles, row by row: on row j, edge k keeps A_k i + B_k j + C_k >= 0,
    a half-line of i whose end is one exact integer division, so each row is one span."""
    tri = np.repeat(sel, box_h[sel])
    j = y0[tri] + (np.arange(len(tri), dtype=np.int64) - np.repeat(np.cumsum(box_h[sel]) - box_h[sel], box_h[sel]))
    lo, hi = x0[tri].copy(), x0[tri] + box_w[tri] - 1
    for k in range(3):
        a, rest = A[tri, k], B[tri, k] * j + C[tri, k]   # a i + rest >= 0
        right = a > 0                                    # i >= ceil(-rest / a)
        left = a < 0                                     # i <= floor(rest / -a)
        np.maximum(lo, np.where(right, -(rest // np.where(right, a, 1)), lo), out=lo)
        np.minimum(hi, np.where(left, rest // np.where(left, -a, 1), hi), out=hi)
        hi[(a == 0) & (rest < 0)] = lo[(a == 0) & (rest < 0)] - 1  # a horizontal edge the row is outside of
    count = np.maximum(hi - lo + 1, 0)
    ends = np.cumsum(count)
    start = 0
    while start < len(tri):
        limit = (ends[start - 1] if start else 0) + BATCH_FRAGMENTS
        stop = max(int(np.searchsorted(ends, limit, side="right")), start + 1)
        c = count[start:stop]
        offset = np.arange(int(c.sum()), dtype=np.int64) - np.repeat(np.cumsum(c) - c, c)
        yield Fragments(np.repeat(tri[start:stop], c), np.repeat(lo[start:stop], c) + offset, np.repeat(j[start:stop], c))
        start = stop


def barycentrics(tris: Triangles, triangle: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(k, 3) float64 screen-space barycentric coordinates of pixel centres (x, y) in ``triangle``.

    lambda_a = E_bc / 2A, lambda_b = E_ca / 2A, lambda_c = E_ab / 2A: the seed's area ratios,
    from exact integer edge functions.
    """
    X, Y = tris.X[triangle], tris.Y[triangle]
    Px, Py = x * ONE, y * ONE
    e = np.stack([edge(X[:, 1], Y[:, 1], X[:, 2], Y[:, 2], Px, Py),
                  edge(X[:, 2], Y[:, 2], X[:, 0], Y[:, 0], Px, Py),
                  edge(X[:, 0], Y[:, 0], X[:, 1], Y[:, 1], Px, Py)], axis=1)
    return e / tris.area2[triangle][:, None].astype(np.float64)


def planes(window: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(3, m, c) float32 plane equations: da/dx, da/dy and a at pixel (0, 0)'s centre, per triangle.

    window : (m, 3, 3) float32 window coordinates, submitted order; values : (m, 3, c) float32.

    The barycentric blend a = l_a a_a + l_b a_b + l_c a_c is linear in the pixel position, so it
    is a plane; this sets the plane up as the rasterizer the GPU path runs on does: in float32,
    over the UNSNAPPED vertex positions, relative to the first vertex::

        da/dx = (da01 dy20 - dy01 da20) / area,  da/dy = (da20 dx01 - dx20 da01) / area
        a(x, y) = a0 + da/dx (x + 1/2 - x0) + da/dy (y + 1/2 - y0)

    The three coefficients are stored as separate (m, c) blocks so that evaluating them at many
    fragments gathers contiguous rows.
    """
    if kernels.enabled() and window.dtype == values.dtype == np.float32 and window.ndim == values.ndim == 3:
        return kernels.get().planes(window, values)
    F = np.float32
    p = window.astype(F)
    v = values.astype(F)
    dx01, dy01 = (p[:, 0, 0] - p[:, 1, 0])[:, None], (p[:, 0, 1] - p[:, 1, 1])[:, None]
    dx20, dy20 = (p[:, 2, 0] - p[:, 0, 0])[:, None], (p[:, 2, 1] - p[:, 0, 1])[:, None]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        one_over_area = F(1.0) / (dx01 * dy20 - dx20 * dy01)
        da01, da20 = v[:, 0] - v[:, 1], v[:, 2] - v[:, 0]
        dadx = (da01 * dy20 - dy01 * da20) * one_over_area
        dady = (da20 * dx01 - dx20 * da01) * one_over_area
        a00 = v[:, 0] - (dadx * (p[:, 0, 0, None] - F(0.5)) + dady * (p[:, 0, 1, None] - F(0.5)))
    return np.stack([dadx, dady, a00])


def gather_planes(plane: np.ndarray, triangle: np.ndarray) -> tuple:
    """The (k, c) rows da/dx, da/dy, a00 of ``triangle``'s planes, for several evaluations."""
    return tuple(np.take(plane[r], triangle, axis=0) for r in range(3))


def evaluate_gathered(rows: tuple, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(k, c) float32 planes (rows from ``gather_planes``) at pixel centres (x, y):
    (a00 + da/dx x) + da/dy y, in that order of float32 operations (as the GPU path rounds)."""
    dadx, dady, a00 = rows
    out = dadx * x.astype(np.float32)[:, None]
    out += a00
    term = dady * y.astype(np.float32)[:, None]
    out += term
    return out


def evaluate_planes(plane: np.ndarray, triangle: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(k, c) float32 the planes of ``triangle`` at the centres of pixels (x, y)."""
    if kernels.enabled() and plane.dtype == np.float32 and integers(x, y):
        return kernels.get().evaluate_planes(plane, *fragment_arrays(triangle, x, y))
    return evaluate_gathered(gather_planes(plane, triangle), x, y)


def pixel_coordinates(pixel: np.ndarray, width: int):
    """(x, y) int64 of (k,) flat pixel indices ``y * width + x``."""
    if kernels.enabled() and integers(pixel):
        return kernels.get().pixel_coordinates(*fragment_arrays(pixel), width)
    y, x = np.divmod(pixel, width)
    return x, y


def integers(*arrays) -> bool:
    """Whether every array holds integers (pixel positions), as the compiled kernels take them."""
    return all(np.asarray(a).dtype.kind in "iu" for a in arrays)


def fragment_arrays(*arrays: np.ndarray) -> tuple:
    """Fragment index arrays as int64, the one type the compiled kernels are built for."""
    return tuple(np.asarray(a, dtype=np.int64) for a in arrays)
