"""Scene description: dataclasses and the TOML loader.

A scene file is TOML (stdlib ``tomllib``). Every key is a row of ``glpipe/keys.py``, which gives
the dataclass defaults below and what the loader checks. An unknown key, a wrong type, a wrong
length, an unknown choice, a key that does not apply to its shape's or light's type, or a value
past a limit is a :class:`SceneError` that names the file, the line where it can be found, the
key path (``objects[2].material.shininess``) and what was expected.
"""
from __future__ import annotations

import dataclasses
import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from . import keys
from .errors import SceneError
# the choices are declared with their keys; these names are still imported from here
from .keys import (  # noqa: F401
    ATTENUATION_MODES, CLIP_ALGORITHMS, CULL_MODES, FILL_RULES, LIGHT_TYPES, LINE_ALGORITHMS,
    PROJECTIONS, SHADING_MODES, SHAPE_TYPES, SOLID_TEXTURES, SPECULAR_MODELS, TEXTURE_FILTERS, TEXTURE_WRAPS)

MAX_SCENE_BYTES = 16 << 20
MESH_FILE_SUFFIXES = (".obj", ".ply", ".stl", ".gltf", ".glb", ".off")

# every default below is the key's row in glpipe/keys.py: one place for each
_d = keys.default


@dataclass(frozen=True)
class RenderSettings:
    size: tuple[int, int] = _d("render.size")
    background: tuple[float, float, float, float] = _d("render.background")
    shading: str = _d("render.shading")
    cull: str = _d("render.cull")
    # false: every varying is interpolated screen-space affine (GLSL noperspective)
    perspective_correct: bool = _d("render.perspective_correct")
    # "bsp": the painter's algorithm over a BSP tree, depth test off (glpipe/painter.py)
    hidden_surface: str = _d("render.hidden_surface")
    # "abuffer": transparent fragments resolved per pixel in depth order (CPU: an A-buffer, GPU:
    # depth peeling), instead of objects sorted back to front
    transparency: str = _d("render.transparency")


@dataclass(frozen=True)
class Camera:
    eye: tuple[float, float, float] = _d("camera.eye")
    target: tuple[float, float, float] = _d("camera.target")
    up: tuple[float, float, float] = _d("camera.up")
    fov_y: float = _d("camera.fov_y")
    near: float = _d("camera.near")
    far: float = _d("camera.far")
    projection: str = _d("camera.projection")
    ortho_height: float = _d("camera.ortho_height")
    # [fx, fy, cx, cy] in pixels of render.size (OpenCV's convention; glpipe.camera turns them
    # into a projection); None: fov_y
    intrinsics: tuple[float, float, float, float] | None = _d("camera.intrinsics")
    # (4, 4) camera-to-world as rows of 4 (the loader also sets eye, target and up from it); None: look-at
    pose: tuple[tuple[float, float, float, float], ...] | None = _d("camera.pose")


@dataclass(frozen=True)
class Lighting:
    ambient: tuple[float, float, float] = _d("lighting.ambient")
    attenuation: str = _d("lighting.attenuation")
    # kc, kl, kq of the "gl" mode: 1 / (kc + kl d + kq d^2)
    attenuation_coefficients: tuple[float, float, float] = _d("lighting.attenuation_coefficients")
    specular: str = _d("lighting.specular")


@dataclass(frozen=True)
class Light:
    type: str = _d("lights.type")
    position: tuple[float, float, float] = _d("lights.position")
    # direction the light travels, for directional lights (from the light towards the scene)
    direction: tuple[float, float, float] = _d("lights.direction")
    color: tuple[float, float, float] = _d("lights.color")


class _Surface:
    @property
    def transparent(self) -> bool:
        """Blended over what is behind (drawn after the opaque objects)."""
        return self.alpha_mode == "blend" or (self.alpha_mode == "auto" and self.opacity < 1.0)


# A material has one field per row of keys.section("objects.material"), named and defaulted as
# the row says: a new material key is a new row, nothing here. Textures are a built-in name or
# an absolute image path; the loader gives k_a = k_d when ambient is not set.
Material = dataclasses.make_dataclass(
    "Material", [(row.name, Any, field(default=row.default)) for row in keys.section("objects.material")],
    bases=(_Surface,), frozen=True)
Material.__module__ = __name__
Material.__doc__ = "[objects.material]: one field per key of glpipe/keys.py's objects.material rows."


@dataclass(frozen=True)
class Shape:
    """A 2D primitive drawn over the image in pixel coordinates (origin bottom-left, y up).

    points : ((x, y), ...) for lines, polylines (integer pixels) and polygons
    Keys that do not apply to ``type`` keep their defaults (the loader refuses them in a file).
    """

    type: str = _d("shapes.type")
    points: tuple = _d("shapes.points")
    algorithm: str = _d("shapes.algorithm")
    fill: str = _d("shapes.fill")
    center: tuple[int, int] = _d("shapes.center")
    radius: int = _d("shapes.radius")
    expression: str = _d("shapes.expression")
    view: tuple[float, float, float, float] = _d("shapes.view")
    color: tuple[float, float, float, float] = _d("shapes.color")
    # curves: "sign" (F changes sign between pixel centres) or "distance" (|F| / |grad F| < 1/2 pixel)
    method: str = _d("shapes.method")
    # parametric: x(t), y(t) over t_range
    expression_x: str = _d("shapes.expression_x")
    expression_y: str = _d("shapes.expression_y")
    t_range: tuple[float, float] = _d("shapes.t_range")
    # partition: the colours of F > 0 and F < 0 (F = 0 takes ``color``)
    positive_color: tuple[float, float, float, float] = _d("shapes.positive_color")
    negative_color: tuple[float, float, float, float] = _d("shapes.negative_color")


