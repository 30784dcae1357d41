"""How much the CPU-vs-GPU comparison catches: a mutation study of the GPU path.

Each mutant plants ONE plausible bug on the GPU side: a text substitution in a temporary copy
of shaders/ (the GPU's programs are built from that copy), or a change of the GL state the GPU
executor sets (a monkeypatch of glpipe.gpu.renderer). The CPU reference is never touched. Every
mutant runs in a process of its own, so no patch outlives it, and renders the validation
scenes (scenes/validation/) and the shipped scenes (scenes/*.toml) through `glpipe compare`'s
own code (``glpipe.cli.main``, in that process). A mutant is caught when a scene that passes
unmutated fails. The score is caught / non-equivalent; an equivalent mutant is one that cannot
change any output (named below with the reason, and checked: if it does change a pixel it is
counted like any other).

    .venv/bin/python benchmarks/mutation.py [--jobs 2] [--only NAME[,NAME...]] [--json OUT]
                                            [--mode MODE] [--list] [--target 0.95]

``--mode`` is handed to ``glpipe compare`` as it is (for a CLI that has it). For each survivor
the report says which scenes its GPU images differ in from the unmutated GPU's (none: no scene
exercises the feature) and the tolerance that let it through.
"""
from __future__ import annotations

import argparse
import concurrent.futures
import contextlib
import fnmatch
import hashlib
import io
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VALIDATION = ROOT / "scenes" / "validation"
SHIPPED = ROOT / "scenes"


def scene_paths() -> list[str]:
    """The validation scenes, then the shipped ones (paths relative to the repository)."""
    found = sorted(VALIDATION.glob("*.toml")) + sorted(SHIPPED.glob("*.toml"))
    return [str(p.relative_to(ROOT)) for p in found]


# --- the mutants -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Mutant:
    """``edits``: (shader file, old text, new text), every occurrence replaced (at least one must
    exist); ``patch``: the name of a function below that changes the GPU executor's GL state.
    ``what``: the bug, in words; ``equivalent``: why it cannot change any output (or None);
    ``benign``: why its output, though it may differ in the last bits, is still one the spec
    permits (not a bug: excluded from the score, and catching it is a false alarm)."""

    name: str
    what: str
    edits: tuple = ()
    patch: str | None = None
    equivalent: str | None = None
    benign: str | None = None

    @property
    def kind(self) -> str:
        return "shader" if self.edits else "state"


def S(name, what, file, old, new, equivalent=None, benign=None):
    return Mutant(name, what, ((file, old, new),), None, equivalent, benign)


def G(name, what, equivalent=None, benign=None):
    return Mutant(name, what, (), name, equivalent, benign)


