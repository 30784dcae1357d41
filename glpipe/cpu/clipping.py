"""Primitive clipping in homogeneous clip space (spec 13.7), Sutherland-Hodgman.

Each vertex gets an outcode (one bit per plane it is outside of), as in Cohen-Sutherland:
a triangle whose three outcodes share a bit is wholly outside and dropped; one whose outcodes
are all zero passes untouched (almost every triangle of a scene); only the rest is clipped.

Planes: all six of GL's view volume, -w <= x, y, z <= w, as the implementation the GPU path
runs on clips them (measured: a guard band, clipping x and y only far outside the viewport,
left 44 of 575k pixels different on triangles crossing the border; the view volume itself, 0).
Vertex attributes of new vertices are interpolated linearly in clip space, in float32:
``t = d_out / (d_out - d_in)``, ``v = out + t (in - out)``. Noperspective (affine) attributes
must come out linear in window space (spec 13.7.1): the clipper carries each new vertex's
clip-space barycentrics b of the original triangle, and the attribute there is the original
values weighted by its window-space barycentrics ``b_i w_i / w_P`` — exact for any edge, vertical
on screen or reaching behind the eye, and for any sequence of planes. A clipped view then equals
the matching crop of a wider view that needs no clipping.
"""
from __future__ import annotations

import numpy as np

from . import kernels

# how far x and y may reach before they are clipped, in viewport half-widths (|x_ndc| <= GUARD_BAND):
# 1, the view volume itself (see above)
GUARD_BAND = 1.0


def _planes(guard: float) -> np.ndarray:
    """(6, 4) float32 plane coefficients p with "inside" meaning dot(p, clip) >= 0."""
    return np.array([
        [0, 0, 1, 1],        # near:   z + w >= 0
        [0, 0, -1, 1],       # far:    w - z >= 0
        [1, 0, 0, guard],    # left:   x + g w >= 0
        [-1, 0, 0, guard],   # right:  g w - x >= 0
        [0, 1, 0, guard],    # bottom
        [0, -1, 0, guard],   # top
    ], dtype=np.float32)


PLANES = _planes(GUARD_BAND)


def plane_distances(clip: np.ndarray, planes: np.ndarray | None = None) -> np.ndarray:
    """(..., 4) clip coordinates -> (..., P) signed distances, float32, summed in GLSL's order."""
    planes = PLANES if planes is None else planes
    c = clip.astype(np.float32)
    return ((c[..., None, 0] * planes[:, 0] + c[..., None, 1] * planes[:, 1]) + c[..., None, 2] * planes[:, 2]) \
        + c[..., None, 3] * planes[:, 3]


def outcodes(clip: np.ndarray, planes: np.ndarray | None = None) -> np.ndarray:
    """(..., 4) -> (...,) int: bit k set when the vertex is outside plane k."""
    planes = PLANES if planes is None else planes
    outside = plane_distances(clip, planes) < 0
    return (outside * (1 << np.arange(len(planes)))).sum(axis=-1)


def _view_volume_outcodes(clip: np.ndarray) -> np.ndarray:
    """``outcodes`` of FINITE clip coordinates against PLANES, compared directly: with
    coefficients 0 and +-1 (GUARD_BAND 1) each of plane_distances' sums is exactly z + w, w - z,
    x + w, w - x, y + w or w - y (a zero product adds nothing but the sign of a zero, which
    "< 0" does not see; an infinite coordinate would make it NaN, hence finite only)."""
    assert GUARD_BAND == 1.0
    c = clip.astype(np.float32, copy=False)
    x, y, z, w = c[..., 0], c[..., 1], c[..., 2], c[..., 3]
    codes = (z + w < 0).astype(np.int64)
    for bit, outside in enumerate((w - z < 0, x + w < 0, w - x < 0, y + w < 0, w - y < 0), start=1):
        codes |= outside.astype(np.int64) << bit
    return codes


def clip_triangles(clip: np.ndarray, varyings: np.ndarray, perspective: bool = True):
    """Clip (m, 3, 4) float32 triangles with (m, 3, k) float32 varyings against the view volume.

    Returns ``(clip', varyings', source)``: (m', 3, 4), (m', 3, k) and (m',) the input triangle
    each output triangle came from, in input order (primitive order matters to the depth test).
    Triangles with a NaN or infinite coordinate are dropped: GL leaves their results undefined.
    ``perspective`` False: the varyings are noperspective, and are interpolated at new vertices
    along the edge in screen space, so clipping leaves their screen-space interpolation unchanged.
    (:func:`clip_indexed` on the triangles' corners as vertices of their own.)
    """
    m = len(clip)
    corners = np.arange(3 * m, dtype=np.int64).reshape(m, 3)
    faces, vertices, vary, source = clip_indexed(corners, clip.reshape(-1, 4), varyings.reshape(3 * m, varyings.shape[2]),
                                                perspective)
    return vertices[faces], vary[faces], source