@dataclass(frozen=True)
class Clip:
    """[clip]: a window [xmin, ymin, xmax, ymax] in whole pixels that shapes are clipped to."""

    window: tuple[int, int, int, int] | None = _d("clip.window")
    algorithm: str = _d("clip.algorithm")  # for polygons; lines always use Cohen-Sutherland


@dataclass(frozen=True)
class Environment:
    """[environment]: a cube map (built-in name or absolute path) and whether it is the background."""

    cubemap: str | Path | None = _d("environment.cubemap")
    background: bool = _d("environment.background")


@dataclass(frozen=True)
class SceneObject:
    mesh: str = _d("objects.mesh")
    # built-in primitive parameters, or empty for a mesh file
    params: tuple[tuple[str, Any], ...] = _d("objects.params")
    # absolute path when ``mesh`` names a file (``mesh`` is then that path as a string)
    mesh_path: Path | None = None
    translate: tuple[float, float, float] = _d("objects.translate")
    rotate: tuple[float, float, float] = _d("objects.rotate")
    scale: tuple[float, float, float] = _d("objects.scale")
    shading: str | None = _d("objects.shading")
    material: Material = field(default_factory=Material)
    # a mesh given as Python data (Scene.from_dict): a glpipe Mesh, compared by identity
    mesh_object: Any = None
    winding: str = _d("objects.winding")

    @property
    def mesh_file_key(self) -> tuple | None:
        """load_mesh's arguments for a mesh file (what meshes.hand_over files it under), None
        for a primitive or a mesh given as data."""
        if self.mesh_object is not None or self.mesh_path is None:
            return None
        return (self.mesh, self.params, self.mesh_path, self.winding)

    def load_mesh(self):
        """The object's :class:`glpipe.meshes.Mesh`, cached across renders."""
        if self.mesh_object is not None:
            return self.mesh_object
        from .meshes import load_mesh

        return load_mesh(self.mesh, self.params, self.mesh_path, self.winding)


DEFAULT_LIGHTS = (Light(type="directional", direction=(-1.0, -1.0, -2.0)),)


@dataclass(frozen=True)
class Scene:
    render: RenderSettings = field(default_factory=RenderSettings)
    camera: Camera = field(default_factory=Camera)
    lighting: Lighting = field(default_factory=Lighting)
    lights: tuple[Light, ...] = DEFAULT_LIGHTS
    objects: tuple[SceneObject, ...] = ()
    # the file it was read from (messages name it); not part of what the scene is: every file a
    # scene names is held as an absolute path, so two scenes that render the same are equal
    path: Path | None = field(default=None, compare=False)
    # [compare] overrides of glpipe.tolerances.DEFAULT, as (key, value) pairs
    compare: tuple[tuple[str, Any], ...] = ()
    environment: Environment = field(default_factory=Environment)
    shapes: tuple[Shape, ...] = ()
    clip: Clip = field(default_factory=Clip)

    @property
    def size(self) -> tuple[int, int]:
        return self.render.size

    def with_size(self, size: tuple[int, int]) -> "Scene":
        """A copy rendered at ``size = (width, height)``; camera intrinsics scale with it."""
        size = tuple(size)
        camera = self.camera
        if camera.intrinsics is not None and size != self.render.size:
            from .camera import scale_intrinsics

            camera = dataclasses.replace(camera, intrinsics=scale_intrinsics(camera.intrinsics, self.render.size, size))
        return dataclasses.replace(self, render=dataclasses.replace(self.render, size=size), camera=camera)

    def shading_of(self, obj: SceneObject) -> str:
        return obj.shading or self.render.shading

    @classmethod
    def from_dict(cls, data: dict[str, Any], base: "str | os.PathLike" = ".") -> "Scene":
        """A scene from Python data shaped as the TOML file (tables as dicts, arrays as lists,
        tuples or numpy arrays), validated by the same declaration with the same messages
        (a SceneError naming the key path). Relative files resolve against the folder ``base``;
        ``objects[k].mesh`` may also be a trimesh.Trimesh or Scene, or a dict of arrays."""
        return scene_from_dict(data, base)

    def to_dict(self) -> dict[str, Any]:
        """The scene as TOML-shaped data (what :meth:`from_dict` takes): every key whose value
        is not its default, files as absolute paths. A mesh given as data stays the Mesh
        object, which :meth:`to_toml` cannot write."""
        return scene_to_dict(self)

    def to_toml(self) -> str:
        """The scene as a scene file's text: ``Scene.from_dict(tomllib.loads(s.to_toml()))``
        equals ``s`` (files are absolute paths, so the text loads from any folder).

        A mesh given as data (a trimesh or arrays) has no file to name: a SceneError naming the
        object, whose remedy is to export the mesh (``mesh.export("part.ply")``) and name the file.
        """
        return toml_text(self.to_dict())

    def with_keys(self, changes: dict[str, Any]) -> "Scene":
        """A copy with some keys changed, checked as the loader checks a file (a SceneError
        naming the key). ``changes`` maps key paths to values, e.g. ``{"camera.fov_y": 30,
        "render.shading": "flat", "objects[0].material.diffuse": [1, 0, 0]}``; a value of None
        removes the key (its default then applies). Relative files resolve against the scene's
        folder. Meshes given as data are kept as they are."""
        data = self.to_dict()
        for key_path, value in changes.items():
            _set_key(data, key_path, value)
        base = self.path.parent if self.path is not None else Path(".")
        return dataclasses.replace(scene_from_dict(data, base), path=self.path)


