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


# --- vertex processing (programs.mat_vec), clipping's outcodes, the viewport transform ------------
@jit
def mat_vec(m, v):
    """programs.mat_vec: GLSL ``M * v`` for (r, c) float32 M and (n, c) float32 v -> (n, r),
    each row summed left to right: ((m0 x + m1 y) + m2 z) + m3 w."""
    n, r, c = v.shape[0], m.shape[0], m.shape[1]
    out = np.empty((n, r), dtype=np.float32)
    for i in range(n):
        for row in range(r):
            acc = v[i, 0] * m[row, 0]
            for col in range(1, c):
                acc = acc + v[i, col] * m[row, col]
            out[i, row] = acc
    return out


@jit
def classify_triangles(faces, clip):
    """clipping.clip_indexed's test of (m, 3) triangles of (n, 4) float32 clip coordinates against
    the view volume, from each vertex's outcode as _view_volume_outcodes computes it -> (accepted
    (m,) bool: finite and wholly inside, straddling (s,) int64: finite, partly inside, all_or (m,)
    int64: the planes its vertices are outside of). A vertex with a NaN or infinite coordinate
    makes its triangle neither."""
    n = len(clip)
    codes = np.empty(n, dtype=np.int64)
    for i in range(n):
        x, y, z, w = clip[i, 0], clip[i, 1], clip[i, 2], clip[i, 3]
        if np.isfinite(x) and np.isfinite(y) and np.isfinite(z) and np.isfinite(w):
            codes[i] = ((z + w < ZERO) | ((w - z < ZERO) << 1) | ((x + w < ZERO) << 2) | ((w - x < ZERO) << 3)
                        | ((y + w < ZERO) << 4) | ((w - y < ZERO) << 5))
        else:
            codes[i] = -1
    m = len(faces)
    accepted = np.empty(m, dtype=np.bool_)
    all_or = np.empty(m, dtype=np.int64)
    straddling = np.empty(m, dtype=np.int64)
    s = 0
    for t in range(m):
        a, b, c = codes[faces[t, 0]], codes[faces[t, 1]], codes[faces[t, 2]]
        finite = a >= 0 and b >= 0 and c >= 0
        all_or[t] = a | b | c if finite else 0
        accepted[t] = finite and all_or[t] == 0
        if finite and (a & b & c) == 0 and all_or[t] != 0:
            straddling[s] = t
            s += 1
    return accepted, straddling[:s], all_or


