"""Cube-map and 3D texture sampling as the GL spec writes them (sections 8.13 and 8.14).

Cube maps: the direction's major axis picks the face and the face coordinates (table 8.19),
then bilinear filtering, seamless across faces (GL_TEXTURE_CUBE_MAP_SEAMLESS): a filter
footprint that leaves the face takes its texels from the neighbouring face, found by turning
each texel centre back into a direction. 3D textures: trilinear filtering, clamped to the edge.
"""
from __future__ import annotations

import numpy as np

from ..environment import FACE_TABLE, CubeMap, Volume
from .texture import ONE, WEIGHT_BITS, lerp8, to_float

F32 = np.float32


def select_face(r: np.ndarray):
    """(n, 3) directions -> (face (n,), sc, tc, |ma|): the spec's major-axis table.

    Ties between equal magnitudes (the cube's diagonals) are decided as llvmpipe decides them,
    which the spec leaves to the implementation: z wins over y and x, then y over x.
    """
    a = np.abs(r)
    z_major = (a[:, 2] >= a[:, 1]) & (a[:, 2] >= a[:, 0])
    y_major = ~z_major & (a[:, 1] >= a[:, 0])
    axis = np.where(z_major, 2, np.where(y_major, 1, 0))
    rows = np.arange(len(r))
    ma = r[rows, axis]
    face = 2 * axis + (ma < 0)
    sc = np.empty(len(r), dtype=r.dtype)
    tc = np.empty(len(r), dtype=r.dtype)
    for f, (_, _, (sa, ss), (ta, ts)) in enumerate(FACE_TABLE):
        sel = face == f
        sc[sel] = ss * r[sel, sa]
        tc[sel] = ts * r[sel, ta]
    return face, sc, tc, np.abs(ma)


def _texel_direction(face: np.ndarray, i: np.ndarray, j: np.ndarray, size: int) -> np.ndarray:
    """Directions through texel centres (i, j) of faces, also for i, j just outside the face."""
    d = np.zeros((len(face), 3))
    s = 2 * (i + 0.5) / size - 1
    t = 2 * (j + 0.5) / size - 1
    for f, (axis, sign, (sa, ss), (ta, ts)) in enumerate(FACE_TABLE):
        sel = face == f
        d[sel, axis] = sign
        d[sel, sa] = ss * s[sel]
        d[sel, ta] = ts * t[sel]
    return d


def _fetch(cube: CubeMap, face, i, j) -> np.ndarray:
    size = cube.size
    inside = (i >= 0) & (i < size) & (j >= 0) & (j < size)
    if not inside.all():
        # seamless: a texel beyond the edge is the neighbouring face's texel in that direction
        out = ~inside
        d = _texel_direction(face[out], i[out], j[out], size)
        f2, sc, tc, ma = select_face(d)
        face, i, j = face.copy(), i.copy(), j.copy()
        face[out] = f2
        i[out] = np.clip(np.floor((sc / ma + 1) / 2 * size), 0, size - 1).astype(np.int64)
        j[out] = np.clip(np.floor((tc / ma + 1) / 2 * size), 0, size - 1).astype(np.int64)
    return cube.float_faces[face, j, i]


def _floor_index(u: np.ndarray) -> np.ndarray:
    """floor(u) as texel indices; a direction that is not a number (a zero normal reflected)
    gives a garbage index, and its NaN weights make the lookup NaN: undefined, as GLSL leaves it."""
    with np.errstate(invalid="ignore"):
        return np.floor(u).astype(np.int64)


