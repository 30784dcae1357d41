"""The one declaration of every scene key: its type, default, allowed values, where it applies
and what it means.

Everything else reads these rows: the dataclass defaults and the TOML loader in
``glpipe/scene.py``, the executors (``default("objects.material.solid_scale")``) and the README's
key tables (``markdown_table("render")``, written by ``scripts/update_readme_keys.py``).

A row's ``path`` is its TOML table path with array-of-tables indices left out:
``objects.material.shininess`` is ``shininess`` in any ``[objects.material]``, ``shapes.radius``
is ``radius`` in any ``[[shapes]]``.

Only the standard library is imported here: the loader is on every command's start-up path.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from .constants import ATTENUATION_MODES, MAX_LIGHTS, SOLID_TEXTURES  # shared with GLSL (ids as #defines)

# --- choices -----------------------------------------------------------------------------------
SHADING_MODES = ("flat", "gouraud", "phong")
CULL_MODES = ("back", "front", "none")
HIDDEN_SURFACE_MODES = ("zbuffer", "bsp")
TRANSPARENCY_MODES = ("sorted", "abuffer")
PROJECTIONS = ("perspective", "orthographic")
SPECULAR_MODELS = ("phong", "blinn")
LIGHT_TYPES = ("point", "directional")
TEXTURE_FILTERS = ("nearest", "linear", "mipmap")
TEXTURE_WRAPS = ("repeat", "clamp", "mirror")
ENVIRONMENT_SOURCES = ("scene",)
SHAPE_TYPES = ("line", "polyline", "polygon", "circle", "curve", "partition", "explicit", "parametric")
LINE_ALGORITHMS = ("bresenham", "dda")
FILL_RULES = ("even-odd", "non-zero")
CURVE_METHODS = ("sign", "distance")
CLIP_ALGORITHMS = ("sutherland-hodgman", "cohen-sutherland")
ALPHA_MODES = ("auto", "opaque", "mask", "blend")
WINDINGS = ("auto", "keep", "reverse")

# --- limits, each checked at load (exit 2 naming the key) ---------------------------------------
MAX_SIZE = 16384               # pixels per side of render.size; the GPU's own limit is checked at render
MAX_CUBEMAP_SIZE = 2048        # pixels per side of a dynamic cube map's face
MAX_SHAPE_COORDINATE = 32768   # |x|, |y| of shape points and circle centres, in pixels (2 x MAX_SIZE)
MAX_CIRCLE_RADIUS = 32768      # pixels; the midpoint circle steps one pixel at a time
MAX_POLYGON_POINTS = 256       # the simplicity test and ear clipping are O(n^2) Python (0.3 s at 256)
MAX_POLYLINE_POINTS = 4096
MAX_LINE_PIXELS = 1 << 22      # sum over a line's segments of max(|dx|, |dy|): Bresenham's steps
MAX_CURVE_SAMPLES = 1 << 20    # samples a parametric curve's adaptive steps take at render.size
MAX_EXPRESSION_LENGTH = 1000   # characters
MAX_EXPRESSION_DEPTH = 100     # nested operations and calls
MAX_NUMBER_LENGTH = 32         # characters of one number literal in an expression
MAX_TOML_DEPTH = 32            # nested arrays and inline tables in a scene file
# the transforms are float32 on both backends: narrower views magnify its rounding (2^-24 of the
# coordinates) past a pixel, and the two disagree (1e-7 degrees, 1e-9 units: the CPU drew nothing,
# the GPU filled the view)
MIN_FOV_Y = 0.01               # degrees: 1 / tan(fov_y / 2) at most 1.1e4
MIN_ORTHO_HEIGHT = 1e-3        # world units: 2 / ortho_height at most 2e3
MAX_ORTHO_HEIGHT = 1e30        # 2 / ortho_height stays a normal float32
MIN_ATTENUATION_KC = 1e-6      # kc of the "gl" attenuation: 1 / kc at most 1e6 (a lit colour stays finite)


def max_lights() -> int:
    """glpipe.constants' MAX_LIGHTS: the size of the GLSL light arrays."""
    return MAX_LIGHTS