MUTANTS = [
    # mesh.vert ------------------------------------------------------------------------------
    S("normal_matrix_transposed", "normals times the transpose of the normal matrix", "mesh.vert",
      "u_normal_matrix * a_normal", "transpose(u_normal_matrix) * a_normal"),
    S("normal_matrix_is_model", "normals times the model matrix instead of its inverse transpose", "mesh.vert",
      "u_normal_matrix * a_normal", "mat3(u_model) * a_normal"),
    S("uv_swapped", "texture coordinates u and v swapped", "mesh.vert",
      "v_uv = a_uv * u_uv_scale;", "v_uv = a_uv.yx * u_uv_scale;"),
    S("uv_scale_ignored", "uv_scale not applied", "mesh.vert", "v_uv = a_uv * u_uv_scale;", "v_uv = a_uv;"),
    S("flat_lit_at_corner", "flat shading lit at each corner (the provoking vertex decides) instead of the centroid",
      "mesh.vert", "u_model * vec4(a_centroid, 1.0)", "u_model * vec4(a_position, 1.0)"),
    S("gouraud_unclamped", "Gouraud vertex colours interpolated unclamped", "mesh.vert",
      "v_diffuse = clamp(diffuse, 0.0, 1.0);", "v_diffuse = diffuse;"),
    S("solid_in_world_space", "solid and volume textures at the world position, not the object's", "mesh.vert",
      "v_object_position = a_position;", "v_object_position = (u_model * vec4(a_position, 1.0)).xyz;"),
    S("tangent_handedness_dropped", "the tangent's handedness w forced to +1", "mesh.vert",
      "vec4(mat3(u_model) * a_tangent.xyz, a_tangent.w)", "vec4(mat3(u_model) * a_tangent.xyz, 1.0)"),
    S("normal_not_transformed", "phong normals left in object space", "mesh.vert",
      "v_world_normal = u_normal_matrix * a_normal;", "v_world_normal = a_normal;"),
    # mesh_varyings.glsl ---------------------------------------------------------------------
    S("noperspective_to_smooth", "affine varyings interpolated perspective-correct", "mesh_varyings.glsl",
      "#define INTERP noperspective", "#define INTERP smooth"),
    S("smooth_to_noperspective", "perspective-correct varyings interpolated affine", "mesh_varyings.glsl",
      "#define INTERP smooth", "#define INTERP noperspective"),
    S("flat_varyings_interpolated", "flat shading's colours interpolated instead of flat", "mesh_varyings.glsl",
      "flat VARYING vec3 v_diffuse;", "INTERP VARYING vec3 v_diffuse;",
      benign="all three corners of a flat-shaded face carry the same values (face normal, centroid): "
             "interpolating a constant gives it back up to the interpolation's rounding (spec-permitted)"),
    # mesh.frag ------------------------------------------------------------------------------
    S("bump_sign", "bump gradient added instead of subtracted", "mesh.frag",
      "normalize(N - u_bump_scale * (", "normalize(N + u_bump_scale * ("),
    S("bump_gradients_swapped", "dh/du and dh/dv swapped", "mesh.frag",
      "(dh_du * T + dh_dv * B)", "(dh_dv * T + dh_du * B)"),
    S("bump_bitangent_sign", "bitangent's handedness flipped", "mesh.frag",
      "vec3 B = tangent.w * cross(N, T);", "vec3 B = -tangent.w * cross(N, T);"),
    S("bump_mipmapped", "bump heights read with the fragment's level of detail instead of level 0", "mesh.frag",
      "textureLod(u_bump_map, uv + du, 0.0)", "texture(u_bump_map, uv + du)"),
    S("bump_half_step", "central differences without the 1/2", "mesh.frag",
      "float dh_du = 0.5 * (", "float dh_du = ("),
    S("texture_lod_bias", "colour texture sampled with a LOD bias of 0.5", "mesh.frag",
      "albedo = texture(u_texture, v_uv);", "albedo = texture(u_texture, v_uv, 0.5);"),
    S("texel_offset", "colour texture sampled half a texel off", "mesh.frag",
      "albedo = texture(u_texture, v_uv);", "albedo = texture(u_texture, v_uv + 0.5 / vec2(textureSize(u_texture, 0)));"),
    S("wrap_in_shader", "repeat done in the shader with fract(), whatever the wrap mode", "mesh.frag",
      "albedo = texture(u_texture, v_uv);", "albedo = texture(u_texture, fract(v_uv));"),
    S("opacity_ignored", "the material's opacity not applied to alpha", "mesh.frag",
      "float alpha = u_opacity * albedo.a;", "float alpha = albedo.a;"),
    S("texture_alpha_ignored", "the texture's alpha not applied to alpha", "mesh.frag",
      "float alpha = u_opacity * albedo.a;", "float alpha = u_opacity;"),
    S("specular_map_red", "specular map read through its red channel only", "mesh.frag",
      "specular *= texture(u_specular_map, v_uv).rgb;", "specular *= texture(u_specular_map, v_uv).rrr;"),
    S("specular_map_ignored", "specular map not applied", "mesh.frag",
      "specular *= texture(u_specular_map, v_uv).rgb;", "specular *= vec3(1.0);"),
    S("specular_scaled_by_texture", "the colour texture also scales the specular term", "mesh.frag",
      "clamp(diffuse * albedo.rgb + specular, 0.0, 1.0)", "clamp((diffuse + specular) * albedo.rgb, 0.0, 1.0)"),
    S("emission_ignored", "emission not added", "mesh.frag",
      "diffuse * albedo.rgb + specular + u_emission", "diffuse * albedo.rgb + specular"),
    S("normal_not_normalized", "the interpolated normal used without normalizing", "mesh.frag",
      "vec3 N = normalize(v_world_normal);", "vec3 N = v_world_normal;"),
    S("reflect_sign", "reflection of the eye vector the wrong way round", "mesh.frag",
      "reflect(normalize(v_world_position - u_eye), N)", "reflect(normalize(u_eye - v_world_position), N)"),
    S("reflectivity_inverted", "reflectivity mixed as 1 - reflectivity", "mesh.frag",
      "color + u_reflectivity * (", "color + (1.0 - u_reflectivity) * ("),
    S("reflection_unclamped_base", "the lit colour mixed with the reflection before clamping", "mesh.frag",
      "vec3 color = clamp(diffuse * albedo.rgb + specular, 0.0, 1.0);",
      "vec3 color = diffuse * albedo.rgb + specular;"),
    S("volume_offset_sign", "volume coordinates offset by + the box's minimum", "mesh.frag",
      "(v_object_position - u_volume_min) / u_volume_size", "(v_object_position + u_volume_min) / u_volume_size"),
    S("volume_axes_swapped", "volume sampled at (r, t, s)", "mesh.frag",
      "texture(u_volume, (v_object_position - u_volume_min) / u_volume_size)",
      "texture(u_volume, ((v_object_position - u_volume_min) / u_volume_size).zyx)"),
    S("solid_scale_ignored", "solid textures without solid_scale", "mesh.frag",
      "solid_color(v_object_position * u_solid_scale)", "solid_color(v_object_position)"),
    S("peel_keeps_equal", "depth peeling keeps fragments at the previous layer's depth", "mesh.frag",
      "gl_FragCoord.z <= texelFetch(u_peeled_depth, pixel, 0).r", "gl_FragCoord.z < texelFetch(u_peeled_depth, pixel, 0).r"),
    S("peel_ignores_opaque", "depth peeling ignores the opaque depth", "mesh.frag",
      "gl_FragCoord.z >= texelFetch(u_opaque_depth, pixel, 0).r || ", ""),
    # lighting.glsl --------------------------------------------------------------------------
    S("inverse_linear", "inverse_square attenuation as 1/d", "lighting.glsl",
      "return 1.0 / (d_light * d_light);", "return 1.0 / d_light;"),
    S("seed_without_eye", "seed attenuation without the surface-to-viewer distance", "lighting.glsl",
      "float d = d_light + d_eye;", "float d = d_light;"),
    S("gl_kl_kq_swapped", "gl attenuation with kl and kq swapped", "lighting.glsl",
      "k.x + k.y * d_light + k.z * d_light * d_light", "k.x + k.z * d_light + k.y * d_light * d_light"),
    S("gl_constant_dropped", "gl attenuation without kc", "lighting.glsl",
      "k.x + k.y * d_light + k.z * d_light * d_light", "k.y * d_light + k.z * d_light * d_light"),
    S("specular_not_attenuated", "attenuation applied to the diffuse term only", "lighting.glsl",
      "specular += att * (u_light_specular[p] * highlight);", "specular += u_light_specular[p] * highlight;"),
    S("light_count_minus_one", "the light loop stops one light early", "lighting.glsl",
      "p < LIGHT_COUNT;", "p < LIGHT_COUNT - 1;"),
    S("light_mask_shifted", "light types read from the next light's bit", "lighting.glsl",
      "((POINT_LIGHT_MASK >> p) & 1) == 0", "((POINT_LIGHT_MASK >> (p + 1)) & 1) == 0"),
    S("blinn_unnormalized_view", "Blinn's half vector from the unnormalized view vector", "lighting.glsl",
      "dot(N, normalize(L + V))", "dot(N, normalize(L + to_eye))"),
    S("blinn_half_minus", "Blinn's half vector as L - V", "lighting.glsl",
      "dot(N, normalize(L + V))", "dot(N, normalize(L - V))"),
    S("phong_reflect_sign", "Phong's R = reflect(L, N) instead of reflect(-L, N)", "lighting.glsl",
      "dot(reflect(-L, N), V)", "dot(reflect(L, N), V)"),
    S("highlight_without_n_dot_l", "highlights from lights behind the surface", "lighting.glsl",
      "(n_dot_l > 0.0 && s > 0.0)", "(s > 0.0)"),
    S("diffuse_unclamped", "N.L not clamped at 0", "lighting.glsl",
      "max(n_dot_l, 0.0)", "n_dot_l"),
    S("ambient_dropped", "ambient term left out", "lighting.glsl",
      "diffuse = u_ambient_term;", "diffuse = vec3(0.0);"),
    S("view_vector_reversed", "V pointing from the eye to the surface", "lighting.glsl",
      "vec3 V = normalize(to_eye);", "vec3 V = -normalize(to_eye);"),
    S("shininess_halved", "specular exponent n/2", "lighting.glsl",
      "pow(s, u_shininess)", "pow(s, 0.5 * u_shininess)"),
    S("pow_of_clamped", "the highlight base clamped at 0 before pow()", "lighting.glsl",
      "pow(s, u_shininess)", "pow(max(s, 0.0), u_shininess)",
      equivalent="pow() is reached only where s > 0 (the select gives 0 elsewhere), where max(s, 0) = s"),
    # solid.glsl -----------------------------------------------------------------------------
    S("hash_constant", "one hash multiplier off by one", "solid.glsl", "h *= 0x7feb352du;", "h *= 0x7feb352cu;"),
    S("noise_linear_weights", "value noise blended linearly instead of with smoothstep", "solid.glsl",
      "vec3 w = f * f * (3.0 - 2.0 * f);", "vec3 w = f;"),
    S("turbulence_three_octaves", "turbulence with three octaves", "solid.glsl", "octave < 4", "octave < 3"),
    S("checker_parity", "3D checker colours swapped", "solid.glsl", "& 1) == 0 ?", "& 1) == 1 ?"),
    S("wood_axis", "wood rings around y instead of z", "solid.glsl",
      "sqrt(p.x * p.x + p.y * p.y)", "sqrt(p.x * p.x + p.z * p.z)"),
    S("marble_axis", "marble stripes along y", "solid.glsl", "0.5 * p.x + 1.8", "0.5 * p.y + 1.8"),
    # sky.frag -------------------------------------------------------------------------------
    S("sky_half_pixel", "sky rays through pixel corners instead of centres", "sky.frag",
      "vec2 ndc = gl_FragCoord.xy / u_viewport", "vec2 ndc = (gl_FragCoord.xy - 0.5) / u_viewport"),
    S("sky_y_flipped", "sky rays with y flipped", "sky.frag",
      "vec4(ndc, 1.0, 1.0)", "vec4(ndc.x, -ndc.y, 1.0, 1.0)"),
    S("sky_near_plane", "sky rays through the near plane instead of the far plane", "sky.frag",
      "vec4(ndc, 1.0, 1.0)", "vec4(ndc, -1.0, 1.0)",
      equivalent="the sky's matrix has no translation: near and far points lie on one ray from the eye, "
                 "and a cube-map lookup takes the direction alone"),
    S("sky_no_divide", "the far point used without dividing by w", "sky.frag",
      "far_point.xyz / far_point.w", "far_point.xyz",
      equivalent="w > 0 for every pixel of a view, and a cube-map lookup takes the direction alone"),
    # 2D shapes ------------------------------------------------------------------------------
    S("shape_half_pixel", "2D shapes shifted by half a pixel", "shape.vert",
      "a_pixel / u_size * 2.0 - 1.0", "(a_pixel + 0.5) / u_size * 2.0 - 1.0"),
    S("curve_left_neighbour", "curve sign change tested against the left neighbour", "implicit_curve.frag",
      "s * sign(field(c + vec2(1.0, 0.0))) < 0.0", "s * sign(field(c - vec2(1.0, 0.0))) < 0.0"),
    S("curve_zero_counts", "a neighbour at F = 0 counts as a sign change", "implicit_curve.frag",
      "s * sign(field(c + vec2(0.0, 1.0))) < 0.0", "s * sign(field(c + vec2(0.0, 1.0))) <= 0.0"),
    S("curve_distance_wider", "distance curves within a pixel instead of half", "implicit_curve.frag",
      "abs(f) / length(gradient) < 0.5", "abs(f) / length(gradient) < 1.0"),
    S("partition_swapped", "partition colours of F > 0 and F < 0 swapped", "implicit_curve.frag",
      "s > 0.0 ? u_positive_color : u_negative_color", "s > 0.0 ? u_negative_color : u_positive_color"),
    S("curve_view_offset", "curve coordinates from pixel corners", "implicit_curve.frag",
      "u_view.xy + pixel_centre / u_size", "u_view.xy + (pixel_centre - 0.5) / u_size"),
    S("even_odd_as_nonzero", "even-odd filled as non-zero", "fill.frag",
      "bool inside = int(abs(w) + 0.5) % 2 == 1;", "bool inside = abs(w) > 0.5;"),
    S("nonzero_signed", "non-zero filled where the winding number is positive only", "fill.frag",
      "bool inside = abs(w) > 0.5;", "bool inside = w > 0.5;"),
    S("winding_unsigned", "every fan triangle counted +1", "winding.frag",
      "winding = gl_FrontFacing ? 1.0 : -1.0;", "winding = 1.0;"),
    S("layer_opaque", "peeled layers composited with alpha 1", "layer.frag",
      "frag_color = texelFetch(u_layer, ivec2(gl_FragCoord.xy), 0);",
      "frag_color = vec4(texelFetch(u_layer, ivec2(gl_FragCoord.xy), 0).rgb, 1.0);"),
    # GL state (patches of the GPU executor) -------------------------------------------------
    G("depth_lequal", "GL_LEQUAL where the plan says GL_LESS"),
    G("depth_test_off", "depth test off for the depth-writing draws"),
    G("depth_write_transparent", "transparent objects write depth"),
    G("depth_write_off", "opaque objects do not write depth"),
    G("cull_winding_flipped", "glFrontFace(GL_CW) instead of GL_CCW"),
    G("cull_face_swapped", "front and back swapped in glCullFace"),
    G("cull_off", "culling never enabled"),
    G("blend_src_one", "colour blended with source factor ONE instead of SRC_ALPHA"),
    G("blend_dst_one", "colour blended with destination factor ONE"),
    G("blend_alpha_squared", "alpha blended with source factor SRC_ALPHA (a^2 + (1 - a) A_dst)"),
    G("blend_alpha_kept", "alpha not blended: the destination's kept (ZERO, ONE)"),
    G("blend_alpha_saturating", "alpha blended with destination factor ONE (a + A_dst)"),
    G("blend_subtract", "blend equation FUNC_SUBTRACT"),
    G("blend_everywhere", "blending (OVER) left on for draws that have it off"),
    G("winding_not_additive", "winding numbers written, not added"),
    G("scissor_off", "the scissor test never enabled"),
    G("scissor_off_by_one", "scissor box one pixel wider and taller"),
    G("viewport_shifted", "viewport origin one pixel to the right"),
    G("viewport_off_by_one", "viewport one pixel wider and taller"),
    G("polygon_offset_on", "polygon offset (1, 1) on every draw"),
    G("color_mask_alpha", "alpha never written (colour mask R, G, B only)"),
    G("color_mask_blue", "blue never written"),
    G("clear_alpha_one", "the clear colour's alpha forced to 1"),
    G("no_seamless_cube", "GL_TEXTURE_CUBE_MAP_SEAMLESS never enabled"),
    G("cube_faces_y_swapped", "cube-map faces +Y and -Y uploaded swapped"),
    G("cube_faces_x_swapped_dynamic", "dynamic cube map's +X and -X faces swapped"),
    G("min_filter_mipmap_nearest", "trilinear (LINEAR_MIPMAP_LINEAR) as LINEAR_MIPMAP_NEAREST"),
    G("min_filter_nearest_mipmap_linear", "trilinear as NEAREST_MIPMAP_LINEAR"),
    G("min_filter_linear_no_mipmap", "trilinear as LINEAR (no mipmaps)"),
    G("mag_filter_nearest", "magnification NEAREST where the plan says LINEAR"),
    G("nearest_as_linear", "NEAREST sampling as LINEAR"),
    G("wrap_repeat_mirrored", "repeat as mirrored repeat"),
    G("wrap_mirror_repeat", "mirrored repeat as repeat"),
    G("wrap_clamp_border", "clamp to edge as clamp to border"),
    G("wrap_t_unset", "the t wrap mode left at GL's default (repeat)"),
    G("wrap_r_unset", "the r wrap mode left at GL's default (repeat)"),
    G("anisotropy_16", "anisotropic filtering at 16"),
    G("sampler_lod_bias", "sampler LOD bias 0.5"),
    G("sampler_max_lod_zero", "sampler max LOD 0 (level 0 only)"),
    G("samplers_shared", "one sampler object for every binding (cache keyed wrongly)"),
    G("texture_rows_flipped", "2D textures uploaded top row first"),
    G("gl_generated_mipmaps", "mipmaps made by glGenerateMipmap instead of glpipe's levels"),
    G("matrices_row_major", "matrix uniforms uploaded row-major"),
    G("peel_one_layer", "depth peeling stops after one layer"),
    G("peel_two_layers", "depth peeling stops after two layers"),
    G("lines_as_strip", "GL_LINES drawn as GL_LINE_STRIP",
      equivalent="the plan's GL_LINES vertices are segments that share their ends (p0 p1, p1 p2, ...), or a "
                 "single segment, so a strip through them draws the same segments plus zero-length ones, "
                 "which produce no fragment (the diamond-exit rule)"),
    G("strip_as_lines", "GL_LINE_STRIP drawn as GL_LINES"),
    G("provoking_first", "glProvokingVertex(GL_FIRST_VERTEX_CONVENTION)",
      benign="every corner of a flat-shaded face carries the same flat values, so the provoking vertex "
             "cannot change a flat value; llvmpipe sets up its interpolation planes from that vertex, "
             "which moves smooth varyings and depth by a rounding step (spec-permitted precision)"),
    G("dither_on", "glEnable(GL_DITHER)", equivalent="GL_DITHER is enabled in GL's initial state already"),
]


