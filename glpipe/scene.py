"""Scene description: dataclasses and the TOML loader.

A scene file is TOML (stdlib ``tomllib``). Every key has a default; an unknown key, a wrong type, a
wrong length or an unknown choice is a :class:`SceneError` that names the file, the line where it
can be found, the key path (``objects[2].material.shininess``) and what was expected.
"""
from __future__ import annotations

import dataclasses
import re
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from .errors import SceneError

SHADING_MODES = ("flat", "gouraud", "phong")
CULL_MODES = ("back", "front", "none")
LIGHT_TYPES = ("point", "directional")
ATTENUATION_MODES = ("none", "inverse_square", "seed", "gl")
SPECULAR_MODELS = ("phong", "blinn")
PROJECTIONS = ("perspective", "orthographic")
TEXTURE_FILTERS = ("nearest", "linear", "mipmap")
TEXTURE_WRAPS = ("repeat", "clamp", "mirror")
SOLID_TEXTURES = ("checker3d", "wood", "marble", "noise")  # their SOLID_* numbers are 1, 2, 3, 4
MESH_FILE_SUFFIXES = (".obj", ".ply", ".stl", ".gltf", ".glb", ".off")


@dataclass(frozen=True)
class RenderSettings:
    size: tuple[int, int] = (256, 256)
    background: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    shading: str = "phong"
    cull: str = "back"
    # false: every varying is interpolated screen-space affine (GLSL noperspective)
    perspective_correct: bool = True
    # "bsp": the painter's algorithm over a BSP tree, depth test off (glpipe/painter.py)
    hidden_surface: str = "zbuffer"
    # "abuffer": transparent fragments resolved per pixel in depth order (CPU: an A-buffer, GPU:
    # depth peeling), instead of objects sorted back to front
    transparency: str = "sorted"


@dataclass(frozen=True)
class Camera:
    eye: tuple[float, float, float] = (0.0, 0.0, 3.0)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    fov_y: float = 45.0
    near: float = 0.1
    far: float = 100.0
    projection: str = "perspective"
    ortho_height: float = 2.0


@dataclass(frozen=True)
class Lighting:
    ambient: tuple[float, float, float] = (0.2, 0.2, 0.2)
    attenuation: str = "none"
    # kc, kl, kq of the "gl" mode: 1 / (kc + kl d + kq d^2)
    attenuation_coefficients: tuple[float, float, float] = (1.0, 0.0, 0.0)
    specular: str = "phong"


@dataclass(frozen=True)
class Light:
    type: str = "point"
    position: tuple[float, float, float] = (2.0, 2.0, 2.0)
    # direction the light travels, for directional lights (from the light towards the scene)
    direction: tuple[float, float, float] = (-1.0, -1.0, -1.0)
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class Material:
    ambient: tuple[float, float, float] = (0.8, 0.8, 0.8)
    diffuse: tuple[float, float, float] = (0.8, 0.8, 0.8)
    specular: tuple[float, float, float] = (0.5, 0.5, 0.5)
    shininess: float = 32.0
    # textures: a built-in name ("checker", "uv_grid") or an absolute image path; None = none
    texture: str | Path | None = None
    texture_filter: str = "mipmap"
    texture_wrap: str = "repeat"
    uv_scale: tuple[float, float] = (1.0, 1.0)
    specular_map: str | Path | None = None
    bump_map: str | Path | None = None
    bump_scale: float = 1.0
    opacity: float = 1.0
    # environment mapping: the mirror direction's colour mixed in by reflectivity
    reflectivity: float = 0.0
    environment: str | None = None     # "scene": a dynamic cube map seen from the object's centre
    cubemap_size: int = 128
    # solid (3D) textures, in object space
    solid_texture: str | None = None
    solid_scale: float = 4.0
    volume: Path | None = None

    @property
    def transparent(self) -> bool:
        return self.opacity < 1.0


SHAPE_TYPES = ("line", "polyline", "polygon", "circle", "curve", "partition", "explicit", "parametric")
CLIP_ALGORITHMS = ("sutherland-hodgman", "cohen-sutherland")
LINE_ALGORITHMS = ("bresenham", "dda")
FILL_RULES = ("even-odd", "non-zero")


