"""The numba kernels behind glpipe/cpu/kernels.py: importing this module imports numba.

Rules that keep every result bit-identical to the numpy twin named in each docstring:
float32 values stay float32 (every constant is an F32 global, never a Python float, which
would widen the sum to float64), the operations run in the twin's order, and nothing is
compiled with fastmath (no reassociation, no fused multiply-add).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

F32 = np.float32
ZERO = F32(0.0)
ONE = F32(1.0)
TWO = F32(2.0)
HALF_F = F32(0.5)
INT64_MIN = np.iinfo(np.int64).min
TWO_63 = 2.0 ** 63
# the texture filters' fixed point (texture.py)
WEIGHT_BITS = 8
WEIGHT_ONE = 1 << WEIGHT_BITS
WEIGHT_HALF = WEIGHT_ONE >> 1
WRAP_REPEAT, WRAP_CLAMP, WRAP_MIRROR = 0, 1, 2

# error_model="numpy": a division by zero gives inf or NaN as in numpy, not an exception
jit = njit(cache=True, nogil=True, error_model="numpy")
# small helpers are inlined into the loops that call them (a call per texel costs more than the texel)
helper = njit(cache=True, nogil=True, error_model="numpy", inline="always")


# --- interpolation (raster.evaluate_gathered, interpolation.Interpolants) ---------------------
@helper
def _plane(plane, t, c, xf, yf):
    # (a00 + da/dx x) + da/dy y, as evaluate_gathered orders it
    return (plane[0, t, c] * xf + plane[2, t, c]) + plane[1, t, c] * yf


@jit
def evaluate_planes(plane, triangle, x, y):
    """raster.evaluate_planes: (3, m, c) float32 planes of ``triangle`` at pixels (x, y) -> (k, c)."""
    k, c = len(triangle), plane.shape[2]
    out = np.empty((k, c), dtype=np.float32)
    for i in range(k):
        t, xf, yf = triangle[i], F32(x[i]), F32(y[i])
        for j in range(c):
            out[i, j] = _plane(plane, t, j, xf, yf)
    return out


@jit
def evaluate_perspective(values, inv_w, triangle, x, y):
    """Interpolants.at, perspective-correct: the value planes divided by the 1/w plane."""
    k, c = len(triangle), values.shape[2]
    out = np.empty((k, c), dtype=np.float32)
    for i in range(k):
        t, xf, yf = triangle[i], F32(x[i]), F32(y[i])
        w = _plane(inv_w, t, 0, xf, yf)
        for j in range(c):
            out[i, j] = _plane(values, t, j, xf, yf) / w
    return out


@jit
def quad_derivatives(values, inv_w, perspective, triangle, x, y):
    """Interpolants.quad_derivatives: the quad's first pixel subtracted from its x and y
    neighbours, each on this fragment's triangle's planes -> ((k, c), (k, c))."""
    k, c = len(triangle), values.shape[2]
    dx = np.empty((k, c), dtype=np.float32)
    dy = np.empty((k, c), dtype=np.float32)
    for i in range(k):
        t = triangle[i]
        x0, y0 = x[i] & ~1, y[i] & ~1
        xa, ya, xb = F32(x0), F32(y0), F32(x0 + 1)
        yb = F32(y0 + 1)
        wa = wx = wy = ONE
        if perspective:
            wa = _plane(inv_w, t, 0, xa, ya)
            wx = _plane(inv_w, t, 0, xb, ya)
            wy = _plane(inv_w, t, 0, xa, yb)
        for j in range(c):
            base = _plane(values, t, j, xa, ya)
            right = _plane(values, t, j, xb, ya)
            up = _plane(values, t, j, xa, yb)
            if perspective:
                base, right, up = base / wa, right / wx, up / wy
            dx[i, j] = right - base
            dy[i, j] = up - base
    return dx, dy


# --- lighting (shading.illuminate), split around numpy's power --------------------------------
@helper
def _dot(a0, a1, a2, b0, b1, b2):
    return (a0 * b0 + a1 * b1) + a2 * b2


@helper
def _max0(v):
    # np.maximum(v, 0): NaN propagates
    return v if (v >= ZERO or v != v) else ZERO


@jit
def light_terms(P, N, eye, vectors, count, attenuation, coefficients, blinn, seed, inverse_square, gl):
    """shading.illuminate up to the highlight's power: per light p and point i, N.L, the
    specular cosine s (R.V, or N.H for Blinn) and the attenuation, each (count, k) float32."""
    k = len(P)
    n_dot_l = np.empty((count, k), dtype=np.float32)
    cosine = np.empty((count, k), dtype=np.float32)
    att = np.empty((count, k), dtype=np.float32)
    kc, kl, kq = coefficients[0], coefficients[1], coefficients[2]
    for i in range(k):
        e0, e1, e2 = eye[0] - P[i, 0], eye[1] - P[i, 1], eye[2] - P[i, 2]
        d_eye = np.sqrt(_dot(e0, e1, e2, e0, e1, e2))
        r = ONE / d_eye
        v0, v1, v2 = e0 * r, e1 * r, e2 * r
        n0, n1, n2 = N[i, 0], N[i, 1], N[i, 2]
        for p in range(count):
            if vectors[p, 3] == ZERO:
                l0, l1, l2 = vectors[p, 0], vectors[p, 1], vectors[p, 2]
                a = ONE
            else:
                t0, t1, t2 = vectors[p, 0] - P[i, 0], vectors[p, 1] - P[i, 1], vectors[p, 2] - P[i, 2]
                d = np.sqrt(_dot(t0, t1, t2, t0, t1, t2))
                l0, l1, l2 = t0 / d, t1 / d, t2 / d
                if attenuation == inverse_square:
                    a = ONE / (d * d)
                elif attenuation == seed:
                    s = d + d_eye
                    a = ONE / (s * s)
                elif attenuation == gl:
                    a = ONE / ((kc + kl * d) + (kq * d) * d)
                else:
                    a = ONE
            n_dot_l[p, i] = _dot(n0, n1, n2, l0, l1, l2)
            if blinn:
                h0, h1, h2 = l0 + v0, l1 + v1, l2 + v2
                rh = ONE / np.sqrt(_dot(h0, h1, h2, h0, h1, h2))
                cosine[p, i] = _dot(n0, n1, n2, h0 * rh, h1 * rh, h2 * rh)
            else:
                # reflect(-L, N) = -L - 2 dot(N, -L) N
                m0, m1, m2 = -l0, -l1, -l2
                q = TWO * _dot(n0, n1, n2, m0, m1, m2)
                cosine[p, i] = _dot(m0 - q * n0, m1 - q * n1, m2 - q * n2, v0, v1, v2)
            att[p, i] = a
    return n_dot_l, cosine, att


@jit
def light_sums(n_dot_l, highlight, att, ambient, diffuse_terms, specular_terms):
    """shading.illuminate's sums over the lights: ((k, 3), (k, 3)) ambient + diffuse, specular."""
    count, k = n_dot_l.shape
    diffuse = np.empty((k, 3), dtype=np.float32)
    specular = np.empty((k, 3), dtype=np.float32)
    for i in range(k):
        for c in range(3):
            dsum, ssum = ambient[c], ZERO
            for p in range(count):
                dsum = dsum + att[p, i] * (diffuse_terms[p, c] * _max0(n_dot_l[p, i]))
                ssum = ssum + att[p, i] * (specular_terms[p, c] * highlight[p, i])
            diffuse[i, c] = dsum
            specular[i, c] = ssum
    return diffuse, specular