# --- GL state patches (run in the mutant's own process only) ----------------------------------
def _gl_function(name: str, restype, argtypes):
    """A GL entry point through EGL, with ctypes argument types (floats included)."""
    import ctypes

    lib = ctypes.CDLL("libEGL.so.1")
    lib.eglGetProcAddress.restype = ctypes.c_void_p
    lib.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    address = lib.eglGetProcAddress(name.encode())
    if not address:
        raise RuntimeError(f"{name}: no such GL function here")
    return ctypes.CFUNCTYPE(restype, *argtypes)(address)


def _patch_state(transform) -> None:
    """Every draw's FixedState passes through ``transform`` before the executor applies it."""
    from glpipe.gpu import renderer

    original = renderer.GpuRenderer._apply
    cache = {}

    def _apply(self, state, fbo):
        if id(state) not in cache:
            cache[id(state)] = (state, transform(state))  # keep the original alive: ids stay unique
        original(self, cache[id(state)][1], fbo)

    renderer.GpuRenderer._apply = _apply


def _patch_sampler(transform=None, after=None) -> None:
    """Sampler states pass through ``transform``; ``after(handle)`` runs on each new sampler."""
    from glpipe.gpu import renderer

    original = renderer.GpuRenderer.sampler
    made = {}

    def sampler(self, state):
        state = transform(state) if transform else state
        obj = original(self, state)
        if after and id(obj) not in made:
            made[id(obj)] = obj
            after(getattr(obj, "glo", None) or obj._glo)
        return obj

    renderer.GpuRenderer.sampler = sampler