@dataclass(frozen=True)
class Shape:
    """A 2D primitive drawn over the image in pixel coordinates (origin bottom-left, y up).

    points : ((x, y), ...) for lines, polylines (integer pixels) and polygons
    """

    type: str = "line"
    points: tuple = ()
    algorithm: str = "bresenham"
    fill: str = "even-odd"
    center: tuple[int, int] = (0, 0)
    radius: int = 1
    expression: str = ""
    view: tuple[float, float, float, float] = (-1.0, -1.0, 1.0, 1.0)
    color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    # curves: "sign" (F changes sign between pixel centres) or "distance" (|F| / |grad F| < 1/2 pixel)
    method: str = "sign"
    # parametric: x(t), y(t) over t_range
    expression_x: str = ""
    expression_y: str = ""
    t_range: tuple[float, float] = (0.0, 1.0)
    # partition: the colours of F > 0 and F < 0 (F = 0 takes ``color``)
    positive_color: tuple[float, float, float, float] = (0.85, 0.45, 0.25, 1.0)
    negative_color: tuple[float, float, float, float] = (0.2, 0.4, 0.8, 1.0)


@dataclass(frozen=True)
class Clip:
    """[clip]: a window [xmin, ymin, xmax, ymax] in whole pixels that shapes are clipped to."""

    window: tuple[int, int, int, int] | None = None
    algorithm: str = "sutherland-hodgman"  # for polygons; lines always use Cohen-Sutherland


@dataclass(frozen=True)
class Environment:
    """[environment]: a cube map (built-in name or absolute path) and whether it is the background."""

    cubemap: str | Path | None = None
    background: bool = True


@dataclass(frozen=True)
class SceneObject:
    mesh: str = "icosphere"
    # built-in primitive parameters, or empty for a mesh file
    params: tuple[tuple[str, Any], ...] = ()
    # absolute path when ``mesh`` names a file
    mesh_path: Path | None = None
    translate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    shading: str | None = None
    material: Material = field(default_factory=Material)

    def load_mesh(self):
        """The object's :class:`glpipe.meshes.Mesh`, cached across renders."""
        from .meshes import load_mesh

        return load_mesh(self.mesh, self.params, self.mesh_path)


DEFAULT_LIGHTS = (Light(type="directional", direction=(-1.0, -1.0, -2.0)),)


@dataclass(frozen=True)
class Scene:
    render: RenderSettings = field(default_factory=RenderSettings)
    camera: Camera = field(default_factory=Camera)
    lighting: Lighting = field(default_factory=Lighting)
    lights: tuple[Light, ...] = DEFAULT_LIGHTS
    objects: tuple[SceneObject, ...] = ()
    path: Path | None = None
    # [compare] overrides of glpipe.tolerances.DEFAULT, as (key, value) pairs
    compare: tuple[tuple[str, Any], ...] = ()
    environment: Environment = field(default_factory=Environment)
    shapes: tuple[Shape, ...] = ()
    clip: Clip = field(default_factory=Clip)

    @property
    def size(self) -> tuple[int, int]:
        return self.render.size

    def with_size(self, size) -> "Scene":
        """A copy rendered at ``size = (width, height)``."""
        return dataclasses.replace(self, render=dataclasses.replace(self.render, size=tuple(size)))

    def shading_of(self, obj: SceneObject) -> str:
        return obj.shading or self.render.shading


# ---------------------------------------------------------------------------------------------
# Loading


def builtin_scene_dir() -> Path:
    """Folder of the scenes shipped with the package (``scenes/`` in the source tree)."""
    return Path(str(resources.files("glpipe.scenes")))


def resolve_scene_path(name) -> Path:
    """A scene file path; a bare name such as ``showcase`` also finds a shipped scene."""
    path = Path(name)
    if path.exists():
        return path
    shipped = builtin_scene_dir() / (path.name if path.suffix == ".toml" else path.name + ".toml")
    if shipped.exists() and len(path.parts) <= 2:
        return shipped
    return path


def load_scene(path) -> Scene:
    """Read a scene file; raises :class:`SceneError` on anything unreadable or unknown."""
    path = resolve_scene_path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SceneError(f"{path}: scene file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: cannot read scene file: {exc}") from None
    return parse_scene(text, path)


