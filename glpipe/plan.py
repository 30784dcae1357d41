"""One plan, two executors: a scene becomes draws once, here, and both backends execute them.

``plan(scene)`` decides everything about what is drawn: the passes in order (the dynamic cube
maps' faces, the sky, opaque objects, transparent ones sorted or peeled, the 2D shapes), and in
each pass the draw items. A draw item names its program and specialisation, its vertex arrays,
its uniforms by their GLSL names, every texture bound by unit with its whole sampler state, and
the fixed-function state it runs under, as plain data with OpenGL's defaults (the spec's state
tables). The GPU executor (glpipe/gpu/executor.py) issues the items through moderngl; the CPU
executor (glpipe/cpu/pipeline.py) runs its stage modules on them. Neither decides what to draw,
and no item inherits state from the one before it.

Values are as GLSL means them: matrices are (rows, columns) arrays (the GPU uploads them
column-major), vectors and arrays float32, sampler uniforms the unit number.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, replace

import numpy as np

from . import camera, keys, painter
from .constants import ALPHA_IDS, MAX_LAYERS, SOLID_IDS, TEXTURE_UNITS
from .environment import face_scenes, load_cubemap, load_volume
from .lighting import light_arrays, material_terms
from .order import draw_order
from .textures import load_texture

FRAME = "frame"  # the target a plan's picture ends in
IDS = "ids"      # the target of the object ids (plan(scene, ids=True))


# --- fixed-function state, with OpenGL's initial values -------------------------------------
@dataclass(frozen=True)
class DepthState:
    """GL_DEPTH_TEST, glDepthFunc, glDepthMask (spec 17.3.4)."""

    test: bool = False
    func: str = "less"
    write: bool = True


@dataclass(frozen=True)
class BlendState:
    """GL_BLEND, glBlendFuncSeparate, glBlendEquation (spec 17.3.6); factors by their GL names
    in lower case without GL_ (``src_alpha``, ``one_minus_src_alpha``, ...)."""

    enabled: bool = False
    src_rgb: str = "one"
    dst_rgb: str = "zero"
    src_alpha: str = "one"
    dst_alpha: str = "zero"
    equation: str = "add"


@dataclass(frozen=True)
class CullState:
    """GL_CULL_FACE, glCullFace, glFrontFace (spec 14.6.1)."""

    enabled: bool = False
    face: str = "back"
    front_face: str = "ccw"


@dataclass(frozen=True)
class FixedState:
    """Everything a draw sets before it runs. ``scissor`` is (x, y, width, height) or None (off);
    ``polygon_offset`` (factor, units) with (0, 0) meaning GL_POLYGON_OFFSET_FILL off."""

    depth: DepthState = DepthState()
    blend: BlendState = BlendState()
    cull: CullState = CullState()
    scissor: tuple | None = None
    color_mask: tuple = (True, True, True, True)
    polygon_offset: tuple = (0.0, 0.0)


OVER = BlendState(True, "src_alpha", "one_minus_src_alpha", "one", "one_minus_src_alpha")
ADD = BlendState(True, "one", "one", "one", "one")


@dataclass(frozen=True)
class SamplerState:
    """A sampler object's state (spec table 23.18): filters and wraps by their GL names in lower
    case (``linear_mipmap_linear``, ``clamp_to_edge``, ``mirrored_repeat``, ...)."""

    min_filter: str = "nearest_mipmap_linear"
    mag_filter: str = "linear"
    wrap_s: str = "repeat"
    wrap_t: str = "repeat"
    wrap_r: str = "repeat"
    max_anisotropy: float = 1.0


MIN_FILTERS = {"nearest": "nearest", "linear": "linear", "mipmap": "linear_mipmap_linear"}
WRAPS = {"repeat": "repeat", "clamp": "clamp_to_edge", "mirror": "mirrored_repeat"}
TEXEL_EXACT = SamplerState("nearest", "nearest", "clamp_to_edge", "clamp_to_edge", "clamp_to_edge")
BILINEAR_CLAMPED = SamplerState("linear", "linear", "clamp_to_edge", "clamp_to_edge", "clamp_to_edge")


def material_sampler(filter_mode: str, wrap: str) -> SamplerState:
    """A material's ``texture_filter`` and ``texture_wrap`` as sampler state."""
    return SamplerState(MIN_FILTERS[filter_mode], "nearest" if filter_mode == "nearest" else "linear",
                        WRAPS[wrap], WRAPS[wrap], WRAPS[wrap])