def _after_init(action) -> None:
    """``action(renderer)`` once the GPU renderer has set up its context."""
    from glpipe.gpu import renderer

    original = renderer.GpuRenderer.__init__

    def __init__(self, *args, **kwargs):
        original(self, *args, **kwargs)
        action(self)

    renderer.GpuRenderer.__init__ = __init__


def _blend(**changes):
    def transform(state):
        if not state.blend.enabled or state.blend.src_rgb != "src_alpha":  # OVER only
            return state
        return replace(state, blend=replace(state.blend, **changes))
    return transform


def _filters(table: dict, which: str = "min_filter"):
    return lambda s: replace(s, **{which: table.get(getattr(s, which), getattr(s, which))})


def _wraps(table: dict):
    return lambda s: replace(s, wrap_s=table.get(s.wrap_s, s.wrap_s), wrap_t=table.get(s.wrap_t, s.wrap_t),
                             wrap_r=table.get(s.wrap_r, s.wrap_r))


def _skip_wrap(axis: int) -> None:
    """Sampler wraps set for every axis but ``axis`` (which keeps GL's default, repeat)."""
    from glpipe.gpu import renderer

    original = renderer.GpuRenderer.__init__

    def __init__(self, *args, **kwargs):
        original(self, *args, **kwargs)
        setter = self._set_wraps
        self._set_wraps = lambda handle, name, value: None if name == axis else setter(handle, name, value)

    renderer.GpuRenderer.__init__ = __init__