def parse_scene(text: str, path: Path | str = "<scene>") -> Scene:
    """Parse scene TOML ``text``; relative files resolve against ``path``'s folder."""
    path = Path(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column \d+\)", msg)
        if m:
            where = f"{path}:{m.group(1)}"
        elif "end of document" in msg:
            where = f"{path}:{max(1, len(text.splitlines()))}"
        else:
            where = str(path)
        reason = re.sub(r" \(at (line|end of document).*", "", msg)
        raise SceneError(f"{where}: invalid TOML: {reason}") from None
    ctx = _Context(path, _key_lines(text))
    root = _Table(ctx, data, "")
    render = _read_render(root.table("render"))
    environment = _read_environment(root.table("environment"))
    camera = _read_camera(root.table("camera"))
    lighting = _read_lighting(root.table("lighting"))
    light_tables = root.array_of_tables("lights")
    # no [[lights]] at all gets one default light; an explicit `lights = []` means none
    lights = tuple(_read_light(t) for t in light_tables) if "lights" in data else DEFAULT_LIGHTS
    objects = tuple(_read_object(t, render, environment) for t in root.array_of_tables("objects"))
    compare = _read_compare(root.table("compare"))
    shapes = tuple(_read_shape(t) for t in root.array_of_tables("shapes"))
    clip = _read_clip(root.table("clip"))
    root.finish()
    return Scene(render, camera, lighting, lights, objects, path, compare, environment, shapes, clip)


def _read_clip(t: "_Table") -> Clip:
    window = t.vec("window", 4, (0, 0, 0, 0)) if "window" in t.data else None
    if window is not None:
        if any(v != int(v) for v in window) or window[2] <= window[0] or window[3] <= window[1]:
            t.fail("window", "[xmin, ymin, xmax, ymax] in whole pixels with xmax > xmin and ymax > ymin", list(window))
        window = tuple(int(v) for v in window)
    clip = Clip(window, t.choice("algorithm", CLIP_ALGORITHMS, Clip().algorithm))
    t.finish()
    return clip


def _read_shape(t: "_Table") -> Shape:
    from .triangulate import is_simple, signed_area
    from .expressions import ExpressionError, parse

    d = Shape()
    kind = t.choice("type", SHAPE_TYPES, None)
    if kind is None:
        t.fail("type", "a shape type: " + " | ".join(f'"{k}"' for k in SHAPE_TYPES), "nothing (the key is required)")
    points = tuple(tuple(p) for p in t.vec_array("points", 2, []))
    algorithm = t.choice("algorithm", LINE_ALGORITHMS, d.algorithm)
    fill = t.choice("fill", FILL_RULES, d.fill)
    center = t.vec("center", 2, d.center)
    radius = t.integer("radius", d.radius, low=0)
    expression = t.string("expression", d.expression)
    view = t.vec("view", 4, d.view)
    color = t.vec("color", 4, d.color)
    positive = t.vec("positive_color", 4, d.positive_color)
    negative = t.vec("negative_color", 4, d.negative_color)
    expression_x = t.string("expression_x", d.expression_x)
    expression_y = t.string("expression_y", d.expression_y)
    t_range = t.vec("t_range", 2, d.t_range)
    method = t.choice("method", ("sign", "distance"), d.method)
    if kind in ("line", "polyline", "circle"):
        integral = points if kind != "circle" else (center,)
        if any(v != int(v) for p in integral for v in p):
            t.fail("points" if kind != "circle" else "center", "whole pixel coordinates for this algorithm", list(map(list, integral)))
    needed = {"line": 2, "polyline": 2, "polygon": 3}.get(kind, 0)
    if kind == "line" and len(points) != 2:
        t.fail("points", "exactly 2 points [[x1, y1], [x2, y2]]", f"{len(points)} points (count)")
    if len(points) < needed:
        t.fail("points", f"at least {needed} points", f"{len(points)} points (count)")
    if kind == "polygon" and len(points) >= 3 and abs(signed_area(points)) == 0 and is_simple(points):
        t.fail("points", "a polygon with an area (not all its points on one line)", "a flat polygon (points)")
    checks = {"curve": [("expression", ("x", "y"))], "partition": [("expression", ("x", "y"))],
              "explicit": [("expression", ("x",))], "parametric": [("expression_x", ("t",)), ("expression_y", ("t",))]}
    for key, names in checks.get(kind, []):
        try:
            parse({"expression": expression, "expression_x": expression_x, "expression_y": expression_y}[key], allowed=names)
        except ExpressionError as exc:
            raise SceneError(f"{t.ctx.where(t._path(key))}: {t._path(key)}: {exc}") from None
    if kind == "parametric" and t_range[1] <= t_range[0]:
        t.fail("t_range", "[t0, t1] with t1 > t0", list(t_range))
    if kind in ("curve", "partition", "explicit", "parametric"):
        if view[2] <= view[0] or view[3] <= view[1]:
            t.fail("view", "[xmin, ymin, xmax, ymax] with xmax > xmin and ymax > ymin", list(view))
    shape = Shape(kind, points, algorithm, fill, tuple(int(v) for v in center), radius, expression, view, color,
                  method, expression_x, expression_y, t_range, positive, negative)
    t.finish()
    return shape