# --- texture filtering (texture.bilinear8) -----------------------------------------------------
@helper
def _fixed8(u):
    # floor(float64(u) 256 + 1/2) as int64; NaN and out-of-range give INT64_MIN, as numpy's cast does here
    q = np.floor(np.float64(u) * WEIGHT_ONE + 0.5)
    if not (q > -TWO_63 and q < TWO_63):
        return INT64_MIN
    return np.int64(q)


@helper
def _wrap(i, size, mode, power_of_two):
    if mode == WRAP_REPEAT:
        return i & (size - 1) if power_of_two else i % size
    if mode == WRAP_CLAMP:
        return min(max(i, 0), size - 1)
    m = i % (2 * size)
    return m if m < size else 2 * size - 1 - m


@helper
def _lerp8(x, y, weight):
    return x + (((y - x) * weight + WEIGHT_HALF) >> WEIGHT_BITS)


@helper
def _bilinear(texels, offset, width, height, width_f, height_f, power_of_two, lv, s, t, wrap, out, i):
    # texture.bilinear8 of one point (s, t) on level lv, into out[i]
    w, h = width[lv], height[lv]
    qu = _fixed8(s * width_f[lv] - HALF_F)
    qv = _fixed8(t * height_f[lv] - HALF_F)
    i0, j0 = qu >> WEIGHT_BITS, qv >> WEIGHT_BITS
    a, b = qu & (WEIGHT_ONE - 1), qv & (WEIGHT_ONE - 1)
    c0, c1 = _wrap(i0, w, wrap, power_of_two), _wrap(i0 + 1, w, wrap, power_of_two)
    r0 = _wrap(j0, h, wrap, power_of_two) * w + offset[lv]
    r1 = _wrap(j0 + 1, h, wrap, power_of_two) * w + offset[lv]
    for c in range(4):
        bottom = _lerp8(np.int32(texels[r0 + c0, c]), np.int32(texels[r0 + c1, c]), a)
        top = _lerp8(np.int32(texels[r1 + c0, c]), np.int32(texels[r1 + c1, c]), a)
        out[i, c] = _lerp8(bottom, top, b)