# --- what draws read ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Program:
    """A program by its shader files (under shaders/) and the #defines it is specialised on."""

    vertex: str
    fragment: str
    defines: tuple = ()  # ((name, value), ...)

    def __hash__(self) -> int:
        # looked up twice per draw (program and vertex array): the hash of the defines once
        value = self.__dict__.get("_hash")
        if value is None:
            value = hash((self.vertex, self.fragment, self.defines))
            object.__setattr__(self, "_hash", value)
        return value

    def define(self, name: str, default=None):
        return dict(self.defines).get(name, default)


@dataclass(frozen=True)
class PassInput:
    """A texture an executor makes inside a pass: ``opaque_depth``, ``peeled_depth``, ``layer``
    (depth peeling) or ``winding`` (a self-intersecting polygon's winding numbers)."""

    name: str


@dataclass(frozen=True)
class RenderedCube:
    """A cube map whose six faces (+X, -X, +Y, -Y, +Z, -Z) are the colour of earlier targets of
    the same plan; face row 0 is the target's bottom row (GL's rows)."""

    targets: tuple


@dataclass(frozen=True, eq=False)
class TextureBinding:
    """A texture on a unit: ``kind`` "2d" | "3d" | "cube"; ``source`` a glpipe Texture, Volume or
    CubeMap, a RenderedCube or a PassInput; ``sampler`` the whole sampler state."""

    unit: int
    kind: str
    source: object
    sampler: SamplerState


@dataclass(frozen=True, eq=False)
class Geometry:
    """Vertex arrays: ``attributes`` name -> (n, c) float32, ``indices`` (m, 3) uint32 or None,
    ``mode`` "triangles" | "lines" | "line_strip", ``count`` vertices drawn without indices (a
    full-screen triangle has no attributes and count 3). ``key`` identifies arrays that many
    plans share (a mesh), so an executor uploads them once; None: these arrays only."""

    attributes: dict
    indices: np.ndarray | None = None
    mode: str = "triangles"
    count: int = 0
    key: tuple | None = None


FULL_SCREEN = Geometry({}, None, "triangles", 3)


@dataclass(frozen=True, eq=False)
class Draw:
    """One draw item. ``label`` says what it came from (``objects[2]``, ``shapes[0]``, ``sky``);
    ``shape`` is the 2D primitive a shapes draw stands for and ``clip`` the scene's [clip] (the
    reference draws the shape with the seed's algorithms, clipped by the seed's clippers to the
    window the scissor holds); ``prepass`` a draw into a PassInput target this one reads first."""

    program: Program
    geometry: Geometry
    uniforms: dict
    textures: tuple
    state: FixedState
    label: str
    shape: object = None
    clip: object = None
    prepass: "Draw | None" = None


@dataclass(frozen=True, eq=False)
class Peel:
    """Depth peeling of a pass's draws: at most ``layers`` layers, nearest first, each the
    nearest fragment behind the one before and in front of the opaque depth; then ``composite``
    blends each layer (PassInput("layer") on its unit) over the target, farthest first."""

    layers: int
    composite: Draw


@dataclass(frozen=True, eq=False)
class Pass:
    """Draws into one target (``FRAME`` or an offscreen colour + depth target of ``size``), after
    clearing it when ``clear_color`` / ``clear_depth`` are given. ``format``: the colour
    attachment's, "rgba8" or "r32f" (the object ids)."""

    name: str
    target: str
    size: tuple
    draws: tuple
    clear_color: tuple | None = None
    clear_depth: float | None = None
    peel: Peel | None = None
    format: str = "rgba8"


@dataclass(frozen=True, eq=False)
class Plan:
    size: tuple
    passes: tuple
    # (4, 4) the camera's projection: the Frame keeps it to turn window z into distances
    projection: np.ndarray | None = None

    def draws(self):
        """Every draw item in execution order."""
        return [d for p in self.passes for d in p.draws]

    @property
    def targets(self) -> list:
        """The targets rendered, in order: each dynamic cube-map face, then FRAME."""
        seen = []
        for p in self.passes:
            if p.target not in seen:
                seen.append(p.target)
        return seen

    @property
    def offscreen(self) -> list:
        """The offscreen targets (dynamic cube-map faces) in the order they are rendered."""
        return [t for t in self.targets if t not in (FRAME, IDS)]

    def target_plan(self, target: str) -> "Plan":
        """The passes that draw ``target``, as a plan whose FRAME is that target: a face of a
        dynamic cube map judged as a picture of its own."""
        passes = tuple(replace(p, target=FRAME) for p in self.passes if p.target == target)
        return Plan(tuple(passes[0].size), passes)