def _read_environment(t: "_Table") -> Environment:
    from .environment import BUILTIN_CUBEMAPS, cubemap_source, load_cubemap

    value = t.string("cubemap", None)
    source = None
    if value is not None:
        source = cubemap_source(value, t.ctx.path.parent)
        if not isinstance(source, str) and not source.exists():
            t.fail("cubemap", f"a folder of six faces, a cross-layout image or a built-in ({', '.join(BUILTIN_CUBEMAPS)})",
                   f"{value} (not found at {source})")
        try:
            load_cubemap(source)
        except SceneError as exc:
            raise SceneError(f"{t.ctx.where(t._path('cubemap'))}: {t._path('cubemap')}: {exc}") from None
    env = Environment(source, t.boolean("background", True))
    t.finish()
    return env


def _read_compare(t: "_Table") -> tuple:
    from .tolerances import KEYS

    out = []
    for key, (kind, low) in KEYS.items():
        value = t.integer(key, None, low=low) if kind is int else t.number(key, None, low=low)
        if value is not None:
            out.append((key, value))
    t.finish()
    return tuple(out)


def _read_render(t: "_Table") -> RenderSettings:
    d = RenderSettings()
    r = RenderSettings(
        size=t.size("size", d.size),
        background=t.vec("background", 4, d.background),
        shading=t.choice("shading", SHADING_MODES, d.shading),
        cull=t.choice("cull", CULL_MODES, d.cull),
        perspective_correct=t.boolean("perspective_correct", d.perspective_correct),
        hidden_surface=t.choice("hidden_surface", ("zbuffer", "bsp"), d.hidden_surface),
        transparency=t.choice("transparency", ("sorted", "abuffer"), d.transparency),
    )
    t.finish()
    return r


def _read_camera(t: "_Table") -> Camera:
    d = Camera()
    c = Camera(
        eye=t.vec("eye", 3, d.eye),
        target=t.vec("target", 3, d.target),
        up=t.vec("up", 3, d.up),
        fov_y=t.number("fov_y", d.fov_y, low=0.0, high=180.0, open_interval=True),
        near=t.number("near", d.near, low=0.0, open_interval=True),
        far=t.number("far", d.far, low=0.0, open_interval=True),
        projection=t.choice("projection", PROJECTIONS, d.projection),
        ortho_height=t.number("ortho_height", d.ortho_height, low=0.0, open_interval=True),
    )
    if c.far <= c.near:
        t.fail("far", f"a value greater than near ({c.near})", c.far)
    if _same(c.eye, c.target):
        t.fail("target", "a point different from eye", c.target)
    t.finish()
    return c


def _read_lighting(t: "_Table") -> Lighting:
    d = Lighting()
    lt = Lighting(
        ambient=t.vec("ambient", 3, d.ambient),
        attenuation=t.choice("attenuation", ATTENUATION_MODES, d.attenuation),
        attenuation_coefficients=t.vec("attenuation_coefficients", 3, d.attenuation_coefficients),
        specular=t.choice("specular", SPECULAR_MODELS, d.specular),
    )
    t.finish()
    return lt


def _read_light(t: "_Table") -> Light:
    d = Light()
    kind = t.choice("type", LIGHT_TYPES, d.type)
    if kind == "point":
        position = t.vec("position", 3, d.position)
        direction = d.direction
        if "direction" in t.data:
            t.fail("direction", "no direction on a point light (it has a position)", t.data["direction"])
    else:
        direction = t.vec("direction", 3, d.direction)
        position = d.position
        if "position" in t.data:
            t.fail("position", "no position on a directional light (it has a direction)", t.data["position"])
        if _same(direction, (0, 0, 0)):
            t.fail("direction", "a non-zero vector", direction)
    light = Light(kind, position, direction, t.vec("color", 3, d.color))
    t.finish()
    return light


