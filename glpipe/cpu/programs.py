"""The numpy twins of shaders/mesh.vert and shaders/mesh.frag, run on whole arrays.

Matrix-vector products are summed column by column in float32, in the order llvmpipe's
compiled shader does (``((m0 x + m1 y) + m2 z) + m3 w``, no fused multiply-add), so the clip
coordinates are the GPU's to the bit. Varyings travel as dicts of (n, c) float32 arrays named
as in shaders/mesh_varyings.glsl.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..constants import ALPHA_OUTPUTS, SOLID_TEXTURES
from ..lighting import LightArrays, MaterialTerms
from ..plan import MIN_FILTERS, WRAPS
from . import kernels
from .cubemap import sample_cube, sample_cube_corner_range, sample_volume
from .shading import dot, fragment_color, illuminate, normalize, reflect
from .solid import solid_color
from .texture import WRAP_CODES, Sampler, level_of_detail, level_table, sample

F32 = np.float32
WHITE = np.ones(4, dtype=F32)


def mat_vec(matrix: np.ndarray, v: np.ndarray) -> np.ndarray:
    """GLSL ``M * v`` for (r, c) float32 M and (n, c) float32 v -> (n, r), summed left to right."""
    m = matrix.astype(F32)
    v = v.astype(F32, copy=False)
    if kernels.enabled() and v.ndim == 2 and m.ndim == 2:
        return kernels.get().mat_vec(m, v)
    acc = v[:, 0:1] * m[:, 0]
    for c in range(1, m.shape[1]):
        acc = acc + v[:, c:c + 1] * m[:, c]
    return acc


def homogeneous(p: np.ndarray) -> np.ndarray:
    """(n, 3) -> (n, 4) with w = 1: GLSL's vec4(p, 1.0)."""
    return np.concatenate([p.astype(F32), np.ones((len(p), 1), dtype=F32)], axis=1)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


@dataclass
class MeshUniforms:
    """What mesh.vert and mesh.frag read, from a plan's draw item (:func:`mesh_uniforms`).

    The lights' packed arrays and the light-times-material products are the draw's uniforms of
    the same GLSL names; the specialisation (light count, point mask, attenuation, Blinn) its
    program's #defines. Samplers pair each bound texture with its sampler state.
    """

    mvp: np.ndarray        # (4, 4) float32   u_mvp
    model: np.ndarray      # (4, 4) float32   u_model
    normal: np.ndarray     # (3, 3) float32   u_normal_matrix
    eye: np.ndarray        # (3,) float32     u_eye
    lights: LightArrays
    terms: MaterialTerms
    shininess: float
    uv_scale: np.ndarray
    opacity: float
    bump_scale: float
    bump_texel: np.ndarray | None
    texture: Sampler | None
    specular_map: Sampler | None
    bump_map: Sampler | None
    solid: str | None              # a solid texture's name
    solid_scale: float
    volume: object                 # a glpipe.environment.Volume
    volume_min: np.ndarray | None  # (3,) its box in object space
    volume_size: np.ndarray | None
    environment: object            # a glpipe.environment.CubeMap to reflect
    reflectivity: float
    uniforms: dict                 # every uniform of the draw by its GLSL name (u_shininess, ...)
    vertex_color: bool = False     # HAS_VERTEX_COLOR: a_color scales the base colour
    alpha_output: str = "keep"     # ALPHA_MODE, by its glpipe.constants.ALPHA_OUTPUTS name
    # spec mode only: the reflection's lookup with its cube-corner tap at the least (0) or the
    # greatest (1) the spec permits (cubemap.sample_cube_corner_range); None: as GL_LINEAR samples
    environment_corner: int | None = None

    @property
    def uses_uv(self) -> bool:
        return any(s is not None for s in (self.texture, self.specular_map, self.bump_map))

    @property
    def uses_object_position(self) -> bool:
        return self.solid is not None or self.volume is not None


# the plan's GL names back to the reference sampler's (the plan's own tables, inverted)
FILTER_MODES = {gl_name: mode for mode, gl_name in MIN_FILTERS.items()}
WRAP_MODES = {gl_name: mode for mode, gl_name in WRAPS.items()}


