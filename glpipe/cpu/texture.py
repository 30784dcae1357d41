"""Texture sampling as the GL spec writes it (OpenGL 4.5, sections 8.14 and 8.17).

Coordinates (s, t) in [0, 1] cover the texture; texel (i, j) of a level w x h has its centre at
((i + 1/2) / w, (j + 1/2) / h). Filters: GL_NEAREST, GL_LINEAR (bilinear) and
GL_LINEAR_MIPMAP_LINEAR (trilinear), with the level of detail from the screen-space derivatives
of (s, t) over each 2x2 pixel quad, as GPUs compute it.

Where implementations may differ (the spec allows it): the scale factor rho may be
approximated, lambda = log2(rho) may be computed with less precision, and the bilinear and
trilinear weights may be rounded to a few bits. The compare tolerance of the texture scenes
(2/255 on 99.5% of pixels; nearest filtering: a pixel of position deviation) covers those.

The precision this reference picks, measured against llvmpipe (the GPU path here), for the
8-bit textures glpipe uploads:
- sub-texel position in 8 bits, rounded: a = rint(256 frac(u)) / 256 (D3D asks for at least 8);
- each linear interpolation in 8-bit fixed point, rounded, first along s, then along t:
  lerp(x, y, a) = x + (((y - x) 256 a + 128) >> 8); a random 2x2 texture magnified over
  300,000 pixels then gives llvmpipe's bytes exactly;
- lambda = 0.5 fast_log2(rho^2), log2 taken piecewise linearly between powers of two;
- between mipmap levels, lambda's fraction truncated to 8 bits, and the same 8-bit lerp.
With these the texture scenes differ from llvmpipe at a few pixels by one step (mirrored repeat,
which llvmpipe filters in floating point, is the exception: about 7% of pixels by one step).
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from ..textures import Texture
from . import kernels

F32 = np.float32
# the weight between two mipmap levels keeps this many fractional bits of lambda, truncated: the
# spec leaves the precision open; llvmpipe keeps 8 (measured, see level_of_detail)
LOD_FRACTION_BITS = 8
# filter weights are fixed point with this many fractional bits (see the module's docstring)
WEIGHT_BITS = 8
ONE = 1 << WEIGHT_BITS
HALF = ONE >> 1


@dataclass(frozen=True)
class Sampler:
    """A texture with its sampler state: filter "nearest" | "linear" | "mipmap", wrap "repeat" | "clamp" | "mirror"."""

    texture: Texture
    filter: str = "mipmap"
    wrap: str = "repeat"


WRAP_CODES = {"repeat": 0, "clamp": 1, "mirror": 2}  # the compiled kernel's codes for the wrap modes


def wrap_index(i: np.ndarray, size, mode: str, power_of_two: bool = False) -> np.ndarray:
    """Integer texel indices wrapped into [0, size) (spec 8.14.2, table 8.20); ``size`` may be
    an int or one per index; ``power_of_two``: every size is one (repeat is then a bit mask)."""
    if mode == "repeat":
        return i & (size - 1) if power_of_two else np.mod(i, size)
    if mode == "clamp":  # GL_CLAMP_TO_EDGE
        return np.clip(i, 0, np.asarray(size) - 1)
    # GL_MIRRORED_REPEAT: the texture, then its mirror image, repeated
    m = np.mod(i, 2 * size)
    return np.where(m < size, m, 2 * size - 1 - m)


@dataclass(frozen=True, eq=False)
class LevelTable:
    """Every mipmap level of a texture in one array, so fragments on different levels are
    sampled by one gather.

    texels  : (sum w_k h_k, 4) int32     the 8-bit texels, level after level, rows flattened
    offset  : (L,) int64                 where level k starts in ``texels``
    width, height : (L,) int64        the levels' sizes
    width_f, height_f : (L,) float32  the same sizes as float32, which scale s and t
    power_of_two : bool               every size is a power of two
    lanes   : (sum w_k h_k,) uint64      the same texels for the compiled kernels: the four 8-bit
                                         channels in the four 16-bit lanes of a word, so that one
                                         integer expression filters all four (_numba_kernels.py)
    """

    texels: np.ndarray
    offset: np.ndarray
    width: np.ndarray
    height: np.ndarray
    width_f: np.ndarray
    height_f: np.ndarray
    power_of_two: bool
    lanes: np.ndarray


_TABLES: "weakref.WeakKeyDictionary[Texture, LevelTable]" = weakref.WeakKeyDictionary()


def level_table(texture: Texture) -> LevelTable:
    """The texture's :class:`LevelTable`, built on first use and kept while the texture lives."""
    table = _TABLES.get(texture)
    if table is None:
        sizes = np.array([level.shape[:2] for level in texture.levels], dtype=np.int64)
        height, width = sizes[:, 0], sizes[:, 1]
        offset = np.concatenate([[0], np.cumsum(width * height)[:-1]])
        texels = np.concatenate([level.reshape(-1, 4) for level in texture.levels]).astype(np.int32)
        lanes = texels.astype(np.uint64) << (16 * np.arange(4, dtype=np.uint64))
        table = LevelTable(texels, offset, width, height, width.astype(F32), height.astype(F32),
                           bool(np.all((width & (width - 1)) == 0) and np.all((height & (height - 1)) == 0)),
                           np.bitwise_or.reduce(lanes, axis=1))
        _TABLES[texture] = table
    return table