@jit
def bilinear8(texels, offset, width, height, width_f, height_f, power_of_two, level, st, wrap):
    """texture.bilinear8: (k, 4) int32 8-bit bilinear samples at (k, 2) float32 (s, t) on the
    (k,) mipmap ``level`` of a LevelTable's arrays (its uint8 texels); ``wrap`` a WRAP_* code."""
    k = len(st)
    out = np.empty((k, 4), dtype=np.int32)
    for i in range(k):
        _bilinear(texels, offset, width, height, width_f, height_f, power_of_two, level[i], st[i, 0], st[i, 1], wrap,
                  out, i)
    return out


# --- vectors (shading.normalize) ----------------------------------------------------------------
@jit
def normalize(v):
    """shading.normalize of (k, 3) float32 rows: v * (1 / sqrt(dot(v, v)))."""
    out = np.empty((len(v), 3), dtype=np.float32)
    for i in range(len(v)):
        r = ONE / np.sqrt(_dot(v[i, 0], v[i, 1], v[i, 2], v[i, 0], v[i, 1], v[i, 2]))
        out[i, 0], out[i, 1], out[i, 2] = v[i, 0] * r, v[i, 1] * r, v[i, 2] * r
    return out


# --- framebuffer writes (state.float_to_unorm8, fragment_ops.VisibilityBuffer) -------------------
UNORM8_MAX = F32(255.0)


@jit
def float_to_unorm8(c):
    """state.float_to_unorm8 of a C-contiguous float32 array: NaN to 0, clamp to [0, 1], round(c 255)."""
    flat = c.reshape(-1)
    out = np.empty(flat.size, dtype=np.uint8)
    for i in range(flat.size):
        v = flat[i]
        if v != v:
            v = ZERO
        v = min(max(v, ZERO), ONE)
        out[i] = np.uint8(np.rint(v * UNORM8_MAX))
    return out.reshape(c.shape)