def texture_sampler(texture, state) -> Sampler:
    """A 2D texture with a plan's SamplerState, as the reference's sampler implements it."""
    mag = "nearest" if state.min_filter == "nearest" else "linear"
    if state.min_filter not in FILTER_MODES or state.mag_filter != mag or state.wrap_s != state.wrap_t \
            or state.wrap_s not in WRAP_MODES or state.max_anisotropy != 1.0:
        raise NotImplementedError(f"the reference samples nearest, linear or linear_mipmap_linear with one wrap "
                                  f"for s and t and no anisotropy, not {state}")
    return Sampler(texture, FILTER_MODES[state.min_filter], WRAP_MODES[state.wrap_s])


def mesh_uniforms(program, uniforms: dict, bound: dict) -> MeshUniforms:
    """The MeshUniforms of a draw item: ``program`` its plan Program, ``uniforms`` GLSL name ->
    value, ``bound`` unit -> (texture source, SamplerState), sources already resolved."""
    define = program.define

    def unit_of(name):
        value = uniforms.get(name)
        return bound.get(int(value)) if value is not None else None

    def sampler(name):
        found = unit_of(name)
        return None if found is None else texture_sampler(*found)

    lights = LightArrays(count=int(define("LIGHT_COUNT")), point_mask=int(define("POINT_LIGHT_MASK")),
                         vectors=uniforms["u_light_vector"], colors=None, ambient=None,
                         attenuation=int(define("ATTENUATION")), coefficients=uniforms["u_attenuation_coefficients"],
                         blinn=define("BLINN") == "true")
    terms = MaterialTerms(uniforms["u_ambient_term"], uniforms["u_light_diffuse"], uniforms["u_light_specular"])
    solid = int(define("SOLID", 0))
    volume = unit_of("u_volume") if define("HAS_VOLUME") else None
    environment = unit_of("u_environment") if define("HAS_REFLECTION") else None
    return MeshUniforms(
        uniforms["u_mvp"], uniforms["u_model"], uniforms["u_normal_matrix"], uniforms["u_eye"], lights, terms,
        float(uniforms["u_shininess"]), uniforms["u_uv_scale"], float(uniforms["u_opacity"]),
        float(uniforms["u_bump_scale"]), uniforms.get("u_bump_texel"),
        sampler("u_texture") if define("HAS_TEXTURE") else None,
        sampler("u_specular_map") if define("HAS_SPECULAR_MAP") else None,
        sampler("u_bump_map") if define("HAS_BUMP") else None,
        SOLID_TEXTURES[solid - 1] if solid else None, float(uniforms["u_solid_scale"]),
        None if volume is None else volume[0], uniforms.get("u_volume_min"), uniforms.get("u_volume_size"),
        None if environment is None else environment[0], float(uniforms["u_reflectivity"]), uniforms,
        vertex_color=bool(define("HAS_VERTEX_COLOR", 0)), alpha_output=ALPHA_OUTPUTS[int(define("ALPHA_MODE", 0))])


@dataclass
class VertexOutput:
    """gl_Position (n, 4) float32, and the smooth and flat varyings, name -> (n, c) float32."""

    gl_Position: np.ndarray
    smooth: dict
    flat: dict


