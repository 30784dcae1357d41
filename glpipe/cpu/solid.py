"""The numpy twin of shaders/solid.glsl: procedural solid textures, float32 and uint32 throughout,
operation for operation, so both backends compute the same values."""
from __future__ import annotations

import numpy as np

F32 = np.float32
U32 = np.uint32


def hash3(cell: np.ndarray) -> np.ndarray:
    """(n, 3) int lattice cells -> (n,) uint32, with GLSL's wrapping uint arithmetic."""
    p = cell.astype(np.int64).astype(U32)  # int -> uint keeps the bits, as GLSL's uvec3(ivec3)
    with np.errstate(over="ignore"):
        h = (p[:, 0] * U32(0x8DA6B343)) ^ (p[:, 1] * U32(0xD8163841)) ^ (p[:, 2] * U32(0xCB1AB31F))
        h ^= h >> U32(16)
        h *= U32(0x7FEB352D)
        h ^= h >> U32(15)
        h *= U32(0x846CA68B)
        h ^= h >> U32(16)
    return h


def lattice(cell: np.ndarray) -> np.ndarray:
    return (hash3(cell) >> U32(8)).astype(F32) * F32(1.0 / 16777216.0)


def lerp(a, b, t):
    return a + t * (b - a)


def value_noise(p: np.ndarray) -> np.ndarray:
    base = np.floor(p)
    f = p - base
    w = f * f * (F32(3.0) - F32(2.0) * f)
    c = base.astype(np.int64)
    corner = lambda dx, dy, dz: lattice(c + np.array([dx, dy, dz]))
    x00 = lerp(corner(0, 0, 0), corner(1, 0, 0), w[:, 0])
    x10 = lerp(corner(0, 1, 0), corner(1, 1, 0), w[:, 0])
    x01 = lerp(corner(0, 0, 1), corner(1, 0, 1), w[:, 0])
    x11 = lerp(corner(0, 1, 1), corner(1, 1, 1), w[:, 0])
    return lerp(lerp(x00, x10, w[:, 1]), lerp(x01, x11, w[:, 1]), w[:, 2])


def turbulence(p: np.ndarray) -> np.ndarray:
    total = np.zeros(len(p), dtype=F32)
    amplitude = F32(0.5)
    for _ in range(4):
        total = total + amplitude * value_noise(p)
        p = p * F32(2.0)
        amplitude = amplitude * F32(0.5)
    return total


def triangle_wave(x: np.ndarray) -> np.ndarray:
    return np.abs(F32(2.0) * (x - np.floor(x)) - F32(1.0))


def solid_color(kind: str, p: np.ndarray) -> np.ndarray:
    """(n, 3) float32 colour of solid texture ``kind`` at (n, 3) float32 texture-space points."""
    p = p.astype(F32)
    if kind == "checker3d":
        c = np.floor(p).astype(np.int64)
        even = ((c[:, 0] + c[:, 1] + c[:, 2]) & 1) == 0
        return np.where(even[:, None], np.array([0.92, 0.9, 0.85], F32), np.array([0.15, 0.16, 0.2], F32))
    if kind == "wood":
        r = np.sqrt(p[:, 0] * p[:, 0] + p[:, 1] * p[:, 1]) + F32(0.25) * turbulence(p * np.array([1.0, 1.0, 0.25], F32))
        ring = (r * F32(2.0)) - np.floor(r * F32(2.0))
        dark = ring * ring * (F32(3.0) - F32(2.0) * ring)
        return lerp(np.array([0.78, 0.55, 0.3], F32), np.array([0.45, 0.26, 0.12], F32), dark[:, None])
    if kind == "marble":
        v = triangle_wave(F32(0.5) * p[:, 0] + F32(1.8) * turbulence(p))
        v = v * v * (F32(3.0) - F32(2.0) * v)
        return lerp(np.array([0.3, 0.28, 0.34], F32), np.array([0.95, 0.94, 0.92], F32), v[:, None])
    n = turbulence(p)
    return np.stack([n, n, n], axis=1)