# --- planning ----------------------------------------------------------------------------------
def plan(scene, ids: bool = False) -> Plan:
    """The scene's passes and draws (cached per scene value). ``ids``: then an IDS pass, after
    FRAME's: the opaque draws again, each writing its object's index + 1 (shaders/id.frag)."""
    return _plan_with_ids(scene) if ids else _plan(scene)


@functools.lru_cache(maxsize=16)
def _plan_with_ids(scene) -> Plan:
    base = _plan(scene)
    draws = [d for p in base.passes if p.target == FRAME and p.name in ("opaque", "painter") for d in p.draws]
    ids = tuple(replace(d, program=Program(d.program.vertex, "id.frag", d.program.defines), textures=(),
                        uniforms={**{k: v for k, v in d.uniforms.items() if not _sampler_uniform(k)},
                                  "u_id": np.int32(_object_index(d.label) + 1)}) for d in draws)
    return Plan(base.size, (*base.passes, Pass("ids", IDS, base.size, ids, (0.0, 0.0, 0.0, 0.0), 1.0, format="r32f")),
                base.projection)


def _object_index(label: str) -> int:
    """k of a draw labelled "objects[k]"."""
    return int(label[label.index("[") + 1:label.index("]")])


def _sampler_uniform(name: str) -> bool:
    return name in TEXTURE_UNITS


@functools.lru_cache(maxsize=16)
def _plan(scene) -> Plan:
    passes = []
    size = tuple(scene.size)
    dynamic = {}
    for index, obj in enumerate(scene.objects):
        m = obj.material
        if m.environment == "scene" and m.reflectivity > 0:
            # the dynamic cube map: six views from the object's centre, planned as scenes of their own
            names = []
            for face, face_scene in enumerate(face_scenes(scene, index)):
                name = f"objects[{index}].face{face}"
                passes += [replace(p, name=f"{name}.{p.name}", target=name) for p in _plan(face_scene).passes]
                names.append(name)
            dynamic[index] = RenderedCube(tuple(names))
    passes += _frame_passes(scene, FRAME, size, dynamic)
    return Plan(size, tuple(passes), camera.camera_matrices(scene.camera, size)[1])


def _frame_passes(scene, target: str, size, dynamic: dict) -> list:
    environment = None if scene.environment.cubemap is None else load_cubemap(scene.environment.cubemap)
    background = tuple(float(v) for v in scene.render.background)
    passes = []
    if environment is not None and scene.environment.background:
        passes.append(Pass("sky", target, size, (_sky_draw(scene, environment),)))
    culling = CullState(scene.render.cull != "none", scene.render.cull if scene.render.cull != "none" else "back")
    objects = _ObjectDraws(scene, environment, dynamic, culling)
    if scene.render.hidden_surface == "bsp":
        # the painter's algorithm: the BSP tree's runs back to front, the depth test off
        passes.append(Pass("painter", target, size, tuple(objects.painter_runs())))
    else:
        order = draw_order(scene)
        opaque = [i for i in order if not scene.objects[i].material.transparent]
        transparent = [i for i in order if scene.objects[i].material.transparent]
        passes.append(Pass("opaque", target, size, tuple(objects.draw(i) for i in opaque)))
        if transparent and scene.render.transparency == "abuffer":
            composite = Draw(Program("sky.vert", "layer.frag"), FULL_SCREEN, {"u_layer": np.int32(0)},
                             (TextureBinding(0, "2d", PassInput("layer"), TEXEL_EXACT),),
                             FixedState(DepthState(False, "less", False), OVER), "layer")
            passes.append(Pass("peel", target, size, tuple(objects.draw(i, peel=True) for i in transparent),
                               peel=Peel(MAX_LAYERS, composite)))
        elif transparent:
            passes.append(Pass("transparent", target, size, tuple(objects.draw(i) for i in transparent)))
    shapes = _shape_draws(scene)
    if shapes:
        passes.append(Pass("shapes", target, size, tuple(shapes)))
    # the target is cleared by its first pass (a pass of its own would cost a tile flush on llvmpipe)
    if not passes:
        return [Pass("clear", target, size, (), background, 1.0)]
    passes[0] = replace(passes[0], clear_color=background, clear_depth=1.0)
    return passes