@jit
def keep_minimum(key_buffer, pixel, key):
    """np.minimum.at(key_buffer, pixel, key): each pixel keeps the smallest key."""
    for i in range(len(pixel)):
        p = pixel[i]
        if key[i] < key_buffer[p]:
            key_buffer[p] = key[i]


# --- mipmapping (texture.level_of_detail, texture.sample) ---------------------------------------
LOD_FRACTION_BITS = 8  # texture.LOD_FRACTION_BITS


@helper
def _fast_log2(x):
    # texture.fast_log2: x = m 2^e, m in [0.5, 1): (e - 1) + (2 m - 1), summed in float64 as numpy
    # promotes int32 + float32, then rounded to float32
    if not x > ZERO:  # zero, negative or NaN: np.where(x > 0, ..., -inf)
        return F32(-np.inf)
    if x == np.inf:
        return F32(np.inf)
    # float64 frexp of a float32 gives its mantissa exactly, and 2 m - 1 is exact in either width
    mantissa, exponent = math.frexp(np.float64(x))
    return F32(np.float64(exponent - 1) + (2.0 * mantissa - 1.0))


@jit
def level_of_detail(dst_dx, dst_dy, scale_s, scale_t):
    """texture.level_of_detail: (k,) float32 lambda = 0.5 fast_log2(max(|d(u, v)/dx|^2, |d(u, v)/dy|^2))."""
    k = len(dst_dx)
    out = np.empty(k, dtype=np.float32)
    for i in range(k):
        ax, ay = dst_dx[i, 0] * scale_s, dst_dx[i, 1] * scale_t
        bx, by = dst_dy[i, 0] * scale_s, dst_dy[i, 1] * scale_t
        along_x, along_y = ax * ax + ay * ay, bx * bx + by * by
        rho2 = along_x if (along_x >= along_y or along_x != along_x) else along_y  # np.maximum: NaN wins
        out[i] = HALF_F * _fast_log2(rho2)
    return out


@jit
def mipmap8(texels, offset, width, height, width_f, height_f, power_of_two, st, lod, top, wrap):
    """texture.sample's GL_LINEAR_MIPMAP_LINEAR in 8 bits: (k, 4) int32 from (k, 2) float32
    (s, t) and (k,) float32 lambda; ``top`` the last level. lambda in fixed point, truncated,
    picks level d0 and the weight of d0 + 1, which is sampled only where that weight is not 0."""
    k = len(st)
    out = np.empty((k, 4), dtype=np.int32)
    upper = np.empty((1, 4), dtype=np.int32)
    upper_limit = np.float64(top) + 1.0
    for i in range(k):
        v = np.float64(lod[i])
        if v != v:
            v = 0.0  # nan_to_num: NaN coordinates sample level 0
        v = min(max(v, 0.0), upper_limit)
        fixed = np.int64(min(max(np.floor(v * (1 << LOD_FRACTION_BITS)), 0.0), np.float64(top << LOD_FRACTION_BITS)))
        level = fixed >> LOD_FRACTION_BITS
        weight = (fixed & ((1 << LOD_FRACTION_BITS) - 1)) << (WEIGHT_BITS - LOD_FRACTION_BITS)
        _bilinear(texels, offset, width, height, width_f, height_f, power_of_two, level, st[i, 0], st[i, 1], wrap, out, i)
        if weight > 0:
            _bilinear(texels, offset, width, height, width_f, height_f, power_of_two, min(level + 1, top), st[i, 0],
                      st[i, 1], wrap, upper, 0)
            for c in range(4):
                out[i, c] = _lerp8(out[i, c], upper[0, c], weight)
    return out