def _sampler_param_f(pname: int, value: float):
    import ctypes

    set_f = _gl_function("glSamplerParameterf", None, (ctypes.c_uint, ctypes.c_uint, ctypes.c_float))
    return lambda handle: set_f(handle, pname, value)


def _texture_maker(change_2d=None, change_cube=None) -> None:
    from glpipe.gpu import renderer

    original = renderer.GpuRenderer._make_texture

    def _make_texture(self, source, kind):
        if kind == "2d" and change_2d:
            return change_2d(self, source, original)
        if kind == "cube" and change_cube:
            source = change_cube(source)
        return original(self, source, kind)

    renderer.GpuRenderer._make_texture = _make_texture


def _peel_layers(count: int) -> None:
    from glpipe.gpu import renderer

    original = renderer.GpuRenderer._depth_peel
    renderer.GpuRenderer._depth_peel = lambda self, p, fbo, inputs, rendered: original(
        self, replace(p, peel=replace(p.peel, layers=min(count, p.peel.layers))), fbo, inputs, rendered)


def _viewport(change) -> None:
    from glpipe.gpu import renderer

    original = renderer.GpuRenderer._use

    def _use(self, fbo, size):
        original(self, fbo, size)
        self.ctx.viewport = change(*size)

    renderer.GpuRenderer._use = _use