def _sky_draw(scene, environment) -> Draw:
    """The environment behind the scene: every pixel, no depth test, no depth write (sky.frag)."""
    unit = TEXTURE_UNITS["u_environment"]
    uniforms = {"u_inverse_view_projection": camera.sky_matrix(scene.camera, scene.size),
                "u_viewport": np.asarray(scene.size, dtype=np.float32), "u_environment": np.int32(unit)}
    return Draw(Program("sky.vert", "sky.frag"), FULL_SCREEN, uniforms,
                (TextureBinding(unit, "cube", environment, BILINEAR_CLAMPED),),
                FixedState(DepthState(False, "less", False)), "sky")


SHADING_DEFINES = {"flat": "SHADING_FLAT", "gouraud": "SHADING_GOURAUD", "phong": "SHADING_PHONG"}
MATERIAL_UNIFORMS = tuple(row for row in keys.section("objects.material") if row.uniform)


class _ObjectDraws:
    """The mesh program's draw items of a scene's objects."""

    def __init__(self, scene, environment, dynamic: dict, culling: CullState):
        self.scene = scene
        self.environment = environment
        self.dynamic = dynamic
        self.culling = culling
        self.view, self.projection = camera.camera_matrices(scene.camera, scene.size)
        self.lights = light_arrays(scene)
        self.eye = np.asarray(scene.camera.eye, dtype=np.float32)
        self._parts = {}

    def parts(self, index: int, peel: bool = False):
        """(program, uniforms, textures) of object ``index``, made once."""
        key = (index, peel)
        if key in self._parts:
            return self._parts[key]
        scene, lights = self.scene, self.lights
        obj = scene.objects[index]
        m = obj.material
        reflection = None
        if m.reflectivity > 0:
            reflection = self.dynamic.get(index) if m.environment == "scene" else self.environment
        shading = scene.shading_of(obj)
        mesh = obj.load_mesh()
        defines = {SHADING_DEFINES[shading]: 1, "LIGHT_COUNT": lights.count, "POINT_LIGHT_MASK": lights.point_mask,
                   "ATTENUATION": lights.attenuation, "BLINN": "true" if lights.blinn else "false",
                   "HAS_TEXTURE": int(m.texture is not None), "HAS_SPECULAR_MAP": int(m.specular_map is not None),
                   "HAS_BUMP": int(m.bump_map is not None), "PERSPECTIVE_CORRECT": int(scene.render.perspective_correct),
                   "SOLID": SOLID_IDS.get(m.solid_texture, 0), "HAS_VOLUME": int(m.volume is not None),
                   "HAS_REFLECTION": int(reflection is not None), "PEEL": int(peel),
                   "HAS_VERTEX_COLOR": int(mesh.colors is not None), "ALPHA_MODE": ALPHA_IDS[alpha_output(m, mesh)]}
        defines.update({row.define: int(tuple(np.atleast_1d(getattr(m, row.name))) != tuple(np.atleast_1d(row.default)))
                        for row in MATERIAL_UNIFORMS if row.define})
        model, mvp, normal = camera.object_matrices(obj, self.view, self.projection)
        terms = material_terms(lights, m)
        uniforms = {
            "u_mvp": mvp, "u_model": model, "u_normal_matrix": normal, "u_eye": self.eye,
            "u_light_vector": lights.vectors, "u_attenuation_coefficients": lights.coefficients,
            "u_ambient_term": terms.ambient, "u_light_diffuse": terms.diffuse, "u_light_specular": terms.specular,
        }
        # the material keys whose rows name a uniform (glpipe/keys.py), as float32
        uniforms.update({row.uniform: np.asarray(getattr(m, row.name), np.float32) for row in MATERIAL_UNIFORMS})
        textures = []
        sampler = material_sampler(m.texture_filter, m.texture_wrap)
        for name in ("texture", "specular_map", "bump_map"):
            source = getattr(m, name)
            if source is None:
                continue
            texture = load_texture(source)
            unit = TEXTURE_UNITS[f"u_{name}"]
            uniforms[f"u_{name}"] = np.int32(unit)
            if name == "bump_map":
                uniforms["u_bump_texel"] = (1.0 / np.asarray(texture.size, dtype=np.float32)).astype(np.float32)
            textures.append(TextureBinding(unit, "2d", texture, sampler))
        if m.volume is not None:
            unit = TEXTURE_UNITS["u_volume"]
            uniforms["u_volume"] = np.int32(unit)
            uniforms["u_volume_min"], uniforms["u_volume_size"] = obj.load_mesh().box
            textures.append(TextureBinding(unit, "3d", load_volume(m.volume), BILINEAR_CLAMPED))
        if reflection is not None:
            unit = TEXTURE_UNITS["u_environment"]
            uniforms["u_environment"] = np.int32(unit)
            textures.append(TextureBinding(unit, "cube", reflection, BILINEAR_CLAMPED))
        if peel:
            for name in ("u_opaque_depth", "u_peeled_depth"):
                uniforms[name] = np.int32(TEXTURE_UNITS[name])
                textures.append(TextureBinding(TEXTURE_UNITS[name], "2d", PassInput(name[2:]), TEXEL_EXACT))
        program = Program("mesh.vert", "mesh.frag", tuple(defines.items()))
        self._parts[key] = (program, uniforms, tuple(textures))
        return self._parts[key]

    def state(self, transparent: bool, peel: bool) -> FixedState:
        if transparent and not peel:
            # blended over what is drawn, depth-tested against it without writing depth
            return FixedState(DepthState(True, "less", False), OVER, self.culling)
        return FixedState(DepthState(True, "less", True), BlendState(), self.culling)

    def draw(self, index: int, peel: bool = False) -> Draw:
        obj = self.scene.objects[index]
        program, uniforms, textures = self.parts(index, peel)
        shading = self.scene.shading_of(obj)
        mesh = obj.load_mesh()
        attributes, faces = mesh.program_inputs(shading == "flat")
        tangents = obj.material.bump_map is not None and faces is not None
        if tangents:
            attributes = {**attributes, "a_tangent": mesh.tangents}
        geometry = Geometry(attributes, faces, "triangles", len(attributes["a_position"]), (mesh, shading == "flat", tangents))
        return Draw(program, geometry, uniforms, textures, self.state(obj.material.transparent, peel), f"objects[{index}]")

    def painter_runs(self) -> list:
        draws = []
        state = FixedState(DepthState(False, "less", True), BlendState(), self.culling)
        for run in painter.runs(self.scene):
            program, uniforms, textures = self.parts(run.object_index)
            shading = self.scene.shading_of(self.scene.objects[run.object_index])
            attributes = painter.run_attributes(run, shading)
            geometry = Geometry(attributes, None, "triangles", len(attributes["a_position"]))
            draws.append(Draw(program, geometry, uniforms, textures, state, f"objects[{run.object_index}]"))
        return draws