# --- rasterization (raster._grid_fragments over any box) -------------------------------------
@jit
def box_fragments(sel, x0, y0, box_w, box_h, A, B, C):
    """The centres inside triangles ``sel`` (raster.rasterize's rule: E_k = A_k i + B_k j + C_k
    >= 0 on all three edges, exact in int64), each triangle's box scanned row by row, in the
    order triangle, row, column -> (triangle (k,), x (k,), y (k,)) int64."""
    count = np.zeros(len(sel), dtype=np.int64)
    for n in range(len(sel)):  # first pass: how many fragments each triangle has
        t = sel[n]
        for j in range(y0[t], y0[t] + box_h[t]):
            e0 = A[t, 0] * x0[t] + B[t, 0] * j + C[t, 0]
            e1 = A[t, 1] * x0[t] + B[t, 1] * j + C[t, 1]
            e2 = A[t, 2] * x0[t] + B[t, 2] * j + C[t, 2]
            for _ in range(box_w[t]):
                if e0 >= 0 and e1 >= 0 and e2 >= 0:
                    count[n] += 1
                e0 += A[t, 0]
                e1 += A[t, 1]
                e2 += A[t, 2]
    total = count.sum()
    triangle = np.empty(total, dtype=np.int64)
    x = np.empty(total, dtype=np.int64)
    y = np.empty(total, dtype=np.int64)
    k = 0
    for n in range(len(sel)):
        t = sel[n]
        for j in range(y0[t], y0[t] + box_h[t]):
            e0 = A[t, 0] * x0[t] + B[t, 0] * j + C[t, 0]
            e1 = A[t, 1] * x0[t] + B[t, 1] * j + C[t, 1]
            e2 = A[t, 2] * x0[t] + B[t, 2] * j + C[t, 2]
            for i in range(x0[t], x0[t] + box_w[t]):
                if e0 >= 0 and e1 >= 0 and e2 >= 0:
                    triangle[k], x[k], y[k] = t, i, j
                    k += 1
                e0 += A[t, 0]
                e1 += A[t, 1]
                e2 += A[t, 2]
    return triangle, x, y


@jit
def fixed_to_depth(d, depth_max):
    """state.fixed_to_depth: the depth buffer's fixed point over (2^24 - 1), in float64, as float32."""
    flat = d.reshape(-1)
    out = np.empty(flat.size, dtype=np.float32)
    scale = np.float64(depth_max)
    for i in range(flat.size):
        out[i] = np.float32(np.float64(flat[i]) / scale)
    return out.reshape(d.shape)


# --- blending (fragment_ops.blend) ---------------------------------------------------------------
@helper
def _mul8(x, y):
    p = x * y
    return (p + (p >> 8) + 128) >> 8


@jit
def blend_sorted(color, pixel, src):
    """fragment_ops.blend's 8-bit SRC_ALPHA, ONE_MINUS_SRC_ALPHA blend of (k, 4) int32 fragments
    ``src`` into (H * W, 4) uint8 ``color``, one fragment after another; ``pixel`` sorted with
    each pixel's fragments in primitive order, so each pixel sees its layers in blend()'s order."""
    for n in range(len(pixel)):
        p = pixel[n]
        a = src[n, 3]
        for c in range(3):
            color[p, c] = min(_mul8(src[n, c], a) + _mul8(np.int32(color[p, c]), 255 - a), 255)
        color[p, 3] = min(a + _mul8(np.int32(color[p, 3]), 255 - a), 255)


# --- rasterization, depth and the visibility buffer in one loop ----------------------------------
PRIMITIVE_BITS = 40  # fragment_ops.PRIMITIVE_BITS


@helper
def _depth_fixed(z, depth_max):
    # state.depth_to_fixed of a finite z: round(clamp(z, 0, 1) (2^24 - 1)) in float64
    v = min(max(np.float64(z), 0.0), 1.0)
    return np.uint64(np.rint(v * depth_max))