def sample_cube(cube: CubeMap, r: np.ndarray) -> np.ndarray:
    """GLSL texture(samplerCube, r) with GL_LINEAR filtering: (n, 4) float32."""
    r = r.astype(F32)
    face, sc, tc, ma = select_face(r)
    size = cube.size
    s = (sc / ma + F32(1)) * F32(0.5)
    t = (tc / ma + F32(1)) * F32(0.5)
    u = s * F32(size) - F32(0.5)
    v = t * F32(size) - F32(0.5)
    i0, j0 = _floor_index(u), _floor_index(v)
    a = (u - i0).astype(F32)[:, None]
    b = (v - j0).astype(F32)[:, None]
    t00, t10 = _fetch(cube, face, i0, j0), _fetch(cube, face, i0 + 1, j0)
    t01, t11 = _fetch(cube, face, i0, j0 + 1), _fetch(cube, face, i0 + 1, j0 + 1)
    return (1 - a) * (1 - b) * t00 + a * (1 - b) * t10 + (1 - a) * b * t01 + a * b * t11


def sample_cube_corner_range(cube: CubeMap, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((n, 4), (n, 4)) float32: the least and greatest GL_LINEAR lookup when a tap beyond two
    face edges at once (a cube corner, where three faces meet) may be any value between the other
    three taps' (the spec leaves the corner texel to the implementation); elsewhere both are
    :func:`sample_cube`'s."""
    r = r.astype(F32)
    face, sc, tc, ma = select_face(r)
    size = cube.size
    u = (sc / ma + F32(1)) * F32(0.5) * F32(size) - F32(0.5)
    v = (tc / ma + F32(1)) * F32(0.5) * F32(size) - F32(0.5)
    i0, j0 = _floor_index(u), _floor_index(v)
    a, b = (u - i0).astype(F32)[:, None], (v - j0).astype(F32)[:, None]
    taps = [(i0, j0, (1 - a) * (1 - b)), (i0 + 1, j0, a * (1 - b)), (i0, j0 + 1, (1 - a) * b), (i0 + 1, j0 + 1, a * b)]
    texels = [_fetch(cube, face, i, j) for i, j, _ in taps]
    outside = [((i < 0) | (i >= size)) & ((j < 0) | (j >= size)) for i, j, _ in taps]
    low = high = 0
    for k, (_, _, weight) in enumerate(taps):
        others = np.stack([texels[m] for m in range(4) if m != k])
        lo = np.where(outside[k][:, None], others.min(axis=0), texels[k])
        hi = np.where(outside[k][:, None], others.max(axis=0), texels[k])
        low, high = low + weight * lo, high + weight * hi
    return low, high


def sample_volume(volume: Volume, str_: np.ndarray) -> np.ndarray:
    """GLSL texture(sampler3D, (s, t, r)) with GL_LINEAR and GL_CLAMP_TO_EDGE: (n, 4) float32.

    Trilinear in the 8-bit fixed point of the 2D filter (texture.py): positions with 8
    sub-texel bits, rounded; rounded 8-bit lerps along s, then t, then r.
    """
    d, h, w = volume.data.shape[:3]
    coords = str_.astype(F32) * np.array([w, h, d], dtype=F32) - F32(0.5)
    fixed = np.floor(coords.astype(np.float64) * ONE + 0.5).astype(np.int64)
    base = fixed >> WEIGHT_BITS
    weight = (fixed & (ONE - 1)).astype(np.int32)
    texels = volume.data.reshape(-1, 4)
    corner = {}
    for dz in (0, 1):
        for dy in (0, 1):
            for dx in (0, 1):
                i = np.clip(base[:, 0] + dx, 0, w - 1)
                j = np.clip(base[:, 1] + dy, 0, h - 1)
                k = np.clip(base[:, 2] + dz, 0, d - 1)
                corner[dx, dy, dz] = np.take(texels, (k * h + j) * w + i, axis=0).astype(np.int32)
    wx, wy, wz = weight[:, 0:1], weight[:, 1:2], weight[:, 2:3]
    along_s = {(dy, dz): lerp8(corner[0, dy, dz], corner[1, dy, dz], wx) for dy in (0, 1) for dz in (0, 1)}
    along_t = {dz: lerp8(along_s[0, dz], along_s[1, dz], wy) for dz in (0, 1)}
    return to_float(lerp8(along_t[0], along_t[1], wz))