# value types of rows; ``TYPE_NAMES`` is how the README writes them
TYPE_NAMES = {
    "bool": "boolean", "int": "integer", "float": "float", "string": "string", "choice": "string",
    "vec2": "[2 floats]", "vec3": "[3 floats]", "vec4": "[4 floats]", "size": "[2 integers]",
    "window": "[4 integers]", "matrix4": "[4 [4 floats]]", "points": "[[x, y], ...]", "expression": "string (expression)",
    "file": "string (file)", "texture": "string (file or built-in)", "mesh": "string (primitive or file)",
    "table": "table", "tables": "array of tables",
}


# |uv_scale| beyond this: varyings are interpolated to about 2^-17 of their size (14.6.3), so a
# coordinate repeated 256 times may move by a fifth of a texel of a 256-texel texture; the fuzzer
# found lookups (bump maps, linear filters) that any texel within two could explain at 1000
MAX_UV_SCALE = 256.0
# solid_scale beyond this: interpolated object-space positions times the scale move a solid
# texture's noise by a visible part of its period (the fuzzer's 1e5 and 1e8 made any value)
MAX_SOLID_SCALE = 1e4


@dataclass(frozen=True)
class Key:
    """One scene key.

    path      "objects.material.shininess": TOML table path, array-of-tables indices left out
    type      a TYPE_NAMES key: "float", "int", "bool", "string", "choice", "vec2" .. "vec4",
              "size" (two positive integers), "window", "matrix4" (4 rows of 4 numbers), "points"
              ((n, 2) numbers), "expression",
              "file", "texture", "mesh", "table", "tables" (an array of tables)
    default   the value the loader gives when the key is absent; None: not set
    doc       one line: what it means, and the rules the loader checks beyond type and range
    low, high numbers: bounds of the value; vectors, sizes and points: of every component;
              ``high`` may be a zero-argument callable (a limit owned by a heavier module)
    open      the bounds themselves are excluded
    choices   the allowed strings of a "choice" row
    applies   in [[shapes]] and [[lights]]: the ``type`` values the key applies to (() = all);
              the key on any other type is an error
    needs     what else the key needs, as the README states it (checked by the loader's code)
    max_count arrays ("points", "tables"): most elements (may be a callable, as ``high``)
    scalar_ok vectors: one number stands for all components
    required  a table the key applies to must give it
    default_doc  the README's default when ``default`` alone does not say it
    uniform   material keys: the GLSL uniform the plan hands the value to the mesh program as
              (float32); the CPU twin reads it by that name
    define    with ``uniform``: a #define the plan sets to 1 when the value is not the default, so
              the program computes the feature only where a scene uses it (llvmpipe loads every
              uniform a fragment reads, per fragment)
    """

    path: str
    type: str
    default: Any
    doc: str
    low: float | None = None
    high: float | Callable[[], float] | None = None
    open: bool = False
    choices: tuple[str, ...] = ()
    applies: tuple[str, ...] = ()
    needs: str = ""
    max_count: int | Callable[[], int] | None = None
    scalar_ok: bool = False
    required: bool = False
    default_doc: str | None = None
    uniform: str = ""
    define: str = ""

    @property
    def section(self) -> str:
        """The table the key lives in: ``objects.material`` for ``objects.material.shininess``."""
        return self.path.rpartition(".")[0]

    @property
    def name(self) -> str:
        return self.path.rpartition(".")[2]

    @property
    def upper(self):
        return self.high() if callable(self.high) else self.high

    @property
    def count_limit(self):
        return self.max_count() if callable(self.max_count) else self.max_count

    def applies_to(self, kind: str) -> bool:
        return not self.applies or kind in self.applies