def _read_material(t: "_Table", shading: str, environment: "Environment") -> Material:
    d = Material()
    diffuse = t.vec("diffuse", 3, d.diffuse)
    m = Material(
        # k_a defaults to k_d so an unlit side keeps the object's colour
        ambient=t.vec("ambient", 3, diffuse),
        diffuse=diffuse,
        specular=t.vec("specular", 3, d.specular),
        shininess=t.number("shininess", d.shininess, low=0.0),
        texture=_texture(t, "texture"),
        texture_filter=t.choice("texture_filter", TEXTURE_FILTERS, d.texture_filter),
        texture_wrap=t.choice("texture_wrap", TEXTURE_WRAPS, d.texture_wrap),
        uv_scale=t.vec("uv_scale", 2, d.uv_scale, scalar_ok=True),
        specular_map=_texture(t, "specular_map"),
        bump_map=_texture(t, "bump_map"),
        bump_scale=t.number("bump_scale", d.bump_scale),
        opacity=t.number("opacity", d.opacity, low=0.0, high=1.0),
        reflectivity=t.number("reflectivity", d.reflectivity, low=0.0, high=1.0),
        environment=t.choice("environment", ("scene",), None),
        cubemap_size=t.integer("cubemap_size", d.cubemap_size, low=4, high=2048),
        solid_texture=t.choice("solid_texture", SOLID_TEXTURES, None),
        solid_scale=t.number("solid_scale", d.solid_scale, low=0.0, open_interval=True),
        volume=_volume(t),
    )
    if m.bump_map is not None and shading != "phong":
        t.fail("bump_map", 'shading = "phong" (a bump map perturbs the normal at every fragment)',
               f'shading "{shading}" (object or render shading)')
    if m.reflectivity > 0 and shading != "phong":
        t.fail("reflectivity", 'shading = "phong" (the mirror direction is taken at every fragment)',
               f'shading "{shading}" (object or render shading)')
    if m.reflectivity > 0 and m.environment is None and environment.cubemap is None:
        t.fail("reflectivity", 'something to reflect: [environment] cubemap = ... or environment = "scene"',
               f"reflectivity {m.reflectivity:g} with neither (key)")
    t.finish()
    return m


def _volume(t: "_Table"):
    from .environment import load_volume

    value = t.string("volume", None)
    if value is None:
        return None
    path = (t.ctx.path.parent / value).resolve()
    if path.suffix.lower() != ".npy":
        t.fail("volume", "a .npy file holding a (D, H, W) or (D, H, W, C) array", value)
    if not path.is_file():
        t.fail("volume", "an existing .npy file (relative to the scene file)", f"{value} (not found at {path})")
    try:
        load_volume(path)
    except SceneError as exc:
        raise SceneError(f"{t.ctx.where(t._path('volume'))}: {t._path('volume')}: {exc}") from None
    return path


def _texture(t: "_Table", key: str):
    """A texture key: a built-in name or an image file beside the scene, read now so errors name it."""
    from .textures import BUILTIN_TEXTURES, IMAGE_SUFFIXES, load_texture, texture_source

    value = t.string(key, None)
    if value is None:
        return None
    if value not in BUILTIN_TEXTURES and Path(value).suffix.lower() not in IMAGE_SUFFIXES:
        t.fail(key, f"a built-in texture ({', '.join(BUILTIN_TEXTURES)}) or an image file ({', '.join(IMAGE_SUFFIXES)})", value)
    source = texture_source(value, t.ctx.path.parent)
    if not isinstance(source, str) and not source.is_file():
        t.fail(key, "an existing image file (relative to the scene file)", f"{value} (not found at {source})")
    try:
        load_texture(source)
    except SceneError as exc:
        raise SceneError(f"{t.ctx.where(t._path(key))}: {t._path(key)}: {exc}") from None
    return source