def alpha_output(material, mesh) -> str:
    """What mesh.frag does with alpha (a glpipe.constants.ALPHA_OUTPUTS name) for a material's
    alpha_mode: blend keeps it; opaque writes 1; mask tests it against alpha_cutoff. "auto" is
    blend below opacity 1, else mask where the colour texture or the vertex colours hold an
    alpha below 1 (a cut-out), else opaque (kept: it is 1 everywhere)."""
    mode = material.alpha_mode
    if mode == "auto":
        if material.opacity < 1.0:
            return "keep"
        cutout = material.texture is not None and int(load_texture(material.texture).levels[0][..., 3].min()) < 255
        cutout = cutout or (mesh.colors is not None and float(mesh.colors[:, 3].min()) < 1.0)
        return "mask" if cutout else "keep"
    return {"blend": "keep", "opaque": "opaque", "mask": "mask"}[mode]


def _shape_draws(scene) -> list:
    """The scene's [[shapes]], in order, over everything: GL_LINES for lines, ear-clipped
    triangles for simple polygons, winding numbers for self-intersecting ones, a fragment shader's
    sign changes for curves and circles, the reference's own samples joined by GL_LINE_STRIP for
    explicit and parametric curves. The [clip] window is the scissor."""
    if not scene.shapes:
        return []  # and the shape modules stay unimported (start-up)
    from .expressions import parse
    from .shapes import circle_expression, explicit_points, parametric_points, pixel_index_view
    from .triangulate import is_simple, triangulate_ear_clipping, triangulate_fan

    window = scene.clip.window
    scissor = None if window is None else (window[0], window[1], window[2] - window[0], window[3] - window[1])
    state = FixedState(DepthState(False, "less", False), scissor=scissor)
    size = np.asarray(scene.size, dtype=np.float32)
    draws = []
    for k, shape in enumerate(scene.shapes):
        label = f"shapes[{k}]"
        color = np.asarray(shape.color, dtype=np.float32)
        if shape.type in ("circle", "curve", "partition"):
            text = circle_expression(shape) if shape.type == "circle" else shape.expression
            view = pixel_index_view(scene.size) if shape.type == "circle" else shape.view
            defines = (("CURVE(x, y)", parse(text, allowed=("x", "y")).glsl), ("PARTITION", int(shape.type == "partition")),
                       ("DISTANCE", int(shape.type == "curve" and shape.method == "distance")))
            uniforms = {"u_view": np.asarray(view, np.float32), "u_size": size, "u_color": color,
                        "u_positive_color": np.asarray(shape.positive_color, np.float32),
                        "u_negative_color": np.asarray(shape.negative_color, np.float32)}
            draws.append(Draw(Program("sky.vert", "implicit_curve.frag", defines), FULL_SCREEN, uniforms, (), state,
                              label, shape=shape, clip=scene.clip))
            continue
        points = np.asarray(shape.points, dtype=np.float32)
        uniforms = {"u_size": size, "u_color": color}
        if shape.type in ("explicit", "parametric"):
            if shape.type == "explicit":
                samples = explicit_points(parse(shape.expression, allowed=("x",)), shape.view, scene.size)
            else:
                samples = parametric_points(parse(shape.expression_x, allowed=("t",)), parse(shape.expression_y, allowed=("t",)),
                                            shape.t_range, shape.view, scene.size)
            finite = np.isfinite(samples).all(axis=1)
            if finite.all():
                samples = np.ascontiguousarray(samples, dtype=np.float32)
                geometry = Geometry({"a_pixel": samples}, None, "line_strip", len(samples))
            else:
                # a gap where the curve is undefined (NaN, a pole): the segments between
                # consecutive defined samples only, never one across the gap
                pairs = finite[:-1] & finite[1:]
                vertices = np.stack([samples[:-1][pairs], samples[1:][pairs]], axis=1).reshape(-1, 2)
                geometry = Geometry({"a_pixel": np.ascontiguousarray(vertices, np.float32)}, None, "lines", len(vertices))
        elif shape.type == "polygon" and not is_simple(points):
            fan = np.ascontiguousarray(points[triangulate_fan(points)].reshape(-1, 2), dtype=np.float32)
            count = Draw(Program("shape.vert", "winding.frag"), Geometry({"a_pixel": fan}, None, "triangles", len(fan)),
                         {"u_size": size}, (), FixedState(DepthState(False, "less", False), ADD), f"{label}.winding")
            even_odd = int(shape.fill == "even-odd")
            draws.append(Draw(Program("sky.vert", "fill.frag", (("EVEN_ODD", even_odd),)), FULL_SCREEN,
                              {"u_winding": np.int32(0), "u_color": color},
                              (TextureBinding(0, "2d", PassInput("winding"), TEXEL_EXACT),), state, label, shape=shape, clip=scene.clip, prepass=count))
            continue
        elif shape.type == "polygon":
            vertices = np.ascontiguousarray(points[triangulate_ear_clipping(points)].reshape(-1, 2), dtype=np.float32)
            geometry = Geometry({"a_pixel": vertices}, None, "triangles", len(vertices))
        else:
            # segment ends at the centres of their pixels; GL_LINES draws each by GL's line rule
            vertices = np.ascontiguousarray((np.stack([points[:-1], points[1:]], axis=1).reshape(-1, 2)
                                             + np.float32(0.5)), dtype=np.float32)
            geometry = Geometry({"a_pixel": vertices}, None, "lines", len(vertices))
        draws.append(Draw(Program("shape.vert", "shape.frag"), geometry, uniforms, (), state, label, shape=shape, clip=scene.clip))
    return draws