# ---------------------------------------------------------------------------------------------
# Writing: a Scene as TOML-shaped data and as TOML text


def _differs(value, default) -> bool:
    if isinstance(value, (tuple, list)) and isinstance(default, (tuple, list)):
        return len(value) != len(default) or any(_differs(a, b) for a, b in zip(value, default))
    return value != default


def _plain_value(value):
    """tuples as lists, paths as strings: what tomllib would give back."""
    if isinstance(value, (tuple, list)):
        return [_plain_value(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


def _rows_of(obj, section: str, skip=(), kind: str | None = None) -> dict:
    """The non-default values of the dataclass ``obj`` for the rows of ``section``."""
    out = {}
    for r in keys.section(section):
        if r.type in ("table", "tables") or r.name in skip or (kind is not None and not r.applies_to(kind)):
            continue
        value = getattr(obj, r.name)
        if value is not None and _differs(value, r.default):
            out[r.name] = _plain_value(value)
    return out


def scene_to_dict(scene: Scene) -> dict:
    """See :meth:`Scene.to_dict`."""
    data: dict = {}
    if scene.lights != DEFAULT_LIGHTS:
        data["lights"] = [{"type": light.type, **_rows_of(light, "lights", skip=("type",), kind=light.type)}
                          for light in scene.lights]
    camera = scene.camera
    derived = (("eye", "target", "up") if camera.pose is not None else ()) + (("fov_y",) if camera.intrinsics else ())
    for name, value in (("render", _rows_of(scene.render, "render")), ("camera", _rows_of(camera, "camera", derived)),
                        ("lighting", _rows_of(scene.lighting, "lighting")),
                        ("environment", _rows_of(scene.environment, "environment")),
                        ("clip", _rows_of(scene.clip, "clip")), ("compare", dict(scene.compare))):
        if value:
            data[name] = value
    objects = []
    for obj in scene.objects:
        table: dict = {}
        if obj.mesh_object is not None:
            table["mesh"] = obj.mesh_object
        elif obj.mesh_path is not None:
            table["mesh"] = str(obj.mesh_path)
        else:
            table["mesh"] = obj.mesh
            params = {k: _plain_value(v) for k, v in obj.params if v is not None}
            if params:
                table["params"] = params
        table.update(_rows_of(obj, "objects", skip=("mesh",)))
        material = _rows_of(obj.material, "objects.material", skip=("ambient",))
        if _differs(obj.material.ambient, obj.material.diffuse):  # absent, k_a is k_d
            material["ambient"] = _plain_value(obj.material.ambient)
        from_file = obj.mesh_object is not None or obj.mesh_path is not None
        file_material = getattr(obj.load_mesh(), "file_material", None) if from_file else None
        if file_material is not None:
            # what the mesh file's own material fills in, it fills in again on reload
            for key, value in file_material_values(file_material).items():
                mine = getattr(obj.material, key)
                same = mine == value if hasattr(value, "levels") else not _differs(mine, value)
                if same:
                    material.pop(key, None)
        if material:
            table["material"] = material
        objects.append(table)
    if objects:
        data["objects"] = objects
    if scene.shapes:
        data["shapes"] = [{"type": shape.type, **_rows_of(shape, "shapes", skip=("type",), kind=shape.type)}
                          for shape in scene.shapes]
    return data


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.fullmatch(key) else _toml_string(key)


def _toml_string(text: str) -> str:
    import json

    # JSON's escapes are TOML's; DEL is a control character TOML wants escaped too
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_value(value, where: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value) if isinstance(value, float) else str(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v, f"{where}[{k}]") for k, v in enumerate(value)) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(v, f'{where}.{k}')}" for k, v in value.items()) + "}"
    if where.endswith(".mesh"):
        raise SceneError(f"{where}: a mesh given as data ({type(value).__name__}) has no file for a scene file to "
                         "name: export it (e.g. trimesh's mesh.export('part.ply')) and give the file's path")
    raise SceneError(f"{where}: cannot write a {type(value).__name__} as TOML")


def toml_text(data: dict) -> str:
    """TOML text of scene-shaped ``data``: top-level values, then each table and array of tables."""
    lines: list[str] = []

    def table(prefix: str, values: dict, header: str | None) -> None:
        if header is not None:
            lines.extend(["", header])
        nested = []
        for key, value in values.items():
            where = f"{prefix}.{key}" if prefix else key
            if isinstance(value, dict) or (isinstance(value, list) and value and all(isinstance(v, dict) for v in value)):
                nested.append((key, value))
            else:
                lines.append(f"{_toml_key(key)} = {_toml_value(value, where)}")
        for key, value in nested:
            name = f"{prefix}.{key}" if prefix else key
            # a header names the table's path without indices: [objects.material] is the last object's
            header = ".".join(_toml_key(part) for part in re.sub(r"\[\d+\]", "", name).split("."))
            if isinstance(value, dict):
                table(name, value, f"[{header}]")
            else:
                for k, item in enumerate(value):
                    table(f"{name}[{k}]", item, f"[[{header}]]")

    table("", data, None)
    return "\n".join(lines).lstrip("\n") + "\n"