def _rows(section: str, *rows) -> list[Key]:
    return [Key(f"{section}.{r[0]}" if section else r[0], *r[1:4], **(r[4] if len(r) > 4 else {})) for r in rows]


_CURVES = ("curve", "partition", "explicit", "parametric")
_PHONG = '`shading = "phong"`'

ROWS: tuple[Key, ...] = tuple([
    *_rows(
        "render",
        ("size", "size", (256, 256), "width, height in pixels (the GPU's own limit, often smaller, is "
                                     "checked when rendering)", dict(low=1, high=MAX_SIZE)),
        ("background", "vec4", (0.0, 0.0, 0.0, 1.0), "RGBA behind the scene"),
        ("shading", "choice", "phong", "flat: one colour per face; gouraud: lit at vertices; phong: lit per "
                                       "fragment (objects may override)", dict(choices=SHADING_MODES)),
        ("cull", "choice", "back", "faces not drawn (front faces are counter-clockwise)", dict(choices=CULL_MODES)),
        ("perspective_correct", "bool", True, "false: every varying interpolated screen-space affine "
                                              "(GLSL noperspective)"),
        ("hidden_surface", "choice", "zbuffer", "bsp: the painter's algorithm over a BSP tree of every triangle, "
                                                "depth test off", dict(choices=HIDDEN_SURFACE_MODES)),
        ("transparency", "choice", "sorted", "sorted: transparent objects back to front; abuffer: fragments in "
                                             "depth order (CPU A-buffer, GPU depth peeling)",
         dict(choices=TRANSPARENCY_MODES)),
    ),
    *_rows(
        "camera",
        ("eye", "vec3", (0.0, 0.0, 3.0), "where the camera is (world space)"),
        ("target", "vec3", (0.0, 0.0, 0.0), "the point it looks at; different from eye"),
        ("up", "vec3", (0.0, 1.0, 0.0), "which way is up on the image; non-zero, not parallel to target - eye"),
        ("fov_y", "float", 45.0, "vertical field of view in degrees (perspective); narrower than "
                                 f"{MIN_FOV_Y:g}, float32's rounding of the transformed positions (2^-24 of "
                                 "their size, times 1 / tan(fov_y / 2)) passes a tenth of a pixel at 256 px",
         dict(low=MIN_FOV_Y, high=180.0, open=True)),
        ("near", "float", 0.1, "distance of the near clipping plane", dict(low=0.0, open=True)),
        ("far", "float", 100.0, "distance of the far clipping plane; greater than near", dict(low=0.0, open=True)),
        ("projection", "choice", "perspective", "perspective or orthographic projection", dict(choices=PROJECTIONS)),
        ("ortho_height", "float", 2.0, "world units the orthographic view spans vertically; below "
                                       f"{MIN_ORTHO_HEIGHT:g}, float32's rounding of positions a few units "
                                       "from the origin (times 2 / ortho_height) passes a tenth of a pixel at "
                                       f"256 px; above {MAX_ORTHO_HEIGHT:g}, 2 / ortho_height leaves float32's range",
         dict(low=MIN_ORTHO_HEIGHT, high=MAX_ORTHO_HEIGHT)),
        ("intrinsics", "vec4", None, "[fx, fy, cx, cy] in pixels of render.size, OpenCV's pinhole convention: a "
                                     "point at (x, y, z) in front of the camera (x right, y down, z forward) lands "
                                     "at column fx x / z + cx, row fy y / z + cy, pixel centres at whole numbers, "
                                     "row 0 the top (centred: cx = (W - 1) / 2); fx, fy > 0; replaces fov_y; "
                                     "another size (--size) scales them",
         dict(needs='`projection = "perspective"`', default_doc="from fov_y")),
        ("pose", "matrix4", None, "4x4 camera-to-world matrix, rows of 4 (a rotation and a translation, last row "
                                  "[0, 0, 0, 1]); the camera looks down its own -z with +y up, as OpenGL's eye does; "
                                  "replaces eye, target and up", dict(default_doc="from eye, target, up")),
    ),
    *_rows(
        "lighting",
        ("ambient", "vec3", (0.2, 0.2, 0.2), "I_a, the ambient intensity"),
        ("attenuation", "choice", "none", "point lights: none 1; inverse_square 1/d^2; seed 1/d^2 with d light to "
                                          "surface to viewer; gl 1/(kc + kl d + kq d^2)",
         dict(choices=ATTENUATION_MODES)),
        ("attenuation_coefficients", "vec3", (1.0, 0.0, 0.0), 'kc, kl, kq of `attenuation = "gl"`; kc at least '
                                                               f'{MIN_ATTENUATION_KC:g}: kc + kl d + kq d^2 must be '
                                                               'positive at every distance, the light\'s own position '
                                                               '(d = 0) included, and 1 / kc a finite float32',
         dict(low=0.0)),
        ("specular", "choice", "phong", "phong: (R.V)^n; blinn: (N.H)^n", dict(choices=SPECULAR_MODELS)),
    ),
    Key("lights", "tables", None, "the [[lights]] tables, at most glpipe.constants.MAX_LIGHTS; none at all: one "
                                  "white directional light; `lights = []`: no light",
        max_count=max_lights, default_doc="one directional light, direction [-1, -1, -2]"),
    *_rows(
        "lights",
        ("type", "choice", "point", "a point light has a position, a directional light a direction",
         dict(choices=LIGHT_TYPES)),
        ("position", "vec3", (2.0, 2.0, 2.0), "where the light is (world space)", dict(applies=("point",))),
        ("direction", "vec3", (-1.0, -1.0, -1.0), "where the light travels (from the light towards the scene); "
                                                  "non-zero", dict(applies=("directional",))),
        ("color", "vec3", (1.0, 1.0, 1.0), "I_p, the light's intensity"),
    ),
    Key("objects", "tables", (), "the [[objects]] tables: meshes drawn in the scene"),
    *_rows(
        "objects",
        ("mesh", "mesh", "icosphere", "a built-in primitive (see the table below) or a mesh file (OBJ, PLY, STL, "
                                      "OFF, glTF, GLB) relative to the scene file"),
        ("params", "table", (), "the primitive's parameters (see the table below)",
         dict(needs="a built-in primitive", default_doc="the primitive's")),
        ("translate", "vec3", (0.0, 0.0, 0.0), "object-to-world translation (applied last)"),
        ("rotate", "vec3", (0.0, 0.0, 0.0), "degrees about x, then y, then z"),
        ("scale", "vec3", (1.0, 1.0, 1.0), "scale factors (applied first); non-zero",
         dict(scalar_ok=True)),
        ("shading", "choice", None, "overrides render.shading for this object",
         dict(choices=SHADING_MODES, default_doc="render.shading")),
        ("winding", "choice", "auto", "the mesh's faces: auto: as given, with a one-line warning when a mesh "
                                      "file's or trimesh object's are wound against its vertex normals or its "
                                      "signed volume is negative; keep: as given, no warning; reverse: every face "
                                      "turned round (the normals follow)", dict(choices=WINDINGS)),
        ("material", "table", None, "the [objects.material] table below", dict(default_doc="the defaults below")),
    ),
    *_rows(
        "objects.material",
        ("ambient", "vec3", (0.8, 0.8, 0.8), "k_a, scaled by the vertex colour and the texture",
         dict(default_doc="the diffuse colour")),
        ("diffuse", "vec3", (0.8, 0.8, 0.8), "k_d, scaled by the vertex colour and the texture",
         dict(default_doc="`[0.8, 0.8, 0.8]`, or the mesh file's colour (glTF baseColorFactor, MTL Kd)")),
        ("specular", "vec3", (0.5, 0.5, 0.5), "k_s, scaled by the specular map"),
        ("shininess", "float", 32.0, "n, the specular exponent", dict(uniform="u_shininess", low=0.0)),
        ("emission", "vec3", (0.0, 0.0, 0.0), "light the surface gives off itself, added to the lit colour",
         dict(uniform="u_emission", define="HAS_EMISSION", low=0.0)),
        ("texture", "texture", None, "an image (PNG, JPEG, ...) relative to the scene file, or a built-in: "
                                     "checker, uv_grid", dict(default_doc="none, or the mesh file's (glTF "
                                                                          "baseColorTexture, MTL map_Kd)")),
        ("texture_filter", "choice", "mipmap", "nearest, linear, or mipmap (trilinear)",
         dict(choices=TEXTURE_FILTERS)),
        ("texture_wrap", "choice", "repeat", "texture coordinates outside [0, 1]", dict(choices=TEXTURE_WRAPS)),
        ("uv_scale", "vec2", (1.0, 1.0), "texture coordinates multiplied by this; beyond 1 they repeat, wrap or clamp; "
         "at most 256 either way (interpolated coordinates past that move by a visible part of a texel)",
         dict(uniform="u_uv_scale", scalar_ok=True, low=-MAX_UV_SCALE, high=MAX_UV_SCALE)),
        ("specular_map", "texture", None, "an image whose colour scales k_s"),
        ("bump_map", "texture", None, "heights in the red channel: normals perturbed per fragment",
         dict(needs=_PHONG)),
        ("bump_scale", "float", 1.0, "how far the bump map tilts the normal", dict(uniform="u_bump_scale")),
        ("opacity", "float", 1.0, "below 1: transparent (the texture's alpha multiplies it)",
         dict(uniform="u_opacity", low=0.0, high=1.0, default_doc="`1.0`, or the mesh file's alpha")),
        ("alpha_mode", "choice", "auto", "alpha = opacity x vertex alpha x texture alpha; opaque: ignored; mask: "
                                         "fragments with alpha below alpha_cutoff discarded, the rest opaque; blend: "
                                         "blended over what is behind; auto: blend when opacity < 1, else mask when "
                                         "the texture or vertex colours hold an alpha below 1, else opaque",
         dict(choices=ALPHA_MODES, default_doc='`"auto"`, or the glTF file\'s alphaMode')),
        ("alpha_cutoff", "float", 0.5, "the alpha test's threshold (alpha_mode mask)",
         dict(uniform="u_alpha_cutoff", low=0.0, high=1.0, default_doc="`0.5`, or the glTF file's alphaCutoff")),
        ("reflectivity", "float", 0.0, "share of the environment seen along R = reflect(-V, N)",
         dict(uniform="u_reflectivity", low=0.0, high=1.0, needs=_PHONG + ' and `[environment] cubemap` or `environment = "scene"`')),
        ("environment", "choice", None, "scene: a dynamic cube map, six 90-degree views from the object's centre",
         dict(choices=ENVIRONMENT_SOURCES, default_doc="[environment] cubemap")),
        ("cubemap_size", "int", 128, "pixels per side of each dynamic cube-map face",
         dict(low=4, high=MAX_CUBEMAP_SIZE)),
        ("solid_texture", "choice", None, "a solid (3D) texture evaluated at the object-space position",
         dict(choices=SOLID_TEXTURES)),
        ("solid_scale", "float", 4.0, "object-space position multiplied by this before the solid texture",
         dict(uniform="u_solid_scale", low=0.0, open=True, high=MAX_SOLID_SCALE)),
        ("volume", "file", None, "a .npy (D, H, W) or (D, H, W, C) array over the object's bounding box "
                                 "(floats in [0, 1])"),
    ),
    *_rows(
        "environment",
        ("cubemap", "texture", None, "a folder of six images (any format Pillow reads) named px nx py ny pz nz, "
                                     "posx negx posy negy posz negz, or right left top bottom front back (front "
                                     "is +Z); one cross-layout image (4:3 or 3:4); or a built-in: gradient_sky, "
                                     "debug_faces"),
        ("background", "bool", True, "draw the environment behind the scene (a skybox)"),
    ),
    *_rows(
        "clip",
        ("window", "window", None, "[xmin, ymin, xmax, ymax] in whole pixels that shapes are clipped to; "
                                   "xmax > xmin, ymax > ymin", dict(default_doc="no clipping")),
        ("algorithm", "choice", "sutherland-hodgman", "for polygons (lines always use Cohen-Sutherland)",
         dict(choices=CLIP_ALGORITHMS)),
    ),
    Key("shapes", "tables", (), "the [[shapes]] tables: 2D primitives drawn over the image in order, in pixels "
                                "(origin bottom-left, y up)"),
    *_rows(
        "shapes",
        ("type", "choice", "line", "which primitive; decides which keys apply", dict(choices=SHAPE_TYPES, required=True)),
        ("points", "points", (), f"pixels; line: exactly 2, polyline: 2 to {MAX_POLYLINE_POINTS}, polygon: 3 to "
                                  f"{MAX_POLYGON_POINTS}; whole numbers for lines; a line's segments at most "
                                  f"{MAX_LINE_PIXELS:,} pixel steps in all",
         dict(applies=("line", "polyline", "polygon"), low=-MAX_SHAPE_COORDINATE, high=MAX_SHAPE_COORDINATE,
              max_count=MAX_POLYLINE_POINTS)),
        ("algorithm", "choice", "bresenham", "the line algorithm", dict(choices=LINE_ALGORITHMS,
                                                                       applies=("line", "polyline"))),
        ("fill", "choice", "even-odd", "the fill rule (self-intersecting polygons too)",
         dict(choices=FILL_RULES, applies=("polygon",))),
        ("center", "vec2", (0, 0), "the centre, whole pixels (the midpoint algorithm)",
         dict(applies=("circle",), low=-MAX_SHAPE_COORDINATE, high=MAX_SHAPE_COORDINATE)),
        ("radius", "int", 1, "pixels", dict(applies=("circle",), low=0, high=MAX_CIRCLE_RADIUS)),
        ("expression", "expression", "", f"curve, partition: F(x, y); explicit: y = f(x); at most "
                                         f"{MAX_EXPRESSION_LENGTH} characters, {MAX_EXPRESSION_DEPTH} levels deep, "
                                         f"numbers of {MAX_NUMBER_LENGTH} characters",
         dict(applies=("curve", "partition", "explicit"), required=True)),
        ("method", "choice", "sign", "sign: F changes sign between pixel centres; distance: |F| / |grad F| "
                                     "below half a pixel", dict(choices=CURVE_METHODS, applies=("curve",))),
        ("view", "vec4", (-1.0, -1.0, 1.0, 1.0), "[xmin, ymin, xmax, ymax]: the x, y range the image covers; "
                                                 "xmax > xmin, ymax > ymin", dict(applies=_CURVES)),
        ("color", "vec4", (1.0, 1.0, 1.0, 1.0), "RGBA (partition: of F = 0)"),
        ("expression_x", "expression", "", "x(t), as expression", dict(applies=("parametric",), required=True)),
        ("expression_y", "expression", "", "y(t), as expression", dict(applies=("parametric",), required=True)),
        ("t_range", "vec2", (0.0, 1.0), f"[t0, t1], t1 > t0; adaptive steps, no two samples more than half a "
                                        f"pixel apart, at most {MAX_CURVE_SAMPLES:,} samples at render.size",
         dict(applies=("parametric",))),
        ("positive_color", "vec4", (0.85, 0.45, 0.25, 1.0), "RGBA where F > 0", dict(applies=("partition",))),
        ("negative_color", "vec4", (0.2, 0.4, 0.8, 1.0), "RGBA where F < 0", dict(applies=("partition",))),
    ),
])

