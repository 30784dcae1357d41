"""The numpy twin of shaders/lighting.glsl: the illumination equation, line for line, in float32.

    I = I_a k_a + sum_p att(d_p) I_p (k_d max(N.L_p, 0) + k_s max(R_p.V, 0)^n)

returned in two parts: the ambient and diffuse terms, and the specular terms.

Arrays carry one row per point: P, N are (n, 3) float32. The uniforms are the same packed arrays
the GPU receives (glpipe/lighting.py).
"""
from __future__ import annotations

import numpy as np

from ..lighting import ATTENUATION_IDS, LightArrays, MaterialTerms
from . import kernels

F32 = np.float32


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """GLSL dot() over the last axis, float32 (the order of the sum is GLSL's: x, y, z)."""
    return (a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]) + a[..., 2] * b[..., 2]


def length(v: np.ndarray) -> np.ndarray:
    return np.sqrt(dot(v, v))


def normalize(v: np.ndarray) -> np.ndarray:
    """GLSL normalize(): v * inversesqrt(dot(v, v)); a zero vector gives NaN, as GLSL leaves it
    undefined (no warning: the fragment's result is simply undefined)."""
    if kernels.enabled() and v.ndim == 2 and v.shape[1] == 3 and v.dtype == F32:
        return kernels.get().normalize(v)
    with np.errstate(divide="ignore", invalid="ignore"):
        return v * (F32(1.0) / np.sqrt(dot(v, v)))[..., None]


def reflect(incident: np.ndarray, n: np.ndarray) -> np.ndarray:
    """GLSL reflect(I, N) = I - 2 dot(N, I) N."""
    return incident - (F32(2.0) * dot(n, incident))[..., None] * n


def attenuation(lights: LightArrays, d_light: np.ndarray, d_eye: np.ndarray) -> np.ndarray:
    mode = lights.attenuation
    if mode == ATTENUATION_IDS["inverse_square"]:
        return F32(1.0) / (d_light * d_light)
    if mode == ATTENUATION_IDS["seed"]:
        # the seed's heuristic: d is the light-to-surface plus the surface-to-viewer distance
        d = d_light + d_eye
        return F32(1.0) / (d * d)
    if mode == ATTENUATION_IDS["gl"]:
        kc, kl, kq = lights.coefficients
        return F32(1.0) / (kc + kl * d_light + kq * d_light * d_light)
    return np.ones_like(d_light)


def illuminate(P: np.ndarray, N: np.ndarray, eye: np.ndarray, lights: LightArrays, terms: MaterialTerms,
               shininess: float):
    """GLSL illuminate(): ((n, 3), (n, 3)) float32 unclamped ambient + diffuse and specular parts
    at world points P with unit normals N."""
    P = P.astype(F32, copy=False)
    N = N.astype(F32, copy=False)
    if kernels.enabled() and _all_float32(eye, lights.vectors, lights.coefficients, terms.ambient, terms.diffuse,
                                          terms.specular):
        return _illuminate_compiled(P, N, eye, lights, terms, shininess)
    to_eye = eye.astype(F32) - P
    V = normalize(to_eye)
    diffuse = np.broadcast_to(terms.ambient, P.shape).astype(F32)
    specular = np.zeros(P.shape, dtype=F32)
    n = F32(shininess)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        for p in range(lights.count):
            vector = lights.vectors[p]
            if vector[3] == 0.0:
                L = np.broadcast_to(vector[:3], P.shape)
                att = np.ones(len(P), dtype=F32)
            else:
                to_light = vector[:3] - P
                d = length(to_light)
                L = to_light / d[:, None]
                att = attenuation(lights, d, length(to_eye))
            n_dot_l = dot(N, L)
            if lights.blinn:
                s = dot(N, normalize(L + V))
            else:
                s = dot(reflect(-L, N), V)
            # a light behind the surface (N.L <= 0) gives neither diffuse nor highlight
            highlight = _highlight(n_dot_l, s, n)
            diffuse = diffuse + att[:, None] * (terms.diffuse[p] * np.maximum(n_dot_l, F32(0.0))[:, None])
            specular = specular + att[:, None] * (terms.specular[p] * highlight[:, None])
    return diffuse.astype(F32), specular.astype(F32)


def _all_float32(*arrays) -> bool:
    return all(np.asarray(a).dtype == F32 for a in arrays)


def _highlight(n_dot_l: np.ndarray, s: np.ndarray, shininess: float) -> np.ndarray:
    """The specular highlight max(s, 0)^n where the light is in front (N.L > 0) and s > 0."""
    lit = np.flatnonzero((n_dot_l > 0) & (s > zero_power_below(shininess)))
    highlight = np.zeros(np.shape(s), dtype=F32)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        # the power only where it is used: numpy's float32 power gives each element the same
        # result whatever array it is in (tests/test_kernels.py)
        highlight.reshape(-1)[lit] = np.power(np.asarray(s, dtype=F32).reshape(-1)[lit], F32(shininess))
    return highlight


def zero_power_below(shininess: float) -> np.float32:
    """The s at or below which s^n is +0 in float32 for certain: s^n <= 2^-160, a factor of 2^10
    under half the smallest subnormal, so any pow rounds it to 0. The highlight there is the 0 it
    starts as, without the power: numpy's takes its slow path on results that underflow
    (~100 ns an element against ~1 ns), and a dull specular term (s near 0) has many of them."""
    return F32(2.0 ** (-160.0 / shininess)) if shininess > 0 else F32(0.0)


def _illuminate_compiled(P, N, eye, lights: LightArrays, terms: MaterialTerms, shininess: float):
    """illuminate() by the compiled kernels (kernels.py): the same operations, one loop per
    point, with the highlight's power taken by numpy between the two halves, of the lit
    elements only (as _highlight takes it)."""
    compiled = kernels.get()
    count = lights.count
    # P and N may be columns of the interpolated varyings: the kernel reads them in place
    n_dot_l, att, lit, cosine = compiled.light_terms(
        P, N, np.ascontiguousarray(eye), lights.vectors, count,
        lights.attenuation, lights.coefficients, bool(lights.blinn), ATTENUATION_IDS["seed"],
        ATTENUATION_IDS["inverse_square"], ATTENUATION_IDS["gl"], zero_power_below(shininess))
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        highlight = np.power(cosine, F32(shininess))
    return compiled.light_sums(n_dot_l, lit, highlight, att, np.ascontiguousarray(terms.ambient),
                               np.ascontiguousarray(terms.diffuse), np.ascontiguousarray(terms.specular))


def fragment_color(diffuse: np.ndarray, albedo: np.ndarray, specular: np.ndarray, emission: np.ndarray,
                   opacity: float) -> np.ndarray:
    """mesh.frag's output, (k, 4) float32: vec4(clamp(diffuse * albedo.rgb + specular + emission,
    0, 1), opacity * albedo.a), from (k, 3) diffuse and specular, (k, 4) albedo, (3,) emission."""
    if kernels.enabled() and _all_float32(diffuse, albedo, specular, emission):
        return kernels.get().fragment_color(diffuse, albedo, specular, np.ascontiguousarray(emission), F32(opacity))
    color = np.clip(diffuse * albedo[:, :3] + specular + emission, F32(0), F32(1))
    return np.concatenate([color, (F32(opacity) * albedo[:, 3:4]).astype(F32)], axis=1)