@jit
def viewport_transform(clip, half, centre):
    """raster.viewport_transform: (n, 4) float32 clip coordinates -> (n, 3) float32 window ones:
    ndc = c * float32(1 / w), then ndc half + centre in float64, rounded once to float32."""
    n = len(clip)
    out = np.empty((n, 3), dtype=np.float32)
    for i in range(n):
        inv_w = ONE / clip[i, 3]
        for c in range(3):
            out[i, c] = F32(np.float64(clip[i, c] * inv_w) * np.float64(half[c]) + np.float64(centre[c]))
    return out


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
    neighbours, each on this fragment's triangle's planes -> ((k, c), (k, c)). A fragment of the
    same triangle and quad as the one before it (its neighbour in a row) copies its derivatives."""
    k, c = len(triangle), values.shape[2]
    dx = np.empty((k, c), dtype=np.float32)
    dy = np.empty((k, c), dtype=np.float32)
    for i in range(k):
        t = triangle[i]
        x0, y0 = x[i] & ~1, y[i] & ~1
        if i and t == triangle[i - 1] and x0 == x[i - 1] & ~1 and y0 == y[i - 1] & ~1:
            for j in range(c):
                dx[i, j], dy[i, j] = dx[i - 1, j], dy[i - 1, j]
            continue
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
def light_terms(P, N, eye, vectors, count, attenuation, coefficients, blinn, seed, inverse_square, gl, zero_below):
    """shading.illuminate up to the highlight's power: per light p and point i, N.L and the
    attenuation, each (count, k) float32, and where the highlight is lit (N.L > 0 and s above
    ``zero_below``, shading._highlight's test): the flat indices p k + i and the specular cosine
    s there (R.V, or N.H for Blinn), for numpy to raise to the shininess."""
    k = len(P)
    n_dot_l = np.empty((count, k), dtype=np.float32)
    att = np.empty((count, k), dtype=np.float32)
    lit = np.empty(count * k, dtype=np.int64)
    lit_cosine = np.empty(count * k, dtype=np.float32)
    n = 0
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
            nl = _dot(n0, n1, n2, l0, l1, l2)
            n_dot_l[p, i] = nl
            if blinn:
                h0, h1, h2 = l0 + v0, l1 + v1, l2 + v2
                rh = ONE / np.sqrt(_dot(h0, h1, h2, h0, h1, h2))
                cosine = _dot(n0, n1, n2, h0 * rh, h1 * rh, h2 * rh)
            else:
                # reflect(-L, N) = -L - 2 dot(N, -L) N
                m0, m1, m2 = -l0, -l1, -l2
                q = TWO * _dot(n0, n1, n2, m0, m1, m2)
                cosine = _dot(m0 - q * n0, m1 - q * n1, m2 - q * n2, v0, v1, v2)
            att[p, i] = a
            if nl > ZERO and cosine > zero_below:
                lit[n], lit_cosine[n] = p * k + i, cosine
                n += 1
    return n_dot_l, att, lit[:n], lit_cosine[:n]


@jit
def light_sums(n_dot_l, lit, lit_highlight, att, ambient, diffuse_terms, specular_terms):
    """shading.illuminate's sums over the lights: ((k, 3), (k, 3)) ambient + diffuse, specular;
    the highlight is ``lit_highlight`` at the flat indices ``lit`` of (count, k), 0 elsewhere."""
    count, k = n_dot_l.shape
    highlight = np.zeros(count * k, dtype=np.float32)
    for n in range(len(lit)):
        highlight[lit[n]] = lit_highlight[n]
    highlight = highlight.reshape((count, k))
    diffuse = np.empty((k, 3), dtype=np.float32)
    specular = np.empty((k, 3), dtype=np.float32)
    for i in range(k):
        # each channel's sum in the lights' order, as numpy adds them light by light
        d0, d1, d2 = ambient[0], ambient[1], ambient[2]
        s0 = s1 = s2 = ZERO
        for p in range(count):
            a, nl, h = att[p, i], _max0(n_dot_l[p, i]), highlight[p, i]
            d0 = d0 + a * (diffuse_terms[p, 0] * nl)
            d1 = d1 + a * (diffuse_terms[p, 1] * nl)
            d2 = d2 + a * (diffuse_terms[p, 2] * nl)
            s0 = s0 + a * (specular_terms[p, 0] * h)
            s1 = s1 + a * (specular_terms[p, 1] * h)
            s2 = s2 + a * (specular_terms[p, 2] * h)
        diffuse[i, 0], diffuse[i, 1], diffuse[i, 2] = d0, d1, d2
        specular[i, 0], specular[i, 1], specular[i, 2] = s0, s1, s2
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


# A texel's four 8-bit channels in the four 16-bit lanes of one uint64 (texture.LevelTable.lanes),
# so that one integer expression filters all four. With x, y < 256 and 0 <= a < 256, lerp8's
# x + (((y - x) a + 128) >> 8) equals (x (256 - a) + y a + 128) >> 8 (x is a whole number, so
# it moves inside the floor); that sum stays below 2^16, so no lane carries into the next.
LANE_ROUND = np.uint64(0x0080_0080_0080_0080)
LANE_LOW8 = np.uint64(0x00FF_00FF_00FF_00FF)


@helper
def _lerp_lanes(x, y, weight):
    # _lerp8 of each lane of x and y
    a = np.uint64(weight)
    return ((x * (np.uint64(WEIGHT_ONE) - a) + y * a + LANE_ROUND) >> np.uint64(WEIGHT_BITS)) & LANE_LOW8


@helper
def _lane(lanes, c):
    return np.int32((lanes >> np.uint64(16 * c)) & np.uint64(0xFF))


@helper
def _bilinear(lanes, offset, width, height, width_f, height_f, power_of_two, lv, s, t, wrap):
    # texture.bilinear8 of one point (s, t) on level lv, as lanes
    w, h = width[lv], height[lv]
    qu = _fixed8(s * width_f[lv] - HALF_F)
    qv = _fixed8(t * height_f[lv] - HALF_F)
    i0, j0 = qu >> WEIGHT_BITS, qv >> WEIGHT_BITS
    a, b = qu & (WEIGHT_ONE - 1), qv & (WEIGHT_ONE - 1)
    c0, c1 = _wrap(i0, w, wrap, power_of_two), _wrap(i0 + 1, w, wrap, power_of_two)
    r0 = _wrap(j0, h, wrap, power_of_two) * w + offset[lv]
    r1 = _wrap(j0 + 1, h, wrap, power_of_two) * w + offset[lv]
    bottom = _lerp_lanes(lanes[r0 + c0], lanes[r0 + c1], a)
    top = _lerp_lanes(lanes[r1 + c0], lanes[r1 + c1], a)
    return _lerp_lanes(bottom, top, b)


@jit
def bilinear8(lanes, offset, width, height, width_f, height_f, power_of_two, level, st, wrap):
    """texture.bilinear8: (k, 4) int32 8-bit bilinear samples at (k, 2) float32 (s, t) on the
    (k,) mipmap ``level`` of a LevelTable's arrays (its texels as lanes); ``wrap`` a WRAP_* code."""
    k = len(st)
    out = np.empty((k, 4), dtype=np.int32)
    for i in range(k):
        v = _bilinear(lanes, offset, width, height, width_f, height_f, power_of_two, level[i], st[i, 0], st[i, 1], wrap)
        for c in range(4):
            out[i, c] = _lane(v, c)
    return out


@helper
def _height(lanes, offset, width, height, width_f, height_f, power_of_two, s, t, wrap):
    # textureLod(bump, st, 0.0).r: level 0's bilinear red channel, as texture.to_float scales it
    return F32(_lane(_bilinear(lanes, offset, width, height, width_f, height_f, power_of_two, 0, s, t, wrap), 0)) \
        * TEXEL_SCALE


@helper
def _unit(v0, v1, v2):
    r = ONE / np.sqrt(_dot(v0, v1, v2, v0, v1, v2))
    return v0 * r, v1 * r, v2 * r


@jit
def bumped(N, tangent, uv, texel_u, texel_v, bump_scale, lanes, offset, width, height, width_f, height_f,
           power_of_two, wrap):
    """programs.bumped with a bilinear bump map: (k, 3) float32 unit normals N, (k, 4) tangents,
    (k, 2) texture coordinates -> (k, 3) float32 N' = normalize(N - scale (dh/du T + dh/dv B)),
    the four height taps filtered as bilinear8 on level 0 of a LevelTable."""
    k = len(N)
    out = np.empty((k, 3), dtype=np.float32)
    for i in range(k):
        n0, n1, n2 = N[i, 0], N[i, 1], N[i, 2]
        t0, t1, t2 = tangent[i, 0], tangent[i, 1], tangent[i, 2]
        d = _dot(n0, n1, n2, t0, t1, t2)
        t0, t1, t2 = _unit(t0 - n0 * d, t1 - n1 * d, t2 - n2 * d)
        w = tangent[i, 3]
        b0, b1, b2 = w * (n1 * t2 - n2 * t1), w * (n2 * t0 - n0 * t2), w * (n0 * t1 - n1 * t0)
        s, t = uv[i, 0], uv[i, 1]
        right = _height(lanes, offset, width, height, width_f, height_f, power_of_two, s + texel_u, t + ZERO, wrap)
        left = _height(lanes, offset, width, height, width_f, height_f, power_of_two, s - texel_u, t - ZERO, wrap)
        up = _height(lanes, offset, width, height, width_f, height_f, power_of_two, s + ZERO, t + texel_v, wrap)
        down = _height(lanes, offset, width, height, width_f, height_f, power_of_two, s - ZERO, t - texel_v, wrap)
        dh_du = HALF_F * (right - left)
        dh_dv = HALF_F * (up - down)
        out[i, 0], out[i, 1], out[i, 2] = _unit(n0 - bump_scale * (dh_du * t0 + dh_dv * b0),
                                                n1 - bump_scale * (dh_du * t1 + dh_dv * b1),
                                                n2 - bump_scale * (dh_du * t2 + dh_dv * b2))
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
def write_unorm8(color, pixel, rgba):
    """fragment_ops.write_color: (k, 4) float32 ``rgba`` as state.float_to_unorm8 converts it,
    stored at rows ``pixel`` of the (H * W, 4) uint8 ``color``."""
    for i in range(len(pixel)):
        p = pixel[i]
        for c in range(4):
            v = rgba[i, c]
            if v != v:
                v = ZERO
            v = min(max(v, ZERO), ONE)
            color[p, c] = np.uint8(np.rint(v * UNORM8_MAX))


@jit
def pixel_coordinates(pixel, width):
    """raster.pixel_coordinates: (x, y) of flat pixel indices; without a division per pixel
    while the indices ascend (a visibility buffer's winners do)."""
    k = len(pixel)
    x = np.empty(k, dtype=np.int64)
    y = np.empty(k, dtype=np.int64)
    row, start = 0, 0  # the row of the last pixel, and the index of its first pixel
    for i in range(k):
        p = pixel[i]
        if p < start or p >= start + width:
            if start + width <= p < start + 2 * width:
                row, start = row + 1, start + width
            else:
                row = p // width
                start = row * width
        x[i], y[i] = p - start, row
    return x, y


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


MANTISSA_SCALE = 2.0 ** -23  # a float32's 23 mantissa bits as the fraction they stand for


@jit
def level_of_detail(dst_dx, dst_dy, scale_s, scale_t):
    """texture.level_of_detail: (k,) float32 lambda = 0.5 fast_log2(max(|d(u, v)/dx|^2, |d(u, v)/dy|^2))."""
    k = len(dst_dx)
    out = np.empty(k, dtype=np.float32)
    rho2 = np.empty(k, dtype=np.float32)
    for i in range(k):
        ax, ay = dst_dx[i, 0] * scale_s, dst_dx[i, 1] * scale_t
        bx, by = dst_dy[i, 0] * scale_s, dst_dy[i, 1] * scale_t
        along_x, along_y = ax * ax + ay * ay, bx * bx + by * by
        rho2[i] = along_x if (along_x >= along_y or along_x != along_x) else along_y  # np.maximum: NaN wins
    bits = rho2.view(np.uint32)
    for i in range(k):
        # a normal x = (1 + f) 2^(E - 127) has m = (1 + f) / 2 and e = E - 126, so _fast_log2's
        # (e - 1) + (2 m - 1) is (E - 127) + f, read from the bits (exact in float64) without frexp
        biased = np.int64((bits[i] >> 23) & 0xFF)
        if rho2[i] > ZERO and 0 < biased < 0xFF:
            out[i] = HALF_F * F32(np.float64(biased - 127) + np.float64(bits[i] & 0x7FFFFF) * MANTISSA_SCALE)
        else:  # zero, subnormal, infinite, negative or NaN
            out[i] = HALF_F * _fast_log2(rho2[i])
    return out


@jit
def mipmap(lanes, offset, width, height, width_f, height_f, power_of_two, st, lod, top, wrap):
    """texture.sample's GL_LINEAR_MIPMAP_LINEAR: (k, 4) float32 (texture.to_float of the 8-bit
    filter result) from (k, 2) float32 (s, t) and (k,) float32 lambda; ``top`` the last level.
    lambda in fixed point, truncated, picks level d0 and the weight of d0 + 1, which is sampled
    only where that weight is not 0."""
    k = len(st)
    out = np.empty((k, 4), dtype=np.float32)
    upper_limit = np.float64(top) + 1.0
    for i in range(k):
        v = np.float64(lod[i])
        if v != v:
            v = 0.0  # nan_to_num: NaN coordinates sample level 0
        v = min(max(v, 0.0), upper_limit)
        fixed = np.int64(min(max(np.floor(v * (1 << LOD_FRACTION_BITS)), 0.0), np.float64(top << LOD_FRACTION_BITS)))
        level = fixed >> LOD_FRACTION_BITS
        weight = (fixed & ((1 << LOD_FRACTION_BITS) - 1)) << (WEIGHT_BITS - LOD_FRACTION_BITS)
        texel = _bilinear(lanes, offset, width, height, width_f, height_f, power_of_two, level, st[i, 0], st[i, 1], wrap)
        if weight > 0:
            upper = _bilinear(lanes, offset, width, height, width_f, height_f, power_of_two, min(level + 1, top),
                              st[i, 0], st[i, 1], wrap)
            texel = _lerp_lanes(texel, upper, weight)
        for c in range(4):
            out[i, c] = F32(_lane(texel, c)) * TEXEL_SCALE
    return out


# --- triangle setup and plane equations (raster.setup_indexed, raster.planes) -------------------
@jit
def setup_triangles(Xv, Yv, faces, ccw_is_front, cull_front, cull_back):
    """raster.setup_indexed after snapping: (m, 3) triangles of snapped vertices Xv, Yv (n,) int64
    -> (index, X, Y, corner, area2, front) of the triangles kept (non-zero area, not culled),
    made counter-clockwise by swapping their last two vertices."""
    m = len(faces)
    index = np.empty(m, dtype=np.int64)
    X = np.empty((m, 3), dtype=np.int64)
    Y = np.empty((m, 3), dtype=np.int64)
    corner = np.empty((m, 3), dtype=np.int64)
    area2 = np.empty(m, dtype=np.int64)
    facing = np.empty(m, dtype=np.bool_)
    n = 0
    for t in range(m):
        a, b, c = faces[t, 0], faces[t, 1], faces[t, 2]
        area = (Xv[b] - Xv[a]) * (Yv[c] - Yv[a]) - (Yv[b] - Yv[a]) * (Xv[c] - Xv[a])  # raster.edge
        front = (area > 0) == ccw_is_front
        if area == 0 or (cull_front and front) or (cull_back and not front):
            continue
        if area < 0:  # clockwise: rasterized with its last two vertices swapped
            b, c = c, b
        index[n], area2[n], facing[n] = t, abs(area), front
        corner[n, 0], corner[n, 1], corner[n, 2] = (0, 1, 2) if area > 0 else (0, 2, 1)
        X[n, 0], X[n, 1], X[n, 2] = Xv[a], Xv[b], Xv[c]
        Y[n, 0], Y[n, 1], Y[n, 2] = Yv[a], Yv[b], Yv[c]
        n += 1
    return index[:n], X[:n], Y[:n], corner[:n], area2[:n], facing[:n]


@jit
def planes(window, values):
    """raster.planes: (3, m, c) float32 da/dx, da/dy and a at pixel (0, 0)'s centre of (m, 3, c)
    float32 values over (m, 3, 3) float32 window positions, in raster.planes' float32 order."""
    m, c = values.shape[0], values.shape[2]
    out = np.empty((3, m, c), dtype=np.float32)
    for t in range(m):
        x0, y0 = window[t, 0, 0], window[t, 0, 1]
        dx01, dy01 = x0 - window[t, 1, 0], y0 - window[t, 1, 1]
        dx20, dy20 = window[t, 2, 0] - x0, window[t, 2, 1] - y0
        one_over_area = ONE / (dx01 * dy20 - dx20 * dy01)
        cx, cy = x0 - HALF_F, y0 - HALF_F
        for j in range(c):
            v0 = values[t, 0, j]
            da01, da20 = v0 - values[t, 1, j], values[t, 2, j] - v0
            dadx = (da01 * dy20 - dy01 * da20) * one_over_area
            dady = (da20 * dx01 - dx20 * da01) * one_over_area
            out[0, t, j], out[1, t, j], out[2, t, j] = dadx, dady, v0 - (dadx * cx + dady * cy)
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


SUBPIXEL_ONE = 256  # raster.ONE: 1 << SUBPIXEL_BITS


@helper
def _edge(X, Y, t, a, b):
    # raster.edge_coefficients of edge a->b of triangle t: (A, B, C) with the tie rule folded into C
    dx, dy = X[t, b] - X[t, a], Y[t, b] - Y[t, a]
    owns_ties = dy < 0 or (dy == 0 and dx > 0)
    return -dy * SUBPIXEL_ONE, dx * SUBPIXEL_ONE, dy * X[t, a] - dx * Y[t, a] - (0 if owns_ties else 1)


@jit
def visibility_spans(X, Y, width, height, depth_plane, first, key_buffer, depth_before, cleared, lequal, depth_max,
                     rank_limit):
    """raster.rasterize, the depth plane at each fragment (depth_to_fixed of raster.evaluate_planes)
    and VisibilityBuffer.depth_test in one loop over every triangle (snapped vertices X, Y, (m, 3)
    int64): its box and edges as raster.bounding_boxes and raster.edge_coefficients make them,
    each row of the box one span, its ends solved exactly from the edges (as
    raster._span_fragments does), and each fragment that passes GL_LESS (GL_LEQUAL) keeps the
    smaller key ``depth << 40 | rank``. ``depth_before``: the depth buffer before the batch, one
    value (``cleared``) or one per pixel."""
    A = np.empty(3, dtype=np.int64)
    B = np.empty(3, dtype=np.int64)
    C = np.empty(3, dtype=np.int64)
    for t in range(len(X)):
        x0 = max(-(-min(X[t, 0], X[t, 1], X[t, 2]) // SUBPIXEL_ONE), 0)
        x1 = min(max(X[t, 0], X[t, 1], X[t, 2]) // SUBPIXEL_ONE, width - 1)
        y0 = max(-(-min(Y[t, 0], Y[t, 1], Y[t, 2]) // SUBPIXEL_ONE), 0)
        y1 = min(max(Y[t, 0], Y[t, 1], Y[t, 2]) // SUBPIXEL_ONE, height - 1)
        A[0], B[0], C[0] = _edge(X, Y, t, 1, 2)
        A[1], B[1], C[1] = _edge(X, Y, t, 2, 0)
        A[2], B[2], C[2] = _edge(X, Y, t, 0, 1)
        rank = np.uint64(first + t)
        if lequal:
            rank = np.uint64(rank_limit) - rank  # the latest primitive has the smallest key
        for j in range(y0, y1 + 1):
            lo, hi = x0, x1
            for k in range(3):
                a, rest = A[k], B[k] * j + C[k]  # a i + rest >= 0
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
def winners(key_buffer, start, stop, empty, lequal, rank_limit):
    """(pixel, primitive, depth_fixed) of every pixel in [start, stop) whose key is not
    ``empty``, pixels ascending."""
    pixel = np.empty(stop - start, dtype=np.int64)
    primitive = np.empty(stop - start, dtype=np.int64)
    depth = np.empty(stop - start, dtype=np.uint32)
    mask = np.uint64((1 << PRIMITIVE_BITS) - 1)
    n = 0
    for p in range(start, stop):
        key = key_buffer[p]
        if key != empty:
            rank = key & mask
            if lequal:
                rank = np.uint64(rank_limit) - rank
            pixel[n], primitive[n], depth[n] = p, np.int64(rank), np.uint32(key >> np.uint64(PRIMITIVE_BITS))
            n += 1
    return pixel[:n], primitive[:n], depth[:n]


@jit
def uniform(values):
    """Whether every element of the 1-D ``values`` equals the first (fragment_ops.VisibilityBuffer:
    a cleared depth buffer), in blocks that the compiler vectorises, stopping at the first block
    that differs."""
    first = values[0]
    for start in range(0, len(values), 4096):
        differ = 0
        for i in range(start, min(start + 4096, len(values))):
            differ += values[i] != first
        if differ:
            return False
    return True


TEXEL_SCALE = F32(1.0 / 255.0)  # texture.to_float's reciprocal


@jit
def to_float(values8):
    """texture.to_float: (k, 4) 8-bit filter results times float32(1/255), as float32."""
    out = np.empty(values8.shape, dtype=np.float32)
    for i in range(values8.shape[0]):
        for c in range(values8.shape[1]):
            out[i, c] = F32(values8[i, c]) * TEXEL_SCALE
    return out