KEYS: dict[str, Key] = {row.path: row for row in ROWS}

# sections with a README table, in the README's order
SECTIONS = ("render", "camera", "lighting", "lights", "objects", "objects.material", "environment", "clip", "shapes")


def row(path: str) -> Key:
    """The row of ``path`` (indices allowed: ``objects[2].material.shininess``)."""
    return KEYS[_bare(path)]


def default(path: str):
    """The default of the key at ``path``, e.g. ``default("objects.material.solid_scale") == 4.0``."""
    return row(path).default


def section(name: str) -> tuple[Key, ...]:
    """The rows of one table, in declaration order (the table's own row, if any, left out)."""
    return tuple(r for r in ROWS if r.section == name)


def _bare(path: str) -> str:
    out, depth = [], 0
    for ch in path:
        depth += ch == "["
        if not depth:
            out.append(ch)
        depth -= ch == "]"
    return "".join(out)


# --- the README's tables ------------------------------------------------------------------------


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return f"{value:.1f}"
    return str(value)


def _number(value) -> str:
    if float(value).is_integer() and abs(value) < 1e15:
        return str(int(value))
    return f"{value:g}" if abs(value) >= 1e15 else repr(value)


def allowed_text(r: Key) -> str:
    """What the loader accepts beyond the type, as the README writes it."""
    if r.choices:
        return " | ".join(f"`{c}`" for c in r.choices)
    parts = []
    low, high = r.low, r.upper
    if low is not None or high is not None:
        each = "each " if r.type not in ("int", "float") else ""
        if low is not None and high is not None:
            left, right = ("(", ")") if r.open else ("[", "]")
            parts.append(f"{each}in {left}{_number(low)}, {_number(high)}{right}")
        elif low is not None:
            parts.append(f"{each}{'>' if r.open else '>='} {_number(low)}")
        else:
            parts.append(f"{each}{'<' if r.open else '<='} {_number(high)}")
    if r.count_limit is not None:
        parts.append(f"at most {r.count_limit}")
    if r.scalar_ok:
        parts.append("or one number")
    return "; ".join(parts)