@jit
def visibility_spans(x0, y0, box_w, box_h, A, B, C, depth_plane, first, width, key_buffer, depth_before,
                     cleared, lequal, depth_max, rank_limit):
    """raster.rasterize, the depth plane at each fragment (depth_to_fixed of raster.evaluate_planes)
    and VisibilityBuffer.depth_test in one loop over every triangle: each row of its box is one
    span, its ends solved exactly from the edges (as raster._span_fragments does), and each
    fragment that passes GL_LESS (GL_LEQUAL) keeps the smaller key ``depth << 40 | rank``.
    ``depth_before``: the depth buffer before the batch, one value (``cleared``) or one per pixel."""
    for t in range(len(x0)):
        rank = np.uint64(first + t)
        if lequal:
            rank = np.uint64(rank_limit) - rank  # the latest primitive has the smallest key
        for j in range(y0[t], y0[t] + box_h[t]):
            lo, hi = x0[t], x0[t] + box_w[t] - 1
            for k in range(3):
                a, rest = A[t, k], B[t, k] * j + C[t, k]  # a i + rest >= 0
                if a > 0:
                    lo = max(lo, -(rest // a))
                elif a < 0:
                    hi = min(hi, rest // -a)
                elif rest < 0:
                    hi = lo - 1
            yf = F32(j)
            for i in range(lo, hi + 1):
                z = (depth_plane[0, t, 0] * F32(i) + depth_plane[2, t, 0]) + depth_plane[1, t, 0] * yf
                fixed = _depth_fixed(z, depth_max)
                p = j * width + i
                before = depth_before[0] if cleared else depth_before[p]
                if fixed < before or (lequal and fixed == before):
                    key = (fixed << np.uint64(PRIMITIVE_BITS)) | rank
                    if key < key_buffer[p]:
                        key_buffer[p] = key


# --- the fragment's colour (shading.fragment_color) ----------------------------------------------
@jit
def fragment_color(diffuse, albedo, specular, emission, opacity):
    """shading.fragment_color: (k, 4) float32 clamp((diffuse albedo.rgb + specular) + emission, 0, 1)
    and opacity albedo.a; a NaN stays NaN, as np.clip leaves it."""
    k = len(diffuse)
    out = np.empty((k, 4), dtype=np.float32)
    for i in range(k):
        for c in range(3):
            v = (diffuse[i, c] * albedo[i, c] + specular[i, c]) + emission[c]
            if v < ZERO:
                v = ZERO
            elif v > ONE:
                v = ONE
            out[i, c] = v
        out[i, 3] = opacity * albedo[i, 3]
    return out


# --- what a visibility buffer kept (fragment_ops.VisibilityBuffer.winners) -----------------------
@jit
def winners(key_buffer, empty, lequal, rank_limit):
    """(pixel, primitive, depth_fixed) of every pixel whose key is not ``empty``, pixels ascending."""
    n = 0
    for p in range(len(key_buffer)):
        if key_buffer[p] != empty:
            n += 1
    pixel = np.empty(n, dtype=np.int64)
    primitive = np.empty(n, dtype=np.int64)
    depth = np.empty(n, dtype=np.uint32)
    mask = np.uint64((1 << PRIMITIVE_BITS) - 1)
    n = 0
    for p in range(len(key_buffer)):
        key = key_buffer[p]
        if key != empty:
            rank = key & mask
            if lequal:
                rank = np.uint64(rank_limit) - rank
            pixel[n], primitive[n], depth[n] = p, np.int64(rank), np.uint32(key >> np.uint64(PRIMITIVE_BITS))
            n += 1
    return pixel, primitive, depth


TEXEL_SCALE = F32(1.0 / 255.0)  # texture.to_float's reciprocal


@jit
def to_float(values8):
    """texture.to_float: (k, 4) 8-bit filter results times float32(1/255), as float32."""
    out = np.empty(values8.shape, dtype=np.float32)
    for i in range(values8.shape[0]):
        for c in range(values8.shape[1]):
            out[i, c] = F32(values8[i, c]) * TEXEL_SCALE
    return out