def _set_key(data: dict, key_path: str, value) -> None:
    """Set (or, for None, remove) ``key_path`` such as ``objects[0].material.diffuse`` in ``data``."""
    parts = re.findall(r"([^.\[\]]+)((?:\[\d+\])*)", key_path)
    if not parts or ".".join(name + index for name, index in parts) != key_path:
        raise SceneError(f"<with_keys>: {key_path!r}: expected a key path such as camera.fov_y or objects[0].material.diffuse")
    node = data
    for k, (name, index) in enumerate(parts):
        last = k == len(parts) - 1
        indices = [int(i) for i in re.findall(r"\d+", index)]
        if last and not indices:
            if value is None:
                node.pop(name, None)
            else:
                node[name] = value
            return
        node = node.setdefault(name, [] if indices else {})
        for n, i in enumerate(indices):
            if not isinstance(node, list) or i >= len(node):
                raise SceneError(f"<with_keys>: {key_path}: the scene has no {name}{index} (it has "
                                 f"{len(node) if isinstance(node, list) else 0})")
            if last and n == len(indices) - 1:
                node[i] = value
                return
            node = node[i]
        if not isinstance(node, dict):
            raise SceneError(f"<with_keys>: {key_path}: {name}{index} is not a table")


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


def load_scene(path: "str | os.PathLike") -> Scene:
    """Read a scene file; raises :class:`SceneError` on anything unreadable or unknown."""
    from .outputs import read_input

    path = resolve_scene_path(path)
    # a regular file of at most 16 MiB: /dev/zero or a FIFO would read forever
    data = read_input(path, "scene file", MAX_SCENE_BYTES, SceneError)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise SceneError(f"{path}:{line}: byte 0x{data[exc.start]:02x} is not UTF-8: expected the scene saved as UTF-8 text") from None
    return parse_scene(text, path)


def parse_scene(text: str, path: Path | str = "<scene>") -> Scene:
    """Parse scene TOML ``text``; relative files resolve against ``path``'s folder."""
    path = Path(path)
    deep = _toml_too_deep(text)
    if deep is not None:
        raise SceneError(f"{path}:{deep}: invalid TOML: arrays and inline tables nested more than "
                         f"{keys.MAX_TOML_DEPTH} deep")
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
    except RecursionError:
        # the pre-scan above should have caught it; tomllib recurses once per nesting level
        raise SceneError(f"{path}: invalid TOML: nested more than {keys.MAX_TOML_DEPTH} deep") from None
    return _scene_from_data(data, _Context(path, _key_lines(text)), "lights" in data)


def scene_from_dict(data: dict[str, Any], base: "str | os.PathLike" = ".") -> Scene:
    """See :meth:`Scene.from_dict`."""
    if not isinstance(data, dict):
        raise SceneError(f"<dict>: expected the scene as a dict of tables, got {type(data).__name__}")
    where = Path(base) / "<dict>"
    return _scene_from_data(_plain(data, "", {}), _Context(where, {}), "lights" in data)


def _plain(value, path: str, meshes: dict):
    """Python data as tomllib gives it: tuples and numpy arrays as lists, numpy scalars as
    Python numbers; a mesh object (objects[k].mesh) is kept aside in ``meshes``."""
    if isinstance(value, dict):
        out = {}
        for key, v in value.items():
            if not isinstance(key, str):
                raise SceneError(f"<dict>: {path or 'scene'}: expected string keys, got {key!r}")
            sub = f"{path}.{key}" if path else key
            if key == "mesh" and not isinstance(v, str):
                out[key] = _MeshValue(v)
            else:
                out[key] = _plain(v, sub, meshes)
        return out
    if type(value).__module__ == "numpy" and hasattr(value, "tolist"):
        value = value.tolist()  # an array becomes lists, a numpy scalar a Python number
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{path}[{k}]", meshes) for k, v in enumerate(value)]
    if isinstance(value, Path):
        return str(value)
    return value


class _MeshValue:
    """A mesh given as a Python object in Scene.from_dict, carried through the loader."""

    def __init__(self, value):
        self.value = value


def _scene_from_data(data: dict, ctx, lights_given: bool) -> Scene:
    path = ctx.path
    root = _Table(ctx, data, "")
    render = _read_render(root.table("render"))
    environment = _read_environment(root.table("environment"))
    camera = _read_camera(root.table("camera"), render)
    lighting = _read_lighting(root.table("lighting"))
    light_tables = root.array_of_tables("lights")
    limit = keys.row("lights").count_limit
    if len(light_tables) > limit:
        where = ctx.where(f"lights[{limit}]")
        where = where if where != str(path) else ctx.where("lights")
        raise SceneError(f"{where}: lights: expected at most {limit} lights (glpipe.constants.MAX_LIGHTS), "
                         f"got {len(light_tables)}")
    # no [[lights]] at all gets one default light; an explicit `lights = []` means none
    lights = tuple(_read_light(t) for t in light_tables) if lights_given else DEFAULT_LIGHTS
    objects = tuple(_read_object(t, render, environment) for t in root.array_of_tables("objects"))
    if render.hidden_surface == "bsp":
        from .painter import MAX_TRIANGLES

        total = sum(len(obj.load_mesh().faces) for obj in objects)
        if total > MAX_TRIANGLES:
            raise SceneError(f"{ctx.where('render.hidden_surface')}: render.hidden_surface: expected at most "
                             f"{MAX_TRIANGLES} triangles in all for \"bsp\" (the tree is built in Python), got {total}")
    compare = _read_compare(root.table("compare"))
    shapes = tuple(_read_shape(t, render) for t in root.array_of_tables("shapes"))
    clip = _read_clip(root.table("clip"))
    root.finish()
    return Scene(render, camera, lighting, lights, objects, path, compare, environment, shapes, clip)