def markdown_table(name: str) -> str:
    """The README's table of section ``name`` (e.g. "objects.material"): one row per key."""
    rows = section(name)
    own = KEYS.get(name)
    if own is not None and own.type == "tables":
        rows = (own, *rows)
    out = ["| key | type | default | allowed | applies to | meaning |", "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        if r.required:
            shown = "required"
        elif r.default_doc is not None:
            shown = r.default_doc
        elif r.default is None or r.default == "" or r.default == ():
            shown = "none"
        else:
            shown = f"`{_toml(r.default)}`"
        applies = ", ".join(r.applies) if r.applies else ("all" if name in ("lights", "shapes") and r is not own else "")
        applies = "; ".join(p for p in (applies, r.needs) if p)
        key = f"`[[{r.path}]]`" if r is own else f"`{r.name}`"
        cells = [key, TYPE_NAMES[r.type], shown, allowed_text(r), applies, r.doc]
        # a pipe inside a cell, code spans included, is written \| in GitHub's tables
        out.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(out) + "\n"


def readme_sections() -> dict[str, str]:
    """Marker name -> generated table: ``<!-- keys:NAME -->`` ... ``<!-- /keys:NAME -->`` in README.md."""
    return {name: markdown_table(name) for name in SECTIONS}


def update_readme(text: str) -> str:
    """``text`` with every generated section replaced by the current table; raises ValueError when
    a section's markers are missing."""
    import re

    for name, table in readme_sections().items():
        begin, end = f"<!-- keys:{name} -->", f"<!-- /keys:{name} -->"
        pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.S)
        if not pattern.search(text):
            raise ValueError(f"README has no {begin} ... {end} section")
        text = pattern.sub(lambda _: f"{begin}\n{table}{end}", text, count=1)
    return text