def apply_patch(name: str) -> None:
    """Plant state mutant ``name`` in this process."""
    import moderngl
    from glpipe.gpu import gl, renderer

    def flag(state, **changes):
        return replace(state, **changes)

    if name == "depth_lequal":
        _patch_state(lambda s: flag(s, depth=replace(s.depth, func="lequal")) if s.depth.func == "less" else s)
    elif name == "depth_test_off":
        _patch_state(lambda s: flag(s, depth=replace(s.depth, test=False)) if s.depth.write else s)
    elif name == "depth_write_transparent":
        _patch_state(lambda s: flag(s, depth=replace(s.depth, write=True)) if s.blend.enabled and s.depth.test else s)
    elif name == "depth_write_off":
        _patch_state(lambda s: flag(s, depth=replace(s.depth, write=False)) if s.depth.test else s)
    elif name == "cull_winding_flipped":
        _patch_state(lambda s: flag(s, cull=replace(s.cull, front_face="cw")))
    elif name == "cull_face_swapped":
        _patch_state(lambda s: flag(s, cull=replace(s.cull, face={"back": "front", "front": "back"}.get(s.cull.face, s.cull.face))))
    elif name == "cull_off":
        _patch_state(lambda s: flag(s, cull=replace(s.cull, enabled=False)))
    elif name == "blend_src_one":
        _patch_state(_blend(src_rgb="one"))
    elif name == "blend_dst_one":
        _patch_state(_blend(dst_rgb="one"))
    elif name == "blend_alpha_squared":
        _patch_state(_blend(src_alpha="src_alpha"))
    elif name == "blend_alpha_kept":
        _patch_state(_blend(src_alpha="zero", dst_alpha="one"))
    elif name == "blend_alpha_saturating":
        _patch_state(_blend(dst_alpha="one"))
    elif name == "blend_subtract":
        _patch_state(_blend(equation="subtract"))
    elif name == "blend_everywhere":
        from glpipe.plan import OVER
        _patch_state(lambda s: s if s.blend.enabled else flag(s, blend=OVER))
    elif name == "winding_not_additive":
        _patch_state(lambda s: flag(s, blend=replace(s.blend, enabled=False)) if s.blend.src_rgb == "one" and s.blend.enabled else s)
    elif name == "scissor_off":
        _patch_state(lambda s: flag(s, scissor=None))
    elif name == "scissor_off_by_one":
        _patch_state(lambda s: s if s.scissor is None else flag(s, scissor=(s.scissor[0], s.scissor[1], s.scissor[2] + 1, s.scissor[3] + 1)))
    elif name == "viewport_shifted":
        _viewport(lambda w, h: (1, 0, w, h))
    elif name == "viewport_off_by_one":
        _viewport(lambda w, h: (0, 0, w + 1, h + 1))
    elif name == "polygon_offset_on":
        _patch_state(lambda s: flag(s, polygon_offset=(1.0, 1.0)))
    elif name == "color_mask_alpha":
        _patch_state(lambda s: flag(s, color_mask=(True, True, True, False)))
    elif name == "color_mask_blue":
        _patch_state(lambda s: flag(s, color_mask=(True, True, False, True)))
    elif name == "clear_alpha_one":
        original = renderer.GpuRenderer._run_pass
        renderer.GpuRenderer._run_pass = lambda self, p, rendered: original(
            self, p if p.clear_color is None else replace(p, clear_color=(*p.clear_color[:3], 1.0)), rendered)
    elif name == "no_seamless_cube":
        disable = _gl_function("glDisable", None, (__import__("ctypes").c_uint,))
        _after_init(lambda r: disable(gl.TEXTURE_CUBE_MAP_SEAMLESS))
    elif name == "cube_faces_y_swapped":
        from glpipe.environment import CubeMap
        _texture_maker(change_cube=lambda c: CubeMap((c.faces[0], c.faces[1], c.faces[3], c.faces[2], c.faces[4], c.faces[5]), c.name))
    elif name == "cube_faces_x_swapped_dynamic":
        from glpipe.plan import RenderedCube
        original = renderer.GpuRenderer._rendered_cube
        renderer.GpuRenderer._rendered_cube = lambda self, source, rendered: original(
            self, RenderedCube((source.targets[1], source.targets[0], *source.targets[2:])), rendered)
    elif name == "min_filter_mipmap_nearest":
        _patch_sampler(_filters({"linear_mipmap_linear": "linear_mipmap_nearest"}))
    elif name == "min_filter_nearest_mipmap_linear":
        _patch_sampler(_filters({"linear_mipmap_linear": "nearest_mipmap_linear"}))
    elif name == "min_filter_linear_no_mipmap":
        _patch_sampler(_filters({"linear_mipmap_linear": "linear"}))
    elif name == "mag_filter_nearest":
        _patch_sampler(_filters({"linear": "nearest"}, "mag_filter"))
    elif name == "nearest_as_linear":
        _patch_sampler(lambda s: replace(s, min_filter="linear", mag_filter="linear") if s.min_filter == "nearest" else s)
    elif name == "wrap_repeat_mirrored":
        _patch_sampler(_wraps({"repeat": "mirrored_repeat"}))
    elif name == "wrap_mirror_repeat":
        _patch_sampler(_wraps({"mirrored_repeat": "repeat"}))
    elif name == "wrap_clamp_border":
        _patch_sampler(_wraps({"clamp_to_edge": "clamp_to_border"}))
    elif name == "wrap_t_unset":
        _skip_wrap(gl.TEXTURE_WRAP_T)
    elif name == "wrap_r_unset":
        _skip_wrap(gl.TEXTURE_WRAP_R)
    elif name == "anisotropy_16":
        _patch_sampler(lambda s: replace(s, max_anisotropy=16.0))
    elif name == "sampler_lod_bias":
        _patch_sampler(after=_sampler_param_f(0x8501, 0.5))   # GL_TEXTURE_LOD_BIAS
    elif name == "sampler_max_lod_zero":
        _patch_sampler(after=_sampler_param_f(0x813B, 0.0))   # GL_TEXTURE_MAX_LOD
    elif name == "samplers_shared":
        first = []
        _patch_sampler(lambda s: first.append(s) or first[0] if not first else first[0])
    elif name == "texture_rows_flipped":
        from glpipe.textures import Texture
        _texture_maker(change_2d=lambda self, t, make: make(self, Texture(tuple(level[::-1].copy() for level in t.levels), t.name), "2d"))
    elif name == "gl_generated_mipmaps":
        def generated(self, texture, make):
            tex = self.ctx.texture(texture.size, 4, texture.levels[0].tobytes())
            if len(texture.levels) > 1:
                tex.build_mipmaps(0, len(texture.levels) - 1)
            return tex, [tex], sum(level.nbytes for level in texture.levels), ()
        _texture_maker(change_2d=generated)
    elif name == "matrices_row_major":
        import numpy as np
        original = renderer._uniform_bytes

        def row_major(program, values):
            # pre-transposed, so the upload's own transposition cancels: rows go where columns belong
            flipped = {k: (np.asarray(v).T if np.ndim(v) == 2 and np.shape(v)[0] == np.shape(v)[1] else v)
                       for k, v in values.items()}
            return original(program, flipped)
        renderer._uniform_bytes = row_major
    elif name == "peel_one_layer":
        _peel_layers(1)
    elif name == "peel_two_layers":
        _peel_layers(2)
    elif name == "lines_as_strip":
        gl.MODES["lines"] = moderngl.LINE_STRIP
    elif name == "strip_as_lines":
        gl.MODES["line_strip"] = moderngl.LINES
    elif name == "provoking_first":
        _after_init(lambda r: setattr(r.ctx, "provoking_vertex", moderngl.FIRST_VERTEX_CONVENTION))
    elif name == "dither_on":
        enable = _gl_function("glEnable", None, (__import__("ctypes").c_uint,))
        _after_init(lambda r: enable(0x0BD0))  # GL_DITHER
    else:
        raise KeyError(f"no state patch {name!r}")


# --- one mutant, in its own process ------------------------------------------------------------
def mutate_shaders(mutant: Mutant, into: Path) -> Path:
    """A copy of glpipe's shaders with ``mutant``'s edits; ValueError when an edit finds nothing."""
    from glpipe.gpu import program

    folder = into / "shaders"
    shutil.copytree(program.shader_dir(), folder)
    for file, old, new in mutant.edits:
        path = folder / file
        text = path.read_text(encoding="utf-8")
        if old not in text:
            raise ValueError(f"{mutant.name}: {file} no longer contains {old!r} (the shaders changed: update the mutant)")
        path.write_text(text.replace(old, new), encoding="utf-8")
    return folder