def mesh_vertex_shader(shading: str, attributes: dict, u: MeshUniforms) -> VertexOutput:
    """mesh.vert for one shading mode; ``attributes``: a_position, a_normal, a_uv, a_tangent, a_centroid."""
    position = homogeneous(attributes["a_position"])
    gl_Position = mat_vec(u.mvp, position)
    smooth, flat = {}, {}
    if u.uses_uv:
        smooth["v_uv"] = attributes["a_uv"].astype(F32) * u.uv_scale
    if u.vertex_color:
        smooth["v_color"] = attributes["a_color"].astype(F32)
    if u.uses_object_position:
        smooth["v_object_position"] = attributes["a_position"].astype(F32)
    if shading in ("flat", "gouraud"):
        if shading == "flat":
            # one intensity per polygon: its face normal, evaluated at its centroid
            where = mat_vec(u.model[:3], homogeneous(attributes["a_centroid"]))
        else:
            # lighting at the vertex, then interpolated
            where = mat_vec(u.model[:3], position)
        diffuse, specular = illuminate(where, normalize(mat_vec(u.normal, attributes["a_normal"])), u.eye, u.lights,
                                       u.terms, u.shininess)
        out = flat if shading == "flat" else smooth
        out["v_diffuse"] = np.clip(diffuse, F32(0), F32(1))
        out["v_specular"] = np.clip(specular, F32(0), F32(1))
    else:
        smooth["v_world_position"] = mat_vec(u.model[:3], position)  # xyz of u_model * p: its first 3 rows
        smooth["v_world_normal"] = mat_vec(u.normal, attributes["a_normal"])
        if u.bump_map is not None:
            tangent = attributes["a_tangent"].astype(F32)
            smooth["v_world_tangent"] = np.concatenate([mat_vec(u.model[:3, :3], tangent[:, :3]), tangent[:, 3:]], axis=1)
    return VertexOutput(gl_Position, smooth, flat)


def bumped(N: np.ndarray, tangent: np.ndarray, uv: np.ndarray, u: MeshUniforms) -> np.ndarray:
    """mesh.frag's bumped(): N' = normalize(N - bump_scale (dh/du T + dh/dv B))."""
    if kernels.enabled() and u.bump_map.filter != "nearest" and all(a.dtype == F32 for a in (N, tangent, uv)):
        # the compiled twin: the same operations, one loop per fragment (kernels.py)
        table = level_table(u.bump_map.texture)
        return kernels.get().bumped(N, tangent, uv, F32(u.bump_texel[0]), F32(u.bump_texel[1]), F32(u.bump_scale),
                                    table.lanes, table.offset, table.width, table.height, table.width_f,
                                    table.height_f, table.power_of_two, WRAP_CODES[u.bump_map.wrap])
    T = normalize(tangent[:, :3] - N * dot(N, tangent[:, :3])[:, None])
    B = tangent[:, 3:4] * cross(N, T)
    du = np.array([u.bump_texel[0], 0], dtype=F32)
    dv = np.array([0, u.bump_texel[1]], dtype=F32)
    height = lambda st: sample(u.bump_map, st, np.zeros(len(st), dtype=F32))[:, 0]  # textureLod(..., 0.0).r
    dh_du = F32(0.5) * (height(uv + du) - height(uv - du))
    dh_dv = F32(0.5) * (height(uv + dv) - height(uv - dv))
    return normalize(N - F32(u.bump_scale) * (dh_du[:, None] * T + dh_dv[:, None] * B))


def mesh_fragment_shader(shading: str, smooth: dict, flat: dict, u: MeshUniforms, uv_derivatives=None,
                         lod=None) -> np.ndarray:
    """mesh.frag: (k, 4) float32 colours from the fragments' varyings.

    uv_derivatives : ((k, 2), (k, 2)) d(uv)/dx and d(uv)/dy over each fragment's 2x2 quad,
    for the mipmap level of detail.
    lod : None for the reference's level of detail, or ``lod(texture, dx, dy) -> (k,)`` lambda
    (the spec mode asks for the ends of the interval the spec permits).
    """
    if shading == "phong":
        N = normalize(smooth["v_world_normal"])
        if u.bump_map is not None:
            N = bumped(N, smooth["v_world_tangent"], smooth["v_uv"], u)
        diffuse, specular = illuminate(smooth["v_world_position"], N, u.eye, u.lights, u.terms, u.shininess)
    else:
        source = flat if shading == "flat" else smooth
        diffuse, specular = source["v_diffuse"], source["v_specular"]
    albedo = base_color(len(diffuse), smooth, u, uv_derivatives, lod)
    if u.specular_map is not None:
        specular = specular * sample(u.specular_map, smooth["v_uv"], _lod(u.specular_map, uv_derivatives, lod))[:, :3]
    rgba = fragment_color(diffuse, albedo, specular, u.uniforms["u_emission"], u.opacity)
    if u.alpha_output != "keep":
        rgba[:, 3] = F32(1)  # opaque, or a mask's fragments that passed the alpha test
    if u.environment is not None and u.reflectivity > 0:
        # the environment seen in the mirror direction R = reflect(-V, N), mixed in by reflectivity
        R = reflect(normalize(smooth["v_world_position"] - u.eye), N)
        color = rgba[:, :3]
        seen = sample_cube(u.environment, R) if u.environment_corner is None else \
            sample_cube_corner_range(u.environment, R)[u.environment_corner]
        rgba[:, :3] = color + F32(u.reflectivity) * (seen[:, :3] - color)
    return rgba