def texel_fetch(texture: Texture, k: int, i: np.ndarray, j: np.ndarray, wrap: str) -> np.ndarray:
    """(n, 4) float32 in [0, 1]: texels (i, j) of level k after wrapping."""
    table = level_table(texture)
    h, w = texture.levels[k].shape[:2]
    index = table.offset[k] + wrap_index(j, h, wrap) * w + wrap_index(i, w, wrap)
    return to_float(np.take(table.texels, index, axis=0))


def nearest(texture: Texture, k: int, st: np.ndarray, wrap: str) -> np.ndarray:
    """GL_NEAREST on level k: the texel containing (s, t): i = floor(s w), j = floor(t h)."""
    h, w = texture.levels[k].shape[:2]
    i = np.floor(st[:, 0] * F32(w)).astype(np.int64)
    j = np.floor(st[:, 1] * F32(h)).astype(np.int64)
    return texel_fetch(texture, k, i, j, wrap)


def lerp8(x: np.ndarray, y: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """x + (y - x) weight / 256 on 8-bit values, rounded: the filters' fixed-point interpolation."""
    d = y - x
    d *= weight
    d += HALF
    d >>= WEIGHT_BITS
    d += x
    return d


def bilinear8(texture: Texture, level: np.ndarray | int, st: np.ndarray, wrap: str) -> np.ndarray:
    """GL_LINEAR: (n, 4) int32 8-bit values, the four texels around (s, t) on mipmap ``level``
    (one per point, or one for all), weighted by the distances to their centres:

        u = s w - 1/2, v = t h - 1/2, i0 = floor(u), j0 = floor(v), a = frac(u), b = frac(v)
        lerp(lerp(T[i0, j0], T[i0+1, j0], a), lerp(T[i0, j0+1], T[i0+1, j0+1], a), b)

    with a and b in 8 bits and each lerp rounded to 8 bits (the module's docstring says why).
    """
    table = level_table(texture)
    level = np.broadcast_to(np.asarray(level, dtype=np.int64), (len(st),))
    if kernels.enabled() and st.dtype == F32:
        return kernels.get().bilinear8(table.lanes, table.offset, table.width, table.height, table.width_f, table.height_f,
                                       table.power_of_two, level, st, WRAP_CODES[wrap])
    w, h = table.width[level], table.height[level]
    u = st[:, 0] * table.width_f[level] - F32(0.5)
    v = st[:, 1] * table.height_f[level] - F32(0.5)
    # u and v as fixed point, 8 fractional bits, rounded (float64: exact for float32 inputs)
    qu = np.floor(u.astype(np.float64) * ONE + 0.5).astype(np.int64)
    qv = np.floor(v.astype(np.float64) * ONE + 0.5).astype(np.int64)
    i0, j0 = qu >> WEIGHT_BITS, qv >> WEIGHT_BITS
    a = (qu & (ONE - 1)).astype(np.int32)[:, None]
    b = (qv & (ONE - 1)).astype(np.int32)[:, None]
    # the four texels in one gather: (i0, j0), (i0 + 1, j0), (i0, j0 + 1), (i0 + 1, j0 + 1)
    cols = wrap_index(np.stack([i0, i0 + 1]), w, wrap, table.power_of_two)
    rows = wrap_index(np.stack([j0, j0 + 1]), h, wrap, table.power_of_two) * w + table.offset[level]
    t = np.take(table.texels, np.stack([rows[0] + cols[0], rows[0] + cols[1], rows[1] + cols[0], rows[1] + cols[1]]), axis=0)
    return lerp8(lerp8(t[0], t[1], a), lerp8(t[2], t[3], a), b)


def to_float(values8: np.ndarray) -> np.ndarray:
    """8-bit filter results as the float32 a sampler returns: v times float32(1/255), the
    reciprocal product llvmpipe uses (it decides exact halves further down the shader)."""
    if kernels.enabled() and values8.ndim == 2 and values8.dtype == np.int32:
        return kernels.get().to_float(values8)
    return values8.astype(F32) * F32(1.0 / 255.0)


def bilinear(texture: Texture, level: np.ndarray | int, st: np.ndarray, wrap: str) -> np.ndarray:
    """GL_LINEAR as float32 (n, 4) in [0, 1] (see ``bilinear8``)."""
    return to_float(bilinear8(texture, level, st, wrap))


def fast_log2(x: np.ndarray) -> np.ndarray:
    """log2 approximated piecewise linearly between powers of two: for x = m 2^e, m in [1, 2),
    e + (m - 1). Exact at powers of two; at most 0.086 below log2 in between."""
    mantissa, exponent = np.frexp(x)  # x = mantissa 2^exponent, mantissa in [0.5, 1)
    with np.errstate(divide="ignore"):
        return np.where(x > 0, (exponent - 1) + (2 * mantissa - 1), -np.inf).astype(F32)


def level_of_detail(texture: Texture, dst_dx: np.ndarray, dst_dy: np.ndarray) -> np.ndarray:
    """(k,) lambda = log2(rho) from (k, 2) derivatives of (s, t) along window x and y (spec 8.14.1).

    rho = max(|d(u, v)/dx|, |d(u, v)/dy|), u = s w and v = t h in texels of level 0; lambda is
    taken as 0.5 fast_log2(rho^2), the approximation llvmpipe was measured to make (over 1024
    levels of detail from 0 to 6 along two directions, 1 or 2 weights differ by one step).
    """
    w, h = texture.size
    if kernels.enabled() and dst_dx.dtype == F32 and dst_dy.dtype == F32:
        return kernels.get().level_of_detail(dst_dx, dst_dy, F32(w), F32(h))
    scale = np.array([w, h], dtype=F32)
    rho2 = np.maximum(np.sum((dst_dx * scale) ** 2, axis=1), np.sum((dst_dy * scale) ** 2, axis=1))
    return (F32(0.5) * fast_log2(rho2)).astype(F32)


def sample(sampler: Sampler, st: np.ndarray, lod: np.ndarray | None = None) -> np.ndarray:
    """GLSL texture(): (k, 4) float32 RGBA at (k, 2) coordinates; ``lod`` is lambda for mipmaps."""
    texture = sampler.texture
    st = st.astype(F32)
    if sampler.filter == "nearest":
        return nearest(texture, 0, st, sampler.wrap)
    if sampler.filter == "linear" or lod is None:
        return bilinear(texture, 0, st, sampler.wrap)
    # GL_LINEAR_MIPMAP_LINEAR: magnification (lambda <= 0) samples level 0; minification blends
    # the two levels around lambda (spec 8.14.3)
    top = len(texture.levels) - 1
    if kernels.enabled() and lod.dtype == F32:
        table = level_table(texture)
        return kernels.get().mipmap(table.lanes, table.offset, table.width, table.height, table.width_f, table.height_f,
                                    table.power_of_two, st, lod, top, WRAP_CODES[sampler.wrap])
    # lambda in fixed point with LOD_FRACTION_BITS fractional bits, truncated, clamped to the levels
    # NaN coordinates sample level 0, not a wild index; infinite lambdas the last level
    lod = np.clip(np.nan_to_num(lod.astype(np.float64), nan=0.0), 0.0, top + 1.0)
    fixed = np.clip(np.floor(lod * (1 << LOD_FRACTION_BITS)), 0, top << LOD_FRACTION_BITS).astype(np.int64)
    d0 = fixed >> LOD_FRACTION_BITS
    weight = ((fixed & ((1 << LOD_FRACTION_BITS) - 1)) << (WEIGHT_BITS - LOD_FRACTION_BITS)).astype(np.int32)
    out = bilinear8(texture, d0, st, sampler.wrap)
    # the next level only where it has a weight (not for lambda on a whole level, e.g. textureLod 0)
    blend = np.flatnonzero(weight > 0)
    if len(blend):
        upper = bilinear8(texture, np.minimum(d0[blend] + 1, top), st[blend], sampler.wrap)
        out[blend] = lerp8(out[blend], upper, weight[blend, None])
    return to_float(out)