def worker(name: str, out: Path, baseline: Path | None, mode: str | None) -> int:
    """Plant mutant ``name`` ("none": the unmutated baseline), run `glpipe compare` over every
    scene in this process, and write its verdicts (and how its GPU images differ) to ``out``.

    The baseline keeps its GPU frames beside ``out``, to say how a mutant's differ. The CPU
    reference runs afresh in every mutant, as `glpipe compare` runs it (whatever evidence its
    mode takes from the reference comes with it)."""
    import numpy as np

    sys.path.insert(0, str(ROOT))
    os.chdir(ROOT)
    from glpipe import cli
    from glpipe.gpu import program, renderer

    frames = []
    original_render = renderer.GpuRenderer.render

    def recording_render(self, scene, *args, **kwargs):  # observes the frames; changes nothing
        frame = original_render(self, scene, *args, **kwargs)
        frames.append((frame.color.copy(), frame.depth.copy()))
        return frame

    renderer.GpuRenderer.render = recording_render
    scenes = scene_paths()
    result = {"name": name}
    with tempfile.TemporaryDirectory(prefix="glpipe-mutant-") as tmp:
        tmp = Path(tmp)
        if name != "none":
            mutant = BY_NAME[name]
            if mutant.edits:
                folder = mutate_shaders(mutant, tmp)
                program.shader_dir = renderer.shader_dir = lambda: folder
            else:
                apply_patch(mutant.patch)
        metrics = tmp / "metrics.json"
        argv = ["compare", *scenes, "--json", str(metrics)] + (["--mode", mode] if mode else [])
        err = io.StringIO()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            rc = cli.main(argv)
        result["rc"] = rc
        result["stderr"] = err.getvalue()[-2000:]
        if metrics.exists():
            data = json.loads(metrics.read_text())
            result["scenes"] = {k: {"passed": v["passed"], "failures": v.get("failures", []),
                                    "tolerance": v.get("tolerance")} for k, v in data["scenes"].items()}
    if baseline is None:
        if len(frames) == len(scenes):
            np.savez(out.with_suffix(".npz"), **{f"c{k}": c for k, (c, _) in enumerate(frames)},
                     **{f"d{k}": d for k, (_, d) in enumerate(frames)})
    elif len(frames) == len(scenes) and baseline.exists():
        with np.load(baseline) as base:
            changes = {}
            for k, (color, depth) in enumerate(frames):
                if f"c{k}" not in base.files:  # a baseline of other scenes: no comparison
                    break
                c0, d0 = base[f"c{k}"], base[f"d{k}"]
                if c0.shape != color.shape:
                    changes[scenes[k]] = {"pixels": -1}
                    continue
                diff = np.abs(c0.astype(np.int16) - color.astype(np.int16)).max(axis=2)
                dz = np.abs(d0.astype(np.float64) - depth.astype(np.float64))
                changed = (diff > 0) | (dz > 0)
                if changed.any():
                    changes[scenes[k]] = {"pixels": int(changed.sum()), "max": int(diff.max()), "depth": float(dz.max())}
            result["changes"] = changes
    out.write_text(json.dumps(result))
    return 0


BY_NAME = {m.name: m for m in MUTANTS}


# --- the study ---------------------------------------------------------------------------------
def run_one(name: str, tmp: Path, baseline: Path | None, mode: str | None, threads: int, timeout: float) -> dict:
    out = tmp / f"{name}.json"
    command = [sys.executable, str(Path(__file__).resolve()), "--worker", name, "--out", str(out)]
    if baseline is not None:
        command += ["--baseline", str(baseline)]
    if mode:
        command += ["--mode", mode]
    # TMPDIR: a mutant's internal errors leave their tracebacks (glpipe-crash-*.txt) in the
    # study's scratch folder, removed with it, not in /tmp
    env = dict(os.environ, GLPIPE_THREADS=str(threads), PYTHONWARNINGS="ignore", TMPDIR=str(tmp))
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)
    except subprocess.TimeoutExpired:
        return {"name": name, "rc": None, "error": f"timed out after {timeout:.0f} s", "seconds": timeout}
    seconds = time.perf_counter() - t0
    if proc.returncode != 0 or not out.exists():
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
        return {"name": name, "rc": None, "error": tail[0], "seconds": seconds}
    result = json.loads(out.read_text())
    result["seconds"] = seconds
    return result


def _label(scene: str) -> str:
    """A scene's short name: ``validation/abuffer`` or ``abuffer`` (shipped)."""
    path = Path(scene)
    return f"validation/{path.stem}" if path.parent.name == "validation" else path.stem


def _tolerance_words(tol: dict | None) -> str:
    if not tol:
        return "the scene's tolerance"
    words = [f"channel {tol['channel']}"]
    if tol.get("radius"):
        words.append(f"radius {tol['radius']}")
    words.append(f"max_abs {tol['max_abs']}")
    allowed = [f"{tol['allowed_fraction']:g} of pixels"] if tol.get("allowed_fraction") else []
    allowed += [f"{tol['allowed_pixels']} px"] if tol.get("allowed_pixels") else []
    if allowed:
        words.append("allowed " + " / ".join(allowed))
    words.append(f"depth {tol['depth']:g}")
    return ", ".join(words)