# one token of TOML that can hold brackets without nesting anything: strings and comments
_TOML_TOKENS = re.compile(r'"""(?:\\.|[^\\])*?"""|\'\'\'.*?\'\'\'|"(?:\\.|[^"\\\n])*"|\'[^\'\n]*\'|#[^\n]*|[\[\]{}\n]',
                          re.S)


def _toml_too_deep(text: str) -> int | None:
    """The line where arrays and inline tables nest past MAX_TOML_DEPTH, or None. tomllib recurses
    once per level, so a deep enough file would end in a RecursionError."""
    depth, line = 0, 1
    for m in _TOML_TOKENS.finditer(text):
        token = m.group()
        if token in "[{":
            depth += 1
            if depth > keys.MAX_TOML_DEPTH:
                return line
        elif token in "]}":
            depth -= 1
        else:
            line += token.count("\n")
    return None


def _read_clip(t: "_Table") -> Clip:
    window = t.read("window")
    if window is not None:
        if any(v != int(v) for v in window) or window[2] <= window[0] or window[3] <= window[1]:
            t.fail("window", "[xmin, ymin, xmax, ymax] in whole pixels with xmax > xmin and ymax > ymin", list(window))
        window = tuple(int(v) for v in window)
    clip = Clip(window, t.read("algorithm"))
    t.finish()
    return clip


def _read_shape(t: "_Table", render: RenderSettings) -> Shape:
    from .triangulate import is_simple, signed_area
    from .expressions import ExpressionError, parse

    kind = t.read("type", None)  # required: no default
    if kind is None:
        t.fail("type", "a shape type: " + " | ".join(f'"{k}"' for k in SHAPE_TYPES), "nothing (the key is required)")
    t.refuse_inapplicable(kind, f"{kind} shape")
    # keys that do not apply keep the dataclass defaults
    values = {r.name: t.read(r.name) for r in keys.section("shapes") if r.name != "type" and r.applies_to(kind)}
    if "points" in values:
        values["points"] = points = tuple(tuple(p) for p in values["points"])
        if kind in ("line", "polyline") and any(v != int(v) for p in points for v in p):
            t.fail("points", "whole pixel coordinates for this algorithm", list(map(list, points)))
        low, high = {"line": (2, 2), "polyline": (2, keys.MAX_POLYLINE_POINTS),
                     "polygon": (3, keys.MAX_POLYGON_POINTS)}[kind]
        if kind == "line" and len(points) != 2:
            t.fail("points", "exactly 2 points [[x1, y1], [x2, y2]]", f"{len(points)} points (count)")
        if len(points) < low:
            t.fail("points", f"at least {low} points", f"{len(points)} points (count)")
        if len(points) > high:
            t.fail("points", f"at most {high} points for a {kind}", f"{len(points)} points (count)")
        if kind == "polygon" and abs(signed_area(points)) == 0 and is_simple(points):
            t.fail("points", "a polygon with an area (not all its points on one line)", "a flat polygon (points)")
        if kind in ("line", "polyline"):
            steps = sum(max(abs(b[0] - a[0]), abs(b[1] - a[1])) for a, b in zip(points[:-1], points[1:]))
            if steps > keys.MAX_LINE_PIXELS:
                t.fail("points", f"segments of at most {keys.MAX_LINE_PIXELS:,} pixel steps in all",
                       f"{int(steps):,} steps (the sum of max(|dx|, |dy|))")
    if kind == "circle":
        center = values["center"]
        if any(v != int(v) for v in center):
            t.fail("center", "whole pixel coordinates for this algorithm", [list(center)])
        values["center"] = tuple(int(v) for v in center)
    parsed = {}
    for key, names in {"curve": [("expression", ("x", "y"))], "partition": [("expression", ("x", "y"))],
                       "explicit": [("expression", ("x",))],
                       "parametric": [("expression_x", ("t",)), ("expression_y", ("t",))]}.get(kind, []):
        try:
            parsed[key] = parse(values[key], allowed=names)
        except ExpressionError as exc:
            raise SceneError(f"{t.ctx.where(t._path(key))}: {t._path(key)}: {exc}") from None
    if "view" in values:
        view = values["view"]
        if view[2] <= view[0] or view[3] <= view[1]:
            t.fail("view", "[xmin, ymin, xmax, ymax] with xmax > xmin and ymax > ymin", list(view))
    if kind == "parametric":
        t_range = values["t_range"]
        if t_range[1] <= t_range[0]:
            t.fail("t_range", "[t0, t1] with t1 > t0", list(t_range))
        count = _parametric_sample_count(parsed["expression_x"], parsed["expression_y"], t_range, values["view"],
                                         render.size, keys.MAX_CURVE_SAMPLES)
        if count > keys.MAX_CURVE_SAMPLES:
            t.fail("t_range", f"a range the curve covers in at most {keys.MAX_CURVE_SAMPLES:,} samples at "
                              f"render.size {list(render.size)} (no two samples more than half a pixel apart)",
                   f"{list(t_range)} (more than {keys.MAX_CURVE_SAMPLES:,} samples)")
    shape = Shape(type=kind, **values)
    t.finish()
    return shape