def _read_object(t: "_Table", render: RenderSettings, environment: "Environment") -> SceneObject:
    from .meshes import PRIMITIVES, validate_params

    d = SceneObject()
    mesh = t.string("mesh", d.mesh)
    mesh_path = None
    params: tuple = ()
    if mesh in PRIMITIVES:
        raw = t.table("params")
        params = validate_params(mesh, raw)
        raw.finish()
    else:
        if Path(mesh).suffix.lower() not in MESH_FILE_SUFFIXES:
            t.fail("mesh", f"a built-in primitive ({', '.join(PRIMITIVES)}) or a mesh file "
                           f"({', '.join(MESH_FILE_SUFFIXES)})", mesh)
        mesh_path = (t.ctx.path.parent / mesh).resolve()
        if not mesh_path.is_file():
            t.fail("mesh", "an existing mesh file (relative to the scene file)", f"{mesh} (not found at {mesh_path})")
        if "params" in t.data:
            t.fail("params", "no params for a mesh file (params are for built-in primitives)", t.data["params"])
    scale = t.vec("scale", 3, d.scale, scalar_ok=True)
    if any(s == 0 for s in scale):
        t.fail("scale", "non-zero scale factors", scale)
    shading = t.choice("shading", SHADING_MODES, None)
    obj = SceneObject(
        mesh=mesh,
        params=params,
        mesh_path=mesh_path,
        translate=t.vec("translate", 3, d.translate),
        rotate=t.vec("rotate", 3, d.rotate),
        scale=scale,
        shading=shading,
        material=_read_material(t.table("material"), shading or render.shading, environment),
    )
    t.finish()
    return obj


def _same(a, b) -> bool:
    return all(float(x) == float(y) for x, y in zip(a, b))


# ---------------------------------------------------------------------------------------------
# A small checked reader over the parsed TOML tables


def _type_name(value) -> str:
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list):
        return "array"
    if isinstance(value, dict):
        return "table"
    return type(value).__name__


def _show(value) -> str:
    if isinstance(value, dict):
        return "a table"
    text = repr(value) if isinstance(value, str) else str(value)
    if isinstance(value, (list, tuple)):
        text = "[" + ", ".join(_show(v) for v in value) + "]"
    return text if len(text) <= 60 else text[:57] + "..."


@dataclass
class _Context:
    path: Path
    lines: dict[str, int]

    def where(self, key_path: str) -> str:
        probe = key_path
        while probe:
            if probe in self.lines:
                return f"{self.path}:{self.lines[probe]}"
            probe = probe.rpartition(".")[0]
        return str(self.path)