def classify(result: dict, base: dict) -> tuple[str, str]:
    """(verdict, why): caught | survived | equivalent | benign | false alarm | invalid."""
    mutant = BY_NAME[result["name"]]
    if result.get("rc") not in (0, 1) or "scenes" not in result:
        why = result.get("error") or (result.get("stderr") or "").strip().splitlines()[-1:] or ["no verdicts"]
        return "invalid", why if isinstance(why, str) else why[0]
    usable = [s for s, v in base["scenes"].items() if v["passed"]]
    failed = [s for s in usable if not result["scenes"].get(s, {}).get("passed", False)]
    changes = result.get("changes", {})
    if failed:
        names = ", ".join(_label(s) for s in failed[:6])
        if mutant.benign:
            return "false alarm", f"{mutant.benign}; yet {len(failed)} scene(s) fail: {names}"
        if mutant.equivalent:
            return "caught", f"declared equivalent, yet fails {names}"
        return "caught", f"{len(failed)} scene(s) fail: {names}"
    if mutant.benign:
        return "benign", mutant.benign + (f" (changes {sum(c['pixels'] for c in changes.values())} px in "
                                          f"{len(changes)} scenes)" if changes else " (changes no pixel)")
    if mutant.equivalent and not changes:
        return "equivalent", mutant.equivalent
    if not changes:
        return "survived", "changes no pixel of any scene: no scene exercises it"
    ranked = sorted(changes.items(), key=lambda kv: -kv[1]["pixels"])
    parts = []
    for scene, c in ranked[:3]:
        tol = base["scenes"].get(scene, {}).get("tolerance")
        parts.append(f"{_label(scene)}: {c['pixels']} px changed, by <= {c.get('max')}, |dz| <= {c.get('depth', 0):.2g} "
                     f"(within {_tolerance_words(tol)})")
    prefix = "declared equivalent, but it changes pixels; " if mutant.equivalent else ""
    return "survived", prefix + "; ".join(parts)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", type=int, default=2, help="mutants run at once (default 2)")
    parser.add_argument("--only", action="append", default=[], metavar="NAME",
                        help="run only these mutants (names or shell patterns, comma-separated; repeatable)")
    parser.add_argument("--json", help="write every mutant's verdict to this JSON file")
    parser.add_argument("--mode", help="passed to `glpipe compare --mode` (when the CLI has it)")
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds allowed per mutant")
    parser.add_argument("--target", type=float, default=0.95,
                        help="exit 1 when the score is below this or a benign mutant was caught (default 0.95)")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    parser.add_argument("--baseline", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.worker:
        return worker(args.worker, Path(args.out), Path(args.baseline) if args.baseline else None, args.mode)
    if args.list:
        for m in MUTANTS:
            note = f"  [equivalent: {m.equivalent}]" if m.equivalent else f"  [benign: {m.benign}]" if m.benign else ""
            print(f"{m.name:34} {m.kind:6} {m.what}{note}")
        print(f"{len(MUTANTS)} mutants")
        return 0
    if args.mode:
        sys.path.insert(0, str(ROOT))
        from glpipe import cli

        compare_parser = cli._parser()._subparsers._group_actions[0].choices["compare"]
        if "--mode" not in compare_parser._option_string_actions:
            print("mutation: error: this glpipe's `compare` has no --mode option", file=sys.stderr)
            return 2
    names = [m.name for m in MUTANTS]
    if args.only:
        patterns = [p for arg in args.only for p in arg.split(",") if p]
        names = [n for n in names if any(fnmatch.fnmatchcase(n, p) for p in patterns)]
        if not names:
            print(f"mutation: error: no mutant matches {', '.join(patterns)} (see --list)", file=sys.stderr)
            return 2
    jobs = max(1, args.jobs)
    threads = max(1, (os.cpu_count() or 1) // jobs)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="glpipe-mutation-") as tmp:
        tmp = Path(tmp)
        base = run_one("none", tmp, None, args.mode, os.cpu_count() or 1, args.timeout)
        if base.get("rc") not in (0, 1) or "scenes" not in base:
            print(f"mutation: error: the unmutated run failed: {base.get('error') or base.get('stderr')}", file=sys.stderr)
            return 2
        baseline = tmp / "none.npz"
        failing = [s for s, v in base["scenes"].items() if not v["passed"]]
        print(f"{len(base['scenes'])} scenes ({len(scene_paths()) - len(list(SHIPPED.glob('*.toml')))} validation); "
              f"unmutated: {len(failing)} fail and are not used: {', '.join(_label(s) for s in failing) or 'none'}",
              flush=True)
        results = []
        with concurrent.futures.ThreadPoolExecutor(jobs) as pool:
            futures = {pool.submit(run_one, n, tmp, baseline if baseline.exists() else None, args.mode, threads,
                                   args.timeout): n for n in names}
            for done, future in enumerate(concurrent.futures.as_completed(futures), 1):
                result = future.result()
                verdict, why = classify(result, base)
                if verdict == "invalid":  # once more: a crash may come from code being edited meanwhile
                    again = run_one(result["name"], tmp, baseline if baseline.exists() else None, args.mode,
                                    threads, args.timeout)
                    if classify(again, base)[0] != "invalid":
                        result = again
                        verdict, why = classify(result, base)
                result.update(verdict=verdict, why=why)
                results.append(result)
                print(f"[{done:3}/{len(names)}] {result['name']:34} {verdict:10} {result['seconds']:5.1f} s", flush=True)
    elapsed = time.perf_counter() - started
    order = {n: k for k, n in enumerate(names)}
    results.sort(key=lambda r: order[r["name"]])
    counts = {v: [r for r in results if r["verdict"] == v]
              for v in ("caught", "survived", "equivalent", "benign", "false alarm", "invalid")}
    scored = len(counts["caught"]) + len(counts["survived"])
    score = len(counts["caught"]) / scored if scored else 0.0
    print()
    print(f"mutation score: {len(counts['caught'])} / {scored} non-equivalent mutants caught = {100 * score:.1f}%  "
          f"({len(results)} run: {len(counts['equivalent'])} equivalent, {len(counts['benign'])} benign, "
          f"{len(counts['false alarm'])} false alarms, {len(counts['invalid'])} invalid; {elapsed:.0f} s)")
    for verdict, title in (("survived", "survivors"), ("false alarm", "false alarms (a correct result failed)"),
                           ("equivalent", "equivalent (excluded)"), ("benign", "benign: not a bug (excluded)"),
                           ("invalid", "invalid (excluded)")):
        if counts[verdict]:
            print(f"\n{title}:")
            for r in counts[verdict]:
                print(f"  {r['name']}: {BY_NAME[r['name']].what} -- {r['why']}")
    if args.json:
        report = {"score": score, "caught": len(counts["caught"]), "non_equivalent": scored, "seconds": elapsed,
                  "false_alarms": [r["name"] for r in counts["false alarm"]],
                  "scenes": list(base["scenes"]), "unusable_scenes": failing, "mode": args.mode,
                  "mutants": [{"name": r["name"], "kind": BY_NAME[r["name"]].kind, "what": BY_NAME[r["name"]].what,
                               "verdict": r["verdict"], "why": r["why"], "changes": r.get("changes", {}),
                               "failed": sorted(s for s, v in r.get("scenes", {}).items()
                                                if not v["passed"] and s not in failing),
                               "seconds": r["seconds"]} for r in results]}
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    return 1 if score < args.target or counts["false alarm"] else 0


if __name__ == "__main__":
    sys.exit(main())