def _parametric_sample_count(x, y, t_range, view, size, budget: int) -> int:
    """How many samples ``glpipe.shapes.parametric_points`` takes, or a number above ``budget``
    as soon as it would pass it. The same halving steps, counted instead of kept, so that a huge
    ``t_range`` is refused at load in milliseconds rather than filling memory at render (a test
    checks the counts agree)."""
    import numpy as np

    from .shapes import to_pixels

    t = np.linspace(t_range[0], t_range[1], 65)
    for _ in range(24):
        px, py = to_pixels(x.evaluate(t=t), y.evaluate(t=t), view, size)
        gaps = np.hypot(np.diff(px), np.diff(py))
        split = ~(gaps <= 0.5) & np.isfinite(gaps)
        if not split.any():
            break
        if len(t) + int(split.sum()) > budget:
            return len(t) + int(split.sum())
        t = np.sort(np.concatenate([t, 0.5 * (t[:-1][split] + t[1:][split])]))
    return len(t)


def _read_environment(t: "_Table") -> Environment:
    from .environment import BUILTIN_CUBEMAPS, cubemap_source, load_cubemap

    value = t.read("cubemap")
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
    env = Environment(source, t.read("background"))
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
    r = RenderSettings(**t.read_all())
    t.finish()
    return r


def _read_camera(t: "_Table", render: RenderSettings) -> Camera:
    c = Camera(**t.read_all())
    if c.intrinsics is not None:
        if "fov_y" in t.data:
            t.fail("fov_y", "no fov_y with intrinsics (fy and the image height give the field of view)", t.data["fov_y"])
        if c.projection != "perspective":
            t.fail("intrinsics", 'projection = "perspective" (intrinsics describe a pinhole camera)',
                   f'projection "{c.projection}" (key)')
        if not (c.intrinsics[0] > 0 and c.intrinsics[1] > 0):
            t.fail("intrinsics", "[fx, fy, cx, cy] with fx > 0 and fy > 0 (pixels)", list(c.intrinsics))
        # the same bound as fov_y's: the focal length at most 1.1e4 image heights
        from .camera import fov_y_of_intrinsics

        if fov_y_of_intrinsics(c.intrinsics, render.size[1]) < keys.MIN_FOV_Y:
            t.fail("intrinsics", f"fy at most {render.size[1] / 2 / math.tan(math.radians(keys.MIN_FOV_Y) / 2):.4g} "
                                 f"pixels at height {render.size[1]} (the field of view of camera.fov_y's limit, "
                                 f"{keys.MIN_FOV_Y:g} degrees)", list(c.intrinsics))
    if c.pose is not None:
        for key in ("eye", "target", "up"):
            if key in t.data:
                t.fail(key, f"no {key} with pose (the pose places and turns the camera)", t.data[key])
        pose = tuple(tuple(row) for row in c.pose)
        if not _rigid(pose):
            t.fail("pose", "a camera-to-world matrix: a rotation (orthonormal columns, determinant +1) and a "
                           "translation, last row [0, 0, 0, 1]", t.data["pose"])
        position = tuple(row[3] for row in pose[:3])
        # the look-at the pose is: the eye, one unit down its -z, its +y up (what sorting and BSP use)
        c = dataclasses.replace(c, pose=pose, eye=position, up=tuple(row[1] for row in pose[:3]),
                                target=tuple(p - row[2] for p, row in zip(position, pose[:3])))
    if c.far <= c.near:
        t.fail("far", f"a value greater than near ({c.near})", c.far)
    if _same(c.eye, c.target):
        t.fail("target", "a point different from eye", t.data.get("target", list(c.target)))
    view = tuple(b - a for a, b in zip(c.eye, c.target))
    if _same(c.up, (0, 0, 0)):
        t.fail("up", "a non-zero vector", t.data["up"])
    # sin of the angle between up and the view direction: look-at divides by it
    cross = (view[1] * c.up[2] - view[2] * c.up[1], view[2] * c.up[0] - view[0] * c.up[2],
             view[0] * c.up[1] - view[1] * c.up[0])
    if _norm(cross) <= 1e-6 * _norm(view) * _norm(c.up):
        t.fail("up", f"a vector not parallel to the view direction target - eye = {_show(list(view))}",
               t.data.get("up", list(c.up)))
    t.finish()
    return c


def _norm(v) -> float:
    return sum(x * x for x in v) ** 0.5


def _rigid(pose, tolerance: float = 1e-5) -> bool:
    """Whether rows ``pose`` (4 x 4) are a rotation and a translation (float32-rounded ones too)."""
    if any(abs(a - b) > 1e-9 for a, b in zip(pose[3], (0.0, 0.0, 0.0, 1.0))):
        return False
    columns = [[pose[r][c] for r in range(3)] for c in range(3)]
    for i in range(3):
        for j in range(3):
            if abs(sum(a * b for a, b in zip(columns[i], columns[j])) - (i == j)) > tolerance:
                return False
    x, y, z = columns
    cross = (x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0])
    return sum(a * b for a, b in zip(cross, z)) > 0