class _Table:
    """A TOML table being read: each ``take`` marks a key as known; ``finish`` rejects the rest."""

    def __init__(self, ctx: _Context, data, key_path: str):
        self.ctx = ctx
        self.key_path = key_path
        if not isinstance(data, dict):
            raise SceneError(f"{ctx.where(key_path)}: {key_path}: expected a table, got {_type_name(data)} {_show(data)}")
        self.data = data
        self.known: set[str] = set()

    def _path(self, key: str) -> str:
        return f"{self.key_path}.{key}" if self.key_path else key

    def fail(self, key: str, expected: str, got) -> None:
        where = self.ctx.where(self._path(key))
        got_text = got if isinstance(got, str) and "(" in got else f"{_type_name(got)} {_show(got)}"
        raise SceneError(f"{where}: {self._path(key)}: expected {expected}, got {got_text}")

    def _take(self, key: str):
        self.known.add(key)
        return self.data.get(key, _MISSING)

    def finish(self) -> None:
        unknown = [k for k in self.data if k not in self.known]
        if unknown:
            key = unknown[0]
            allowed = ", ".join(sorted(self.known)) or "no keys"
            where = self.ctx.where(self._path(key))
            raise SceneError(f"{where}: {self._path(key)}: unknown key (expected one of: {allowed})")

    # --- typed getters ---
    def number(self, key, default, low=None, high=None, open_interval=False):
        v = self._take(key)
        if v is _MISSING:
            return default
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v != v or v in (float("inf"), float("-inf")):
            self.fail(key, "a finite number", v)
        if low is not None and (v < low or (open_interval and v == low)):
            self.fail(key, f"a number {'>' if open_interval else '>='} {low}", v)
        if high is not None and (v > high or (open_interval and v == high)):
            self.fail(key, f"a number {'<' if open_interval else '<='} {high}", v)
        return float(v)

    def integer(self, key, default, low=None, high=None):
        v = self._take(key)
        if v is _MISSING:
            return default
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(key, "an integer", v)
        if (low is not None and v < low) or (high is not None and v > high):
            self.fail(key, f"an integer in [{low}, {high if high is not None else '...'}]", v)
        return int(v)

    def string(self, key, default):
        v = self._take(key)
        if v is _MISSING:
            return default
        if not isinstance(v, str):
            self.fail(key, "a string", v)
        return v

    def boolean(self, key, default):
        v = self._take(key)
        if v is _MISSING:
            return default
        if not isinstance(v, bool):
            self.fail(key, "true or false", v)
        return v

    def choice(self, key, choices, default):
        v = self._take(key)
        if v is _MISSING:
            return default
        if not isinstance(v, str) or v not in choices:
            self.fail(key, "one of " + " | ".join(f'"{c}"' for c in choices), v)
        return v

    def vec(self, key, n, default, scalar_ok=False):
        v = self._take(key)
        if v is _MISSING:
            return tuple(default)
        if scalar_ok and isinstance(v, (int, float)) and not isinstance(v, bool):
            v = [v] * n
        ok = isinstance(v, list) and len(v) == n and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and x == x and abs(x) != float("inf") for x in v
        )
        if not ok:
            self.fail(key, f"an array of {n} finite numbers" + (" (or one number)" if scalar_ok else ""), v)
        return tuple(float(x) for x in v)

    def size(self, key, default):
        v = self._take(key)
        if v is _MISSING:
            return tuple(default)
        ok = isinstance(v, list) and len(v) == 2 and all(isinstance(x, int) and not isinstance(x, bool) and x > 0 for x in v)
        if not ok:
            self.fail(key, "[width, height] as two positive integers", v)
        return (int(v[0]), int(v[1]))

    def int_array(self, key, default, inner=None):
        """An array of integers, or of integer arrays of length ``inner``."""
        v = self._take(key)
        if v is _MISSING:
            return default
        def is_int(x):
            return isinstance(x, int) and not isinstance(x, bool)
        if inner is None:
            ok = isinstance(v, list) and all(is_int(x) for x in v)
        else:
            ok = isinstance(v, list) and all(isinstance(r, list) and len(r) == inner and all(is_int(x) for x in r) for r in v)
        if not ok:
            self.fail(key, f"an array of {'integers' if inner is None else f'[{inner} integers]'}", v)
        return v

    def vec_array(self, key, n, default):
        """An array of length-``n`` number arrays, e.g. vertex positions."""
        v = self._take(key)
        if v is _MISSING:
            return default
        ok = isinstance(v, list) and all(
            isinstance(r, list) and len(r) == n and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in r)
            for r in v
        )
        if not ok:
            self.fail(key, f"an array of [{n} numbers]", v)
        return [[float(x) for x in r] for r in v]

    def table(self, key) -> "_Table":
        v = self._take(key)
        if v is _MISSING:
            v = {}
        if not isinstance(v, dict):
            self.fail(key, "a table", v)
        return _Table(self.ctx, v, self._path(key))

    def array_of_tables(self, key) -> list["_Table"]:
        v = self._take(key)
        if v is _MISSING:
            return []
        if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
            self.fail(key, f"an array of tables ([[{key}]])", v)
        return [_Table(self.ctx, x, f"{self._path(key)}[{i}]") for i, x in enumerate(v)]


_MISSING = object()


def _key_lines(text: str) -> dict[str, int]:
    """Best-effort map of key paths (``objects[1].material.shininess``) to 1-based line numbers."""
    lines: dict[str, int] = {}
    counts: dict[str, int] = {}
    current = ""

    def resolve(name: str) -> str:
        out = ""
        for part in (p.strip().strip('"') for p in name.split(".")):
            out = f"{out}.{part}" if out else part
            bare = re.sub(r"\[\d+\]", "", out)
            if bare in counts:
                out = f"{out}[{counts[bare]}]"
        return out

    for number, raw in enumerate(text.splitlines(), 1):
        s = raw.strip()
        if s.startswith("[["):
            name = s[2:s.find("]]")].strip()
            parent = resolve(name.rpartition(".")[0]) if "." in name else ""
            bare = re.sub(r"\[\d+\]", "", (parent + "." if parent else "") + name.rpartition(".")[2])
            counts[bare] = counts.get(bare, -1) + 1
            current = resolve(name)
            lines.setdefault(current, number)
        elif s.startswith("["):
            current = resolve(s[1:s.find("]")])
            lines.setdefault(current, number)
        elif "=" in s and not s.startswith("#"):
            key = s.split("=", 1)[0].strip().strip('"')
            lines.setdefault(f"{current}.{key}" if current else key, number)
    return lines
