"""The illumination equation's inputs, packed once for both backends.

The seed's equation, with per-scene attenuation and specular model::

    I = I_a k_a + sum_p att(d_p) I_p (k_d max(N.L_p, 0) + k_s max(R_p.V, 0)^n)

``shaders/lighting.glsl`` evaluates it on the GPU and ``glpipe/cpu/shading.py`` is its numpy twin;
both read the arrays built here, so light positions, directions and colours are the same floats.
A light contributes nothing where it is behind the surface (N.L <= 0), specular included.
Directional lights are at infinity and never attenuate.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .constants import ATTENUATION_IDS, MAX_LIGHTS  # noqa: F401 (MAX_LIGHTS is read from here too)


@dataclass(frozen=True, eq=False)
class LightArrays:
    """Lights of a scene as the shaders see them.

    count        : int                       lights in use (the first ``count`` rows)
    point_mask   : int                       bit p set: light p is a point light
    vectors      : (MAX_LIGHTS, 4) float32   w = 1: world position of a point light;
                                             w = 0: unit vector pointing TOWARDS a directional light
    colors       : (MAX_LIGHTS, 3) float32   I_p
    ambient      : (3,) float32              I_a
    attenuation  : int                       ATTENUATION_IDS value
    coefficients : (3,) float32              kc, kl, kq of the "gl" mode
    blinn        : bool                      N.H instead of R.V
    """

    count: int
    point_mask: int
    vectors: np.ndarray
    colors: np.ndarray
    ambient: np.ndarray
    attenuation: int
    coefficients: np.ndarray
    blinn: bool


def light_arrays(scene) -> LightArrays:
    """Pack ``scene.lights`` and ``scene.lighting``; raises ValueError past MAX_LIGHTS."""
    if len(scene.lights) > MAX_LIGHTS:
        raise ValueError(f"at most {MAX_LIGHTS} lights, got {len(scene.lights)}")
    vectors = np.zeros((MAX_LIGHTS, 4), dtype=np.float64)
    colors = np.zeros((MAX_LIGHTS, 3), dtype=np.float64)
    for i, light in enumerate(scene.lights):
        if light.type == "point":
            vectors[i] = (*light.position, 1.0)
        else:
            towards = -np.asarray(light.direction, dtype=np.float64)
            vectors[i, :3] = towards / np.linalg.norm(towards)
        colors[i] = light.color
    lighting = scene.lighting
    return LightArrays(
        count=len(scene.lights),
        point_mask=sum(1 << i for i, light in enumerate(scene.lights) if light.type == "point"),
        vectors=vectors.astype(np.float32),
        colors=colors.astype(np.float32),
        ambient=np.asarray(lighting.ambient, dtype=np.float32),
        attenuation=ATTENUATION_IDS[lighting.attenuation],
        coefficients=np.asarray(lighting.attenuation_coefficients, dtype=np.float32),
        blinn=lighting.specular == "blinn",
    )


@dataclass(frozen=True, eq=False)
class MaterialTerms:
    """Light-times-material products of the equation, formed once per object in float32.

    ambient  : (3,) float32              I_a k_a
    diffuse  : (MAX_LIGHTS, 3) float32   I_p k_d for each light p
    specular : (MAX_LIGHTS, 3) float32   I_p k_s for each light p
    """

    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray


def material_terms(lights: LightArrays, material) -> MaterialTerms:
    """The products both backends use, so their per-fragment sums start from the same floats."""
    k_a, k_d, k_s = (np.asarray(k, dtype=np.float32) for k in (material.ambient, material.diffuse, material.specular))
    return MaterialTerms(lights.ambient * k_a, lights.colors * k_d, lights.colors * k_s)