def _read_lighting(t: "_Table") -> Lighting:
    lt = Lighting(**t.read_all())
    # 1 / (kc + kl d + kq d^2) with kl, kq >= 0 (the row's range) is finite everywhere when kc is
    # positive; kc = 0 divides by zero at the light itself and gave NaN (GPU black, CPU white)
    if lt.attenuation_coefficients[0] < keys.MIN_ATTENUATION_KC:
        t.fail("attenuation_coefficients", f"kc, kl, kq with kc >= {keys.MIN_ATTENUATION_KC:g} and kl, kq >= 0 "
                                           "(kc + kl d + kq d^2 positive at every distance d >= 0)",
               list(lt.attenuation_coefficients))
    t.finish()
    return lt


def _read_light(t: "_Table") -> Light:
    kind = t.read("type")
    t.refuse_inapplicable(kind, f"{kind} light")
    light = Light(**t.read_all(kind))
    if kind == "directional" and _same(light.direction, (0, 0, 0)):
        t.fail("direction", "a non-zero vector", t.data["direction"])
    t.finish()
    return light


def _read_material(t: "_Table", shading: str, environment: "Environment") -> Material:
    values = t.read_all(skip=("ambient", "texture", "specular_map", "bump_map", "volume"))
    # k_a defaults to k_d so an unlit side keeps the object's colour
    values["ambient"] = t.read("ambient", values["diffuse"])
    for key in ("texture", "specular_map", "bump_map"):
        values[key] = _texture(t, key)
    values["volume"] = _volume(t)
    m = Material(**values)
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

    value = t.read("volume")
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

    value = t.read(key)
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
    from .meshes import PRIMITIVES, mesh_from_object, validate_params

    mesh_object = None
    winding = t.read("winding")
    if isinstance(t.data.get("mesh"), _MeshValue):  # Scene.from_dict: a mesh as Python data
        t.known.add("mesh")
        mesh_object = mesh_from_object(t.data["mesh"].value, f"{t.ctx.where(t._path('mesh'))}: {t._path('mesh')}",
                                       winding)
        mesh = "<object>"
    else:
        mesh = t.read("mesh")
    mesh_path = None
    params: tuple = ()
    if mesh_object is not None:
        if "params" in t.data:
            t.fail("params", "no params for a mesh given as data (params are for built-in primitives)", t.data["params"])
    elif mesh in PRIMITIVES:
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
    scale = t.read("scale")
    if any(s == 0 for s in scale):
        t.fail("scale", "non-zero scale factors", scale)
    shading = t.read("shading")
    material_table = t.table("material")
    material = _read_material(material_table, shading or render.shading, environment)
    if mesh_object is not None or mesh_path is not None:
        from .meshes import load_mesh

        mesh_data = mesh_object if mesh_object is not None else load_mesh(mesh, params, mesh_path, winding)
        material = with_file_material(material, mesh_data.file_material, set(material_table.data))
    if render.hidden_surface == "bsp":
        # refused here, where the line is known, rather than when the painter meets it
        for key, bad in (("opacity", material.transparent), ("bump_map", material.bump_map is not None)):
            if bad:
                material_table.fail(key, 'no transparency and no bump map with render.hidden_surface = "bsp" (the '
                                         "painter's algorithm draws opaque objects; these need the z-buffer mode)",
                                    material_table.data[key])
    obj = SceneObject(
        mesh=str(mesh_path) if mesh_path is not None else mesh,  # a file by its absolute path, as textures are
        params=params,
        mesh_path=mesh_path,
        translate=t.read("translate"),
        rotate=t.read("rotate"),
        scale=scale,
        shading=shading,
        material=material,
        mesh_object=mesh_object,
        winding=winding,
    )
    t.finish()
    return obj


def with_file_material(material: Material, file_material, given: set) -> Material:
    """The material a mesh file's own (glpipe.meshes.FileMaterial) fills in: its colour is k_d
    (and k_a, which follows k_d) and its alpha the opacity, its texture the texture, its alpha
    mode and cutoff those keys, each only where the scene's [objects.material] does not give the
    key: a material key overrides what the file says. An alphaMode of OPAQUE keeps opacity 1."""
    if file_material is None:
        return material
    changes = file_material_values(file_material, given)
    return dataclasses.replace(material, **changes) if changes else material


def file_material_values(file_material, given: set = frozenset()) -> dict:
    """Material key -> the value a mesh file's own material gives it, for the keys not in ``given``."""
    changes = {}
    f = file_material
    if f.color is not None and "diffuse" not in given:
        changes["diffuse"] = tuple(f.color[:3])
        if "ambient" not in given:
            changes["ambient"] = tuple(f.color[:3])
    if f.color is not None and "opacity" not in given and f.alpha_mode != "opaque":
        changes["opacity"] = float(f.color[3])
    if f.texture is not None and "texture" not in given:
        changes["texture"] = f.texture
    if f.alpha_mode is not None and "alpha_mode" not in given:
        changes["alpha_mode"] = f.alpha_mode
    if f.alpha_cutoff is not None and "alpha_cutoff" not in given:
        changes["alpha_cutoff"] = float(f.alpha_cutoff)
    return changes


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


_ROW_DEFAULT = object()


