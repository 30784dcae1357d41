"""The numpy twins of shaders/mesh.vert and shaders/mesh.frag, run on whole arrays.

Matrix-vector products are summed column by column in float32, in the order llvmpipe's
compiled shader does (``((m0 x + m1 y) + m2 z) + m3 w``, no fused multiply-add), so the clip
coordinates are the GPU's to the bit.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .shading import illuminate, normalize

F32 = np.float32


def mat_vec(matrix: np.ndarray, v: np.ndarray) -> np.ndarray:
    """GLSL ``M * v`` for (r, c) float32 M and (n, c) float32 v -> (n, r), summed left to right."""
    m = matrix.astype(F32)
    v = v.astype(F32)
    acc = v[:, 0:1] * m[:, 0]
    for c in range(1, m.shape[1]):
        acc = acc + v[:, c:c + 1] * m[:, c]
    return acc


def homogeneous(p: np.ndarray) -> np.ndarray:
    """(n, 3) -> (n, 4) with w = 1: GLSL's vec4(p, 1.0)."""
    return np.concatenate([p.astype(F32), np.ones((len(p), 1), dtype=F32)], axis=1)


@dataclass
class VertexOutput:
    """What the vertex stage hands on.

    gl_Position : (n, 4) float32 clip coordinates
    smooth      : (n, k) float32 varyings interpolated across the primitive
    flat        : (n, j) float32 varyings taken from the provoking vertex
    """

    gl_Position: np.ndarray
    smooth: np.ndarray
    flat: np.ndarray


@dataclass
class MeshUniforms:
    """The uniforms of shaders/mesh.vert and mesh.frag (see glpipe/gpu/renderer.py)."""

    mvp: np.ndarray        # (4, 4) float32
    model: np.ndarray      # (4, 4) float32
    normal: np.ndarray     # (3, 3) float32
    eye: np.ndarray        # (3,) float32
    lights: object         # LightArrays
    terms: object          # MaterialTerms
    shininess: float


def mesh_vertex_shader(shading: str, attributes: dict, u: MeshUniforms) -> VertexOutput:
    """mesh.vert for one shading mode; ``attributes`` holds a_position, a_normal (and a_centroid)."""
    position = homogeneous(attributes["a_position"])
    gl_Position = mat_vec(u.mvp, position)
    n = len(position)
    empty = np.zeros((n, 0), dtype=F32)
    if shading == "flat":
        # one intensity per polygon: its face normal, evaluated at its centroid
        face_centre = mat_vec(u.model, homogeneous(attributes["a_centroid"]))[:, :3]
        normal = normalize(mat_vec(u.normal, attributes["a_normal"]))
        v_color = np.clip(illuminate(face_centre, normal, u.eye, u.lights, u.terms, u.shininess), 0.0, 1.0)
        return VertexOutput(gl_Position, empty, v_color)
    world = mat_vec(u.model, position)[:, :3]
    normal = mat_vec(u.normal, attributes["a_normal"])
    if shading == "gouraud":
        # lighting at the vertex, clamped as GL clamps vertex colours, then interpolated
        v_color = np.clip(illuminate(world, normalize(normal), u.eye, u.lights, u.terms, u.shininess), 0.0, 1.0)
        return VertexOutput(gl_Position, v_color.astype(F32), empty)
    return VertexOutput(gl_Position, np.concatenate([world, normal], axis=1).astype(F32), empty)


def mesh_fragment_shader(shading: str, smooth: np.ndarray, flat: np.ndarray, u: MeshUniforms) -> np.ndarray:
    """mesh.frag: (k, 4) float32 colours from interpolated (k, .) varyings."""
    if shading == "phong":
        world, normal = smooth[:, :3], smooth[:, 3:6]
        color = np.clip(illuminate(world, normalize(normal), u.eye, u.lights, u.terms, u.shininess), 0.0, 1.0)
    elif shading == "gouraud":
        color = smooth[:, :3]
    else:
        color = flat[:, :3]
    return np.concatenate([color, np.ones((len(color), 1), dtype=F32)], axis=1)