def clip_indexed(faces: np.ndarray, clip: np.ndarray, varyings: np.ndarray, perspective: bool = True):
    """:func:`clip_triangles` for triangles given as (m, 3) indices of (n, 4) float32 clip
    coordinates and (n, k) float32 varyings, as primitive assembly makes them.

    Returns ``(faces', clip', varyings', source)``: (m', 3) indices into (n', 4) and (n', k), the
    input vertices followed by those of the clipped polygons, and (m',) the input triangle each
    output triangle came from, in input order. A triangle wholly inside keeps its indices, so the
    stages after clipping (perspective division, snapping, 1/w) run once per vertex, not per corner.
    """
    faces = np.asarray(faces, dtype=np.int64)
    m = len(faces)
    # w must be positive for a point to be inside: -w <= z <= w already implies w >= 0
    if kernels.enabled() and clip.dtype == np.float32 and clip.ndim == 2:
        accepted, straddling, all_or = kernels.get().classify_triangles(faces, clip)
    else:
        finite_vertex = np.isfinite(clip).all(axis=1)
        vertex_codes = np.zeros(len(clip), dtype=np.int64)
        with np.errstate(invalid="ignore", over="ignore"):
            vertex_codes[finite_vertex] = _view_volume_outcodes(clip[finite_vertex])
        finite = finite_vertex[faces[:, 0]] & finite_vertex[faces[:, 1]] & finite_vertex[faces[:, 2]]
        codes = vertex_codes[faces]
        all_and = codes[:, 0] & codes[:, 1] & codes[:, 2]
        all_or = codes[:, 0] | codes[:, 1] | codes[:, 2]
        accepted = finite & (all_or == 0)
        straddling = np.flatnonzero(finite & (all_and == 0) & (all_or != 0))
    if not len(straddling):  # nothing to clip: the accepted triangles, in input order
        if accepted.all():
            return faces, clip, varyings, np.arange(m)
        return faces[accepted], clip, varyings, np.flatnonzero(accepted)
    pieces_faces, pieces_src = [faces[accepted]], [np.flatnonzero(accepted)]
    new_clip, new_vary = [clip], [varyings]
    n = len(clip)
    for i in straddling:
        polygon = clip_polygon(clip[faces[i]], varyings[faces[i]], all_or[i], perspective)
        if polygon is None:
            continue
        c, v = polygon
        fan = np.stack([np.zeros(len(c) - 2, dtype=np.int64), np.arange(1, len(c) - 1), np.arange(2, len(c))], axis=1)
        pieces_faces.append(fan + n)
        pieces_src.append(np.full(len(fan), i))
        new_clip.append(c)
        new_vary.append(v)
        n += len(c)
    out_faces = np.concatenate(pieces_faces)
    source = np.concatenate(pieces_src)
    order = np.argsort(source, kind="stable")
    return out_faces[order], np.concatenate(new_clip), np.concatenate(new_vary), source[order]


def clip_polygon(clip: np.ndarray, varyings: np.ndarray, planes_mask: int, perspective: bool = True):
    """Sutherland-Hodgman: clip one convex polygon ((n, 4) clip, (n, k) varyings) plane by plane.

    Returns the clipped polygon, or None when less than a triangle is left.
    """
    if not perspective:
        # the clip-space barycentrics are linear in clip space: clip them, then weight in window space
        result = clip_polygon(clip, np.eye(len(clip), dtype=np.float32), planes_mask, True)
        if result is None:
            return None
        new_clip, barycentrics = result
        with np.errstate(divide="ignore", invalid="ignore"):
            window_weights = barycentrics.astype(np.float64) * clip[:, 3].astype(np.float64) / new_clip[:, 3:4].astype(np.float64)
        return new_clip, (window_weights @ varyings.astype(np.float64)).astype(np.float32)
    vertices = np.concatenate([clip.astype(np.float32), varyings.astype(np.float32)], axis=1)
    for k, plane in enumerate(PLANES):
        if not planes_mask & (1 << k):
            continue
        d = plane_distances(vertices[:, :4], plane[None])[:, 0]
        out = []
        n = len(vertices)
        for j in range(n):
            prev, cur = j, (j + 1) % n  # edge prev -> cur; the output starts at vertex 0, as Mesa's
            if d[prev] >= 0:
                out.append(vertices[prev])
            if (d[prev] >= 0) != (d[cur] >= 0):
                inside, outside = (prev, cur) if d[prev] >= 0 else (cur, prev)
                t = np.float32(d[outside] / (d[outside] - d[inside]))
                new = vertices[outside] + t * (vertices[inside] - vertices[outside])
                out.append(new)
        if len(out) < 3:
            return None
        vertices = np.array(out, dtype=np.float32)
    return vertices[:, :4], vertices[:, 4:]