class _Table:
    """A TOML table being read: each ``take`` marks a key as known; ``finish`` rejects the rest."""

    def __init__(self, ctx: _Context, data, key_path: str):
        self.ctx = ctx
        self.key_path = key_path
        # the rows of glpipe.keys this table reads: its path without array indices
        self.section = re.sub(r"\[\d+\]", "", key_path)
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

    # --- reading by the key table (glpipe/keys.py) ---
    def read(self, key, default=_ROW_DEFAULT):
        """The value of ``key`` checked against its row: type, range, choices; the row's default
        (or ``default``, when given) if absent."""
        r = keys.row(self._path(key))
        d = r.default if default is _ROW_DEFAULT else default
        kind = r.type
        if kind == "float":
            return self.number(key, d, low=r.low, high=r.upper, open_interval=r.open)
        if kind == "int":
            return self.integer(key, d, low=r.low, high=r.upper)
        if kind == "bool":
            return self.boolean(key, d)
        if kind == "choice":
            return self.choice(key, r.choices, d)
        if kind in ("string", "expression", "file", "texture", "mesh"):
            return self.string(key, d)
        if kind in ("vec2", "vec3", "vec4", "window"):
            n = 4 if kind == "window" else int(kind[3])
            if d is None:
                return None if self._take(key) is _MISSING else self.vec(key, n, (), scalar_ok=r.scalar_ok,
                                                                          low=r.low, high=r.upper)
            return self.vec(key, n, d, scalar_ok=r.scalar_ok, low=r.low, high=r.upper)
        if kind == "size":
            return self.size(key, d, high=r.upper)
        if kind == "points":
            return self.vec_array(key, 2, d, low=r.low, high=r.upper, max_count=r.count_limit)
        if kind == "matrix4":
            v = self.data.get(key)
            if key in self.data and not (isinstance(v, list) and len(v) == 4):
                self.fail(key, "4 rows of 4 finite numbers", v)
            rows = self.vec_array(key, 4, d)
            return None if rows is None else tuple(tuple(row) for row in rows)
        raise TypeError(f"{r.path}: a {kind} row is read with table() or array_of_tables()")

    def read_all(self, kind: str | None = None, skip=()) -> dict:
        """Every value row of this table (tables and arrays of tables left out) that applies to
        ``kind``, by name: keyword arguments for the table's dataclass."""
        return {r.name: self.read(r.name) for r in keys.section(self.section)
                if r.type not in ("table", "tables") and r.name not in skip and r.name != "type"
                and (kind is None or r.applies_to(kind))} | ({"type": kind} if kind is not None else {})

    def refuse_inapplicable(self, kind: str, noun: str) -> None:
        """A key this table gives whose row does not apply to ``kind`` (``noun``: "line shape")."""
        for key in self.data:
            r = keys.KEYS.get(f"{self.section}.{key}")
            if r is not None and not r.applies_to(kind):
                article = "an" if noun[0] in "aeiou" else "a"
                self.known.add(key)
                self.fail(key, f"no {key} on {article} {noun} (it applies to: {', '.join(r.applies)})", self.data[key])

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

    def vec(self, key, n, default, scalar_ok=False, low=None, high=None):
        v = self._take(key)
        if v is _MISSING:
            return tuple(default)
        if scalar_ok and isinstance(v, (int, float)) and not isinstance(v, bool):
            v = [v] * n
        ok = isinstance(v, list) and len(v) == n and all(_finite(x) for x in v)
        if not ok:
            self.fail(key, f"an array of {n} finite numbers" + (" (or one number)" if scalar_ok else ""), v)
        if not _within(v, low, high):
            self.fail(key, f"an array of {n} numbers {_range_text(low, high)}", v)
        return tuple(float(x) for x in v)

    def size(self, key, default, high=None):
        v = self._take(key)
        if v is _MISSING:
            return tuple(default)
        ok = isinstance(v, list) and len(v) == 2 and all(isinstance(x, int) and not isinstance(x, bool) and x > 0 for x in v)
        if not ok or (high is not None and max(v) > high):
            limit = f", at most {high} each" if high is not None else ""
            self.fail(key, f"[width, height] as two positive integers{limit}", v)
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

    def vec_array(self, key, n, default, low=None, high=None, max_count=None):
        """An array of length-``n`` arrays of finite numbers, e.g. vertex positions: at most
        ``max_count`` of them, every number in [low, high]."""
        v = self._take(key)
        if v is _MISSING:
            return default
        if isinstance(v, list) and max_count is not None and len(v) > max_count:
            self.fail(key, f"at most {max_count} points", f"{len(v)} points (count)")
        ok = isinstance(v, list) and all(isinstance(r, list) and len(r) == n and all(_finite(x) for x in r) for r in v)
        if not ok:
            bad = next((r for r in v if not (isinstance(r, list) and len(r) == n and all(_finite(x) for x in r))), v) \
                if isinstance(v, list) else v
            self.fail(key, f"an array of [{n} finite numbers]", bad)
        bad = next((r for r in v if not _within(r, low, high)), None)
        if bad is not None:
            self.fail(key, f"coordinates {_range_text(low, high)}", bad)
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


def _range_text(low, high) -> str:
    """"in [0, 1]", "each >= 0" or "each <= 1" for the bounds a key's numbers must keep."""
    if low is not None and high is not None:
        return f"in [{low:g}, {high:g}]"
    return f"each >= {low:g}" if low is not None else f"each <= {high:g}"


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and x == x and abs(x) != float("inf")


def _within(values, low, high) -> bool:
    return all((low is None or x >= low) and (high is None or x <= high) for x in values)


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