def base_color(count: int, smooth: dict, u: MeshUniforms, uv_derivatives=None, lod=None) -> np.ndarray:
    """mesh.frag's albedo at ``count`` fragments, (k, 4) float32: texture colour x vertex colour,
    the RGB times a solid texture, all times a volume texture (1 where a term is absent)."""
    if u.texture is None and not u.vertex_color and u.solid is None and u.volume is None:
        return np.broadcast_to(WHITE, (count, 4))  # no term at all: white, read-only, nothing to fill
    albedo = np.ones((count, 4), dtype=F32)
    if u.texture is not None:
        albedo = sample(u.texture, smooth["v_uv"], _lod(u.texture, uv_derivatives, lod))
    if u.vertex_color:
        albedo = albedo * smooth["v_color"]
    if u.solid is not None:
        albedo[:, :3] = albedo[:, :3] * solid_color(u.solid, smooth["v_object_position"] * F32(u.solid_scale))
    if u.volume is not None:
        albedo = albedo * sample_volume(u.volume, (smooth["v_object_position"] - u.volume_min) / u.volume_size)
    return albedo


def mesh_alpha(shading: str, smooth: dict, flat: dict, u: MeshUniforms, uv_derivatives=None, lod=None) -> np.ndarray:
    """mesh.frag's alpha before its alpha test, (k,) float32: opacity x the base colour's alpha.
    Arguments as mesh_fragment_shader's."""
    count = len(next(iter(smooth.values()))) if smooth else len(next(iter(flat.values())))
    return F32(u.opacity) * base_color(count, smooth, u, uv_derivatives, lod)[:, 3]


def alpha_kept(alpha: np.ndarray, u: MeshUniforms) -> np.ndarray:
    """mesh.frag's alpha test (ALPHA_MODE == ALPHA_MASK): (k,) bool, False where
    ``alpha < u_alpha_cutoff`` discards the fragment."""
    return ~(alpha < F32(u.uniforms["u_alpha_cutoff"]))


def sky_fragment_shader(inverse_view_projection: np.ndarray, size, environment) -> np.ndarray:
    """sky.frag at every pixel centre: (H * W, 4) float32 in GL row order (row 0 at the bottom)."""
    rgb = sample_cube(environment, sky_rays(inverse_view_projection, size))[:, :3]
    return np.concatenate([rgb, np.ones((len(rgb), 1), dtype=F32)], axis=1)


def sky_rays(inverse_view_projection: np.ndarray, size, pixels=None) -> np.ndarray:
    """(n, 3) float32: sky.frag's ray through each pixel centre (GL row order), or through the
    flat GL-order ``pixels`` only."""
    width, height = size
    if pixels is None:
        y, x = np.mgrid[0:height, 0:width]
    else:
        y, x = np.divmod(np.asarray(pixels), width)
    frag_xy = np.stack([x.ravel() + 0.5, y.ravel() + 0.5], axis=1).astype(F32)
    ndc = frag_xy / np.array([width, height], dtype=F32) * F32(2.0) - F32(1.0)
    point = mat_vec(inverse_view_projection, np.concatenate([ndc, np.ones((len(ndc), 2), dtype=F32)], axis=1))
    return point[:, :3] / point[:, 3:4]


def _lod(sampler: Sampler, uv_derivatives, choice=None):
    if sampler.filter != "mipmap" or uv_derivatives is None:
        return None
    return (choice or level_of_detail)(sampler.texture, *uv_derivatives)
