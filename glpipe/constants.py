"""Numbers that Python and GLSL must agree on, in one place.

Every program glpipe builds gets :func:`glsl_defines` as ``#define`` lines after its ``#version``,
so the shaders name these values (``MAX_LIGHTS``, ``ATTENUATION_GL``, ``SOLID_WOOD``, ...) and
never spell them out.
"""
from __future__ import annotations

MAX_LIGHTS = 16  # lights per scene: the size of the light uniform arrays
MAX_LAYERS = 8   # transparent layers kept per pixel by transparency = "abuffer" (depth peeling)

ATTENUATION_MODES = ("none", "inverse_square", "seed", "gl")
ATTENUATION_IDS = {name: k for k, name in enumerate(ATTENUATION_MODES)}
SOLID_TEXTURES = ("checker3d", "wood", "marble", "noise")
SOLID_IDS = {name: k + 1 for k, name in enumerate(SOLID_TEXTURES)}  # 0: no solid texture
# what mesh.frag does with alpha (its ALPHA_MODE): keep writes opacity x vertex x texture alpha
# (blended, or opaque where it is 1 anyway); opaque writes 1; mask discards the fragments below
# u_alpha_cutoff and writes 1
ALPHA_OUTPUTS = ("keep", "opaque", "mask")
ALPHA_IDS = {name: k for k, name in enumerate(ALPHA_OUTPUTS)}

# texture units of the mesh program's samplers
TEXTURE_UNITS = {"u_texture": 0, "u_specular_map": 1, "u_bump_map": 2, "u_volume": 3, "u_environment": 4,
                 "u_opaque_depth": 5, "u_peeled_depth": 6}


def glsl_defines() -> dict:
    """name -> value for every shared constant, as the shaders spell them."""
    out = {"MAX_LIGHTS": MAX_LIGHTS, "MAX_LAYERS": MAX_LAYERS}
    out.update({f"ATTENUATION_{name.upper()}": k for name, k in ATTENUATION_IDS.items()})
    out.update({f"SOLID_{name.upper()}": k for name, k in SOLID_IDS.items()})
    out.update({f"ALPHA_{name.upper()}": k for name, k in ALPHA_IDS.items()})
    return out
