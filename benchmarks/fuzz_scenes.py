"""Seeded random scenes from every key glpipe/keys.py declares, each rendered on the GPU and the
CPU and compared as ``glpipe compare`` does; failures grouped by root cause.

A scene is built from the key rows: every row of a table is given (or left out) with a random
value inside its declared range or choices, objects from the built-in primitives, textures and
cube maps, random lights, and shapes of every type with the keys that apply to them. Sizes are
small (48x40 to 96x72) so a scene takes well under a second on the CPU. Each scene is checked
with its own tolerance (glpipe.tolerances.DEFAULT plus the scene's [compare] table: shapes get
``radius = 1``, as the shipped shape scenes, because the seed's line and circle algorithms and
GL's line rule differ by a pixel).

A finding is a comparison beyond tolerance, an exception, or a warning printed while rendering
or comparing. A failing scene is reduced (parts removed one at a time while it still fails the
same way) so that what is left names the cause; findings are grouped by (what failed, the
features the reduced scene keeps) and printed as a table. ``--keep DIR`` writes each failing
scene, and its reduced form, as TOML that ``glpipe compare`` reproduces.

    .venv/bin/python benchmarks/fuzz_scenes.py --count 1000 --seed 1 --jobs 2 --json fuzz.json --keep fuzz-failures
"""
from __future__ import annotations

import argparse
import json
import math
import os
import random
import re
import signal
import sys
import time
import traceback
import warnings
from collections import Counter, defaultdict
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from glpipe import keys  # noqa: E402  (the standard library only: cheap in the parent)

# --- random values from the key rows -------------------------------------------------------------

# where a row's declared range is unbounded (or huge), the span a typical value is drawn from;
# one value in EDGE_RATE is drawn from the whole declared range instead (its bounds included)
TYPICAL = {
    "camera.fov_y": (20.0, 100.0), "camera.near": (0.01, 1.0), "camera.ortho_height": (1.0, 6.0),
    "lighting.ambient": (0.0, 0.5), "lights.color": (0.0, 1.5), "objects.material.shininess": (0.0, 128.0),
    "objects.material.emission": (0.0, 0.3), "objects.material.uv_scale": (-3.0, 4.0),
    "objects.material.bump_scale": (-2.0, 2.0), "objects.material.solid_scale": (0.5, 10.0),
    "objects.material.cubemap_size": (4, 24), "objects.material.opacity": (0.2, 1.0),
    "lighting.attenuation_coefficients": (0.0, 1.0),
}
EDGE_RATE = 0.08
# far-out values for rows without an upper bound (or with a huge one), on the edge draws
EXTREMES = (1e-9, 1e-7, 1e-4, 1e4, 1e8, 1e12)
SIZE_RANGE = ((48, 96), (40, 72))
MESHES = ("icosphere", "uv_sphere", "box", "plane", "cylinder", "torus", "triangles")
TEXTURES = ("checker", "uv_grid")
CUBEMAPS = ("gradient_sky", "debug_faces")
VOLUME_FILE = "fuzz_volume.npy"  # written beside the scenes (and into --keep) by the run


class Gen:
    """Random values of one scene; ``edges`` records the keys that got an edge-of-range value."""

    def __init__(self, seed: int):
        self.r = random.Random(seed)
        self.edges: set[str] = set()

    def chance(self, p: float) -> bool:
        return self.r.random() < p

    def number(self, path: str, low=None, high=None, open_=False, integer=False):
        row = keys.KEYS.get(path)
        if row is not None:
            low = row.low if low is None else low
            high = row.upper if high is None else high
            open_ = row.open or open_
        lo_t, hi_t = TYPICAL.get(path, (low if low is not None else -2.0, high if high is not None else 2.0))
        lo_t = max(lo_t, low) if low is not None else lo_t
        hi_t = min(hi_t, high) if high is not None else hi_t
        if self.chance(EDGE_RATE):
            self.edges.add(path)
            v = self._edge(low, high, open_)
        else:
            v = self.r.uniform(lo_t, hi_t)
        if integer:
            v = int(round(v))
            if low is not None:
                v = max(v, int(math.ceil(low + (1 if open_ and float(low).is_integer() else 0))))
            if high is not None:
                v = min(v, int(math.floor(high)))
        return v

    def _edge(self, low, high, open_):
        """A value at or near a bound of the declared range, or far out where it has none."""
        options = []
        if low is not None:
            options += [low + 1e-9 * max(1.0, abs(low)), low + 1e-6] if open_ else [low, low + 1e-9]
        if high is not None:
            options += [high - 1e-9 * max(1.0, abs(high)), high - 1e-6] if open_ else [high, high - 1e-9]
        if high is None or high > 1e6:
            options += [e for e in EXTREMES if (low is None or e > low) and (high is None or e < high)]
        if low is None:
            options += [-e for e in EXTREMES]
        return self.r.choice(options)

    def vec(self, path: str, n: int, lo=None, hi=None):
        row = keys.KEYS.get(path)
        if row is not None and row.scalar_ok and self.chance(0.2):
            return self.number(path, lo, hi)
        return [self.number(path, lo, hi) for _ in range(n)]

    def choice(self, path: str):
        return self.r.choice(keys.row(path).choices)


def _maybe(g: Gen, table: dict, key: str, make, p: float = 0.5):
    if g.chance(p):
        table[key] = make()


def _unit(g: Gen):
    while True:
        v = [g.r.uniform(-1, 1) for _ in range(3)]
        n = math.sqrt(sum(x * x for x in v))
        if 0.2 < n <= 1:
            return [x / n for x in v]


def _render(g: Gen) -> dict:
    t = {"size": [g.r.randint(*SIZE_RANGE[0]), g.r.randint(*SIZE_RANGE[1])]}
    _maybe(g, t, "background", lambda: [round(g.r.random(), 3) for _ in range(3)] + [round(g.r.choice([1.0, g.r.random()]), 3)])
    for key in ("shading", "cull", "hidden_surface", "transparency"):
        _maybe(g, t, key, lambda key=key: g.choice(f"render.{key}"), 0.4)
    _maybe(g, t, "perspective_correct", lambda: g.chance(0.5), 0.3)
    return t


def _camera(g: Gen) -> dict:
    t = {}
    target = [round(g.r.uniform(-0.5, 0.5), 3) for _ in range(3)]
    d = _unit(g)
    dist = g.r.uniform(2.0, 6.0)
    t["eye"] = [round(a + dist * b, 3) for a, b in zip(target, d)]
    _maybe(g, t, "target", lambda: target, 0.8)
    if "target" not in t:
        target = [0.0, 0.0, 0.0]
    view = [b - a for a, b in zip(t["eye"], target)]
    for _ in range(20):
        up = [0.0, 1.0, 0.0] if g.chance(0.6) else _unit(g)
        cross = (view[1] * up[2] - view[2] * up[1], view[2] * up[0] - view[0] * up[2], view[0] * up[1] - view[1] * up[0])
        if math.sqrt(sum(c * c for c in cross)) > 0.05 * math.sqrt(sum(v * v for v in view)):
            break
    else:
        up = [v for v in _unit(g)]
    if up != [0.0, 1.0, 0.0] or g.chance(0.3):
        t["up"] = [round(u, 4) for u in up]
    _maybe(g, t, "projection", lambda: g.choice("camera.projection"), 0.4)
    _maybe(g, t, "fov_y", lambda: g.number("camera.fov_y"), 0.5)
    _maybe(g, t, "ortho_height", lambda: g.number("camera.ortho_height"), 0.4)
    if g.chance(0.6):
        near = g.number("camera.near")
        t["near"] = near
        if g.chance(0.15):
            g.edges.add("camera.far/near")
            t["far"] = near * g.r.choice([1e8, 1e9, 1e12])
        else:
            t["far"] = near * 10 ** g.r.uniform(1.5, 4.0)
    return t


def _lighting(g: Gen) -> dict:
    t = {}
    _maybe(g, t, "ambient", lambda: g.vec("lighting.ambient", 3))
    _maybe(g, t, "attenuation", lambda: g.choice("lighting.attenuation"), 0.6)
    if t.get("attenuation") == "gl" or g.chance(0.2):
        t["attenuation_coefficients"] = g.vec("lighting.attenuation_coefficients", 3)
    _maybe(g, t, "specular", lambda: g.choice("lighting.specular"), 0.4)
    return t


def _light(g: Gen) -> dict:
    t = {}
    kind = g.choice("lights.type")
    if kind != "point" or g.chance(0.5):
        t["type"] = kind
    if kind == "point":
        _maybe(g, t, "position", lambda: [round(g.r.uniform(-4, 4), 3) for _ in range(3)], 0.8)
    else:
        _maybe(g, t, "direction", lambda: [round(c, 4) for c in _unit(g)], 0.8)
    _maybe(g, t, "color", lambda: g.vec("lights.color", 3), 0.6)
    return t


def _params(g: Gen, mesh: str) -> dict:
    p = {}
    if mesh == "icosphere":
        _maybe(g, p, "subdivisions", lambda: g.r.randint(0, 3))
        _maybe(g, p, "radius", lambda: round(g.r.uniform(0.3, 1.2), 3))
    elif mesh == "uv_sphere":
        _maybe(g, p, "segments", lambda: g.r.randint(3, 24))
        _maybe(g, p, "rings", lambda: g.r.randint(2, 16))
        _maybe(g, p, "radius", lambda: round(g.r.uniform(0.3, 1.2), 3))
    elif mesh == "box":
        _maybe(g, p, "size", lambda: [round(g.r.uniform(0.2, 1.5), 3) for _ in range(3)])
    elif mesh == "plane":
        _maybe(g, p, "size", lambda: [round(g.r.uniform(0.5, 4.0), 3) for _ in range(2)])
        _maybe(g, p, "subdivisions", lambda: g.r.randint(1, 6))
    elif mesh == "cylinder":
        _maybe(g, p, "radius", lambda: round(g.r.uniform(0.2, 1.0), 3))
        _maybe(g, p, "height", lambda: round(g.r.uniform(0.2, 2.0), 3))
        _maybe(g, p, "segments", lambda: g.r.randint(3, 24))
    elif mesh == "torus":
        _maybe(g, p, "major_radius", lambda: round(g.r.uniform(0.5, 1.0), 3))
        _maybe(g, p, "minor_radius", lambda: round(g.r.uniform(0.1, 0.4), 3))
        _maybe(g, p, "major_segments", lambda: g.r.randint(3, 24))
        _maybe(g, p, "minor_segments", lambda: g.r.randint(3, 12))
    elif mesh == "triangles":
        n = g.r.randint(3, 6)
        p["positions"] = [[round(g.r.uniform(-1, 1), 3) for _ in range(3)] for _ in range(n)]
        p["faces"] = [[g.r.randrange(n) for _ in range(3)] for _ in range(g.r.randint(1, 4))]
        if g.chance(0.5):
            p["uvs"] = [[round(g.r.random(), 3) for _ in range(2)] for _ in range(n)]
    return p


def _material(g: Gen, phong: bool, has_cubemap: bool) -> dict:
    m = {}
    M = "objects.material."
    for key in ("ambient", "diffuse", "specular"):
        _maybe(g, m, key, lambda key=key: [round(g.r.random(), 3) for _ in range(3)], 0.4)
    _maybe(g, m, "shininess", lambda: g.number(M + "shininess"), 0.4)
    _maybe(g, m, "emission", lambda: g.vec(M + "emission", 3), 0.2)
    _maybe(g, m, "texture", lambda: g.r.choice(TEXTURES), 0.35)
    if "texture" in m or g.chance(0.1):
        _maybe(g, m, "texture_filter", lambda: g.choice(M + "texture_filter"), 0.7)
        _maybe(g, m, "texture_wrap", lambda: g.choice(M + "texture_wrap"), 0.6)
        _maybe(g, m, "uv_scale", lambda: g.vec(M + "uv_scale", 2), 0.5)
    _maybe(g, m, "specular_map", lambda: g.r.choice(TEXTURES), 0.15)
    if phong:
        _maybe(g, m, "bump_map", lambda: g.r.choice(TEXTURES), 0.2)
        if "bump_map" in m:
            _maybe(g, m, "bump_scale", lambda: g.number(M + "bump_scale"), 0.6)
    _maybe(g, m, "opacity", lambda: g.number(M + "opacity"), 0.2)
    if phong and g.chance(0.15):
        if not has_cubemap or g.chance(0.4):
            m["environment"] = "scene"
            _maybe(g, m, "cubemap_size", lambda: g.number(M + "cubemap_size", high=24, integer=True), 0.9)
        m["reflectivity"] = g.number(M + "reflectivity")
    _maybe(g, m, "solid_texture", lambda: g.choice(M + "solid_texture"), 0.15)
    if "solid_texture" in m:
        _maybe(g, m, "solid_scale", lambda: g.number(M + "solid_scale"), 0.5)
    _maybe(g, m, "volume", lambda: VOLUME_FILE, 0.06)
    return m


def _object(g: Gen, render: dict, has_cubemap: bool) -> dict:
    t = {}
    mesh = g.r.choice(MESHES)
    if mesh != "icosphere" or g.chance(0.5):
        t["mesh"] = mesh
    params = _params(g, mesh)
    if params:
        t["params"] = params
    _maybe(g, t, "translate", lambda: [round(g.r.uniform(-1.2, 1.2), 3) for _ in range(3)], 0.6)
    _maybe(g, t, "rotate", lambda: [round(g.r.uniform(-180, 180), 2) for _ in range(3)], 0.5)
    if g.chance(0.4):
        s = [round(g.r.uniform(0.3, 1.5) * (-1 if g.chance(0.1) else 1), 3) for _ in range(3)]
        t["scale"] = s[0] if g.chance(0.3) else s
    _maybe(g, t, "shading", lambda: g.choice("objects.shading"), 0.25)
    phong = t.get("shading", render.get("shading", keys.default("render.shading"))) == "phong"
    material = _material(g, phong, has_cubemap)
    if render.get("hidden_surface") == "bsp":
        # the painter's algorithm draws opaque objects without bump maps (the loader refuses others)
        material.pop("bump_map", None)
        material.pop("bump_scale", None)
        material.pop("opacity", None)
    if material:
        t["material"] = material
    return t


# --- expressions for curves ------------------------------------------------------------------------


def _num(g: Gen, lo=-2.0, hi=2.0) -> str:
    return f"{round(g.r.uniform(lo, hi), 2)}"


def _implicit(g: Gen) -> str:
    forms = [
        lambda: f"x^2 + y^2 - {_num(g, 0.1, 1.0)}",
        lambda: f"x^2 / {_num(g, 0.2, 1.0)} + y^2 / {_num(g, 0.2, 1.0)} - 1",
        lambda: f"y - {_num(g)} * x - {_num(g, -0.5, 0.5)}",
        lambda: f"y - sin({_num(g, 1, 8)} * x)",
        lambda: f"x * y - {_num(g, -0.3, 0.3)}",
        lambda: f"y^2 - x^3 - {_num(g, -1, 1)} * x - {_num(g, -0.5, 0.5)}",
        lambda: f"max(abs(x), abs(y)) - {_num(g, 0.2, 0.9)}",
        lambda: f"sin({_num(g, 2, 10)} * x) * cos({_num(g, 2, 10)} * y) - {_num(g, -0.5, 0.5)}",
        lambda: f"(x^2 + y^2)^2 - {_num(g, 0.2, 1)} * (x^2 - y^2)",
        lambda: f"y - 1 / (x - {_num(g, -0.5, 0.5)})",
    ]
    return g.r.choice(forms)()


def _explicit(g: Gen) -> str:
    forms = [
        lambda: f"{_num(g)} * x^2 + {_num(g)} * x + {_num(g, -0.5, 0.5)}",
        lambda: f"sin({_num(g, 1, 12)} * x) * {_num(g, 0.2, 1)}",
        lambda: "1 / x",
        lambda: f"1 / (x - {_num(g, -0.8, 0.8)})",
        lambda: f"{_num(g, 0.05, 0.5)} / x",
        lambda: f"tan({_num(g, 1, 6)} * x)",
        lambda: f"sqrt(x + {_num(g, -0.5, 0.5)})",
        lambda: f"log(abs(x)) * {_num(g, 0.2, 1)}",
        lambda: f"exp({_num(g, -3, 3)} * x) - 1",
        lambda: f"abs(x) - {_num(g, 0, 0.8)}",
        lambda: f"x^3 - x",
        lambda: f"sqrt({_num(g, 0.1, 0.6)} - x^2)",
    ]
    return g.r.choice(forms)()


def _parametric(g: Gen) -> tuple[str, str, list]:
    forms = [
        lambda: (f"{_num(g, 0.3, 0.9)} * cos(t)", f"{_num(g, 0.3, 0.9)} * sin(t)", [0.0, round(2 * math.pi, 4)]),
        lambda: (f"sin({g.r.randint(1, 5)} * t)", f"sin({g.r.randint(1, 5)} * t)", [0.0, round(2 * math.pi, 4)]),
        lambda: ("t", f"t^2 - {_num(g, 0, 0.5)}", [-1.0, 1.0]),
        lambda: (f"{_num(g, 0.05, 0.15)} * t * cos(t)", f"{_num(g, 0.05, 0.15)} * t * sin(t)", [0.0, round(g.r.uniform(5, 20), 2)]),
        lambda: ("cos(t)^3", "sin(t)^3", [0.0, round(2 * math.pi, 4)]),
    ]
    return g.r.choice(forms)()


def _view(g: Gen) -> list:
    if g.chance(0.5):
        return [-1.0, -1.0, 1.0, 1.0]
    sx, sy = g.r.uniform(0.5, 4), g.r.uniform(0.5, 4)
    cx, cy = g.r.uniform(-0.5, 0.5), g.r.uniform(-0.5, 0.5)
    return [round(cx - sx, 3), round(cy - sy, 3), round(cx + sx, 3), round(cy + sy, 3)]


def _shape(g: Gen, size) -> dict:
    w, h = size
    kind = g.r.choice(keys.row("shapes.type").choices)
    t = {"type": kind}
    ipt = lambda: [g.r.randint(-20, w + 20), g.r.randint(-20, h + 20)]  # noqa: E731
    if kind == "line":
        t["points"] = [ipt(), ipt()]
    elif kind == "polyline":
        t["points"] = [ipt() for _ in range(g.r.randint(2, 6))]
    elif kind == "polygon":
        t["points"] = [[round(g.r.uniform(-10, w + 10), 2), round(g.r.uniform(-10, h + 10), 2)] for _ in range(g.r.randint(3, 7))]
        _maybe(g, t, "fill", lambda: g.choice("shapes.fill"), 0.6)
    elif kind == "circle":
        t["center"] = [g.r.randint(0, w), g.r.randint(0, h)]
        t["radius"] = g.number("shapes.radius", high=40, integer=True)
    elif kind in ("curve", "partition"):
        t["expression"] = _implicit(g)
        if kind == "curve":
            _maybe(g, t, "method", lambda: g.choice("shapes.method"), 0.6)
        else:
            _maybe(g, t, "positive_color", lambda: [round(g.r.random(), 3) for _ in range(3)] + [1.0], 0.5)
            _maybe(g, t, "negative_color", lambda: [round(g.r.random(), 3) for _ in range(3)] + [1.0], 0.5)
    elif kind == "explicit":
        t["expression"] = _explicit(g)
    elif kind == "parametric":
        t["expression_x"], t["expression_y"], t["t_range"] = _parametric(g)
    if kind in ("line", "polyline"):
        _maybe(g, t, "algorithm", lambda: g.choice("shapes.algorithm"), 0.6)
    if kind in ("curve", "partition", "explicit", "parametric"):
        _maybe(g, t, "view", lambda: _view(g), 0.6)
    _maybe(g, t, "color", lambda: [round(g.r.random(), 3) for _ in range(3)] + [1.0], 0.7)
    return t


def make_scene(seed: int) -> tuple[dict, list]:
    """(the scene as TOML tables, the keys that got edge-of-range values) for one seed."""
    g = Gen(seed)
    scene: dict = {}
    render = _render(g)
    scene["render"] = render
    cam = _camera(g)
    if cam:
        scene["camera"] = cam
    lighting = _lighting(g)
    if lighting:
        scene["lighting"] = lighting
    if g.chance(0.1):
        scene["lights"] = []
    elif g.chance(0.85):
        scene["lights"] = [_light(g) for _ in range(g.r.randint(1, 3))]
    env = {}
    if g.chance(0.25):
        env["cubemap"] = g.r.choice(CUBEMAPS)
        _maybe(g, env, "background", lambda: g.chance(0.7), 0.4)
    if env:
        scene["environment"] = env
    n_objects = g.r.choice([0, 1, 1, 2, 2, 3])
    scene["objects"] = [_object(g, render, "cubemap" in env) for _ in range(n_objects)]
    n_shapes = g.r.choice([0, 0, 1, 2, 3])
    if n_shapes:
        scene["shapes"] = [_shape(g, render["size"]) for _ in range(n_shapes)]
        if g.chance(0.35):
            w, h = render["size"]
            x0, y0 = g.r.randint(-8, w // 2), g.r.randint(-8, h // 2)
            scene["clip"] = {"window": [x0, y0, g.r.randint(x0 + 1, w + 8), g.r.randint(y0 + 1, h + 8)]}
            _maybe(g, scene["clip"], "algorithm", lambda: g.choice("clip.algorithm"), 0.6)
        # the seed's line and circle algorithms and GL's line rule differ by one pixel (as in the
        # shipped shape scenes' [compare] tables)
        scene["compare"] = {"radius": 1}
    if not scene["objects"]:
        del scene["objects"]
    return scene, sorted(g.edges)


# --- TOML ----------------------------------------------------------------------------------------------


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return str(v)


def to_toml(scene: dict, header: str = "") -> str:
    lines = [f"# {line}" for line in header.splitlines()]

    def table(name: str, t: dict):
        scalars = {k: v for k, v in t.items() if not isinstance(v, dict)}
        lines.append(f"[{name}]" if not name.endswith("]]") else name)
        lines.extend(f"{k} = {_value(v)}" for k, v in scalars.items())
        for k, v in t.items():
            if isinstance(v, dict):
                lines.append("")
                table(f"{name.strip('[]')}.{k}", v)

    # top-level keys (``lights = []``) before the first table header, or they would belong to it
    lines.extend(f"{name} = []" for name, value in scene.items() if isinstance(value, list) and not value)
    for name, value in scene.items():
        lines.append("")
        if isinstance(value, list):
            for item in value:
                table(f"[[{name}]]", item)
                lines.append("")
        else:
            table(name, value)
    return "\n".join(lines).strip() + "\n"


# --- one scene in a worker ---------------------------------------------------------------------------

_FOLDER: Path | None = None


def _init(folder: str):
    global _FOLDER
    _FOLDER = Path(folder)
    os.environ.setdefault("GLPIPE_WORKERS", "1")


class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout("scene took longer than the time limit")


def _where(exc: BaseException) -> str:
    """file:line of the innermost frame inside glpipe (or the innermost at all)."""
    frames = traceback.extract_tb(exc.__traceback__)
    inside = [f for f in frames if "/glpipe/" in f.filename.replace(os.sep, "/")]
    f = (inside or frames or [None])[-1]
    if f is None:
        return "?"
    path = f.filename.replace(os.sep, "/")
    path = path[path.rfind("/glpipe/") + 1:] if "/glpipe/" in path else Path(path).name
    return f"{path}:{f.lineno}"


def _short(text: str, n: int = 140) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= n else text[:n - 3] + "..."


MODE_VARIABLE = "GLPIPE_FUZZ_MODE"  # how the worker processes learn --mode


def check(text: str, name: str, limit: float = 120.0) -> dict:
    """Render one scene's TOML both ways and compare it with its own tolerance: a dict with
    ``status`` "pass" | "fail" | "error" | "refused", the failed metrics, warnings and times."""
    import numpy as np  # noqa: F401

    from glpipe.compare import compare
    from glpipe.errors import SceneError
    from glpipe.render import render
    from glpipe.scene import parse_scene
    from glpipe.tolerances import DEFAULT

    out = {"name": name, "status": "pass", "metrics": [], "failures": [], "warnings": [], "seconds": {}}
    path = _FOLDER / f"{name}.toml"
    try:
        scene = parse_scene(text, path)
    except SceneError as exc:
        out.update(status="refused", error=_short(str(exc).replace(str(path), name)))
        return out
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(int(limit))
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            t0 = time.perf_counter()
            gpu = render(scene, backend="gpu")
            t1 = time.perf_counter()
            spec = None
            if os.environ.get(MODE_VARIABLE, "spec") == "spec":
                # the verdict `glpipe compare` gives by default: the spec's latitudes, pixel by pixel
                from glpipe.validate import spec_reference, subpixel_bits

                cpu, spec = spec_reference(scene, gpu, subpixel_bits())
            else:
                cpu = render(scene, backend="cpu")
            t2 = time.perf_counter()
            result = compare(cpu, gpu, DEFAULT.replace(**dict(scene.compare)), spec=spec)
            t3 = time.perf_counter()
        out["seconds"] = {"gpu": t1 - t0, "cpu": t2 - t1, "compare": t3 - t2}
        for w in caught:
            where = w.filename.replace(os.sep, "/")
            where = where[where.rfind("/glpipe/") + 1:] if "/glpipe/" in where else Path(where).name
            out["warnings"].append(f"{w.category.__name__} at {where}:{w.lineno}: {_short(w.message, 80)}")
        if not result.passed:
            out["status"] = "fail"
            out["failures"] = list(result.failures)
            out["metrics"] = _failed_metrics(result.failures)
            m = result.metrics()
            out["values"] = {k: m.get(k) for k in ("max_abs", "pixels_over_tol", "coverage_mismatch", "depth_max_abs")}
    except SceneError as exc:
        # bad input the loader let through: refused only when drawn, without the line it is on
        out.update(status="error", error=f"SceneError at render, {_where(exc)}: {_short(re.sub(r'^.*?[.]toml:? ', '', str(exc)), 100)}")
    except _Timeout as exc:
        out.update(status="error", error=f"Timeout at {_where(exc)}: {exc}")
    except Exception as exc:  # noqa: BLE001  every exception is a finding
        out.update(status="error", error=f"{type(exc).__name__} at {_where(exc)}: {_short(exc, 100)}")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return out


def _failed_metrics(failures) -> list[str]:
    names = []
    for f in failures:
        for pattern, name in (("pixels differ by more", "pixels_over_tol"), ("a pixel differs by", "max_abs"),
                              ("covered in one image", "coverage"), ("depth differs", "depth"), ("FLIP", "flip")):
            if pattern in f:
                names.append(name)
    return names or ["other"]


def _finding(res: dict) -> bool:
    return res["status"] in ("fail", "error") or bool(res["warnings"])


def _kind(res: dict) -> tuple:
    """What a finding is, for the reduction: it must stay the same kind while parts are removed."""
    if res["status"] == "error":
        return ("error", res["error"].split(":")[0])
    if res["status"] == "fail":
        return ("fail", res["metrics"][0])
    if res["warnings"]:
        return ("warning", res["warnings"][0])
    return (res["status"],)


def _parts(scene: dict) -> list[tuple]:
    """Every part of a scene that can be removed, as paths: list items first (from the last, so
    that removing one leaves the earlier paths valid), then tables, then keys."""
    items = [(name, k) for name in ("shapes", "objects", "lights") for k in reversed(range(len(scene.get(name, []))))]
    tables = [(name,) for name in ("environment", "clip", "lighting", "camera") if name in scene]
    fields = []
    for name, value in scene.items():
        for k, item in (enumerate(value) if isinstance(value, list) else [(None, value)]):
            if not isinstance(item, dict):
                continue
            for key, v in item.items():
                if (name, key) in (("render", "size"), ("shapes", "type"), ("compare", "radius")):
                    continue
                fields.append((name, k, key))
                if isinstance(v, dict):
                    fields += [(name, k, key, sub) for sub in v]
    return items + tables + fields


def _without(scene: dict, path: tuple):
    """A copy of ``scene`` without the part at ``path`` (None when it is no longer there)."""
    s = json.loads(json.dumps(scene))
    try:
        if len(path) == 1:
            del s[path[0]]
        elif len(path) == 2:
            del s[path[0]][path[1]]
            if not s[path[0]]:
                del s[path[0]]
        else:
            name, k, key, *sub = path
            target = s[name] if k is None else s[name][k]
            if sub:
                del target[key][sub[0]]
            else:
                del target[key]
    except (KeyError, IndexError, TypeError):
        return None
    return s


def reduce_scene(scene: dict, res: dict, name: str, budget: int = 60) -> tuple[dict, dict, int]:
    """Remove parts one at a time while the scene keeps failing the same way (at most ``budget``
    renders); returns (reduced scene, its result, renders spent)."""
    want = _kind(res)
    spent = 0
    changed = True
    while changed and spent < budget:
        changed = False
        for path in _parts(scene):
            if spent >= budget:
                break
            candidate = _without(scene, path)
            if candidate is None:
                continue
            spent += 1
            r = check(to_toml(candidate), f"{name}-reduce")
            if _finding(r) and _kind(r) == want:
                scene, res, changed = candidate, r, True
    return scene, res, spent


def features(scene: dict) -> list[str]:
    """The scene's features, coarse enough to be shared: which shape types and tables it has,
    which choices it makes and which keys it sets."""
    out = set()
    for name, value in scene.items():
        if name == "compare":
            continue
        items = value if isinstance(value, list) else [value]
        if isinstance(value, list) and not value:
            out.add(f"{name}=[]")
        for item in items:
            if not isinstance(item, dict):
                continue
            prefix = name
            if name == "shapes":
                prefix = f"shapes({item.get('type')})"
            if name == "objects" and "mesh" not in item:
                out.add(f"objects.mesh={keys.default('objects.mesh')}")
            for key, v in item.items():
                if name == "render" and key == "size":
                    continue
                if isinstance(v, dict):
                    for sub, sv in v.items():
                        out.add(_feature(f"{prefix}.{key}.{sub}", f"{name}.{key}.{sub}", sv))
                    if not v:
                        out.add(f"{prefix}.{key}")
                else:
                    out.add(_feature(f"{prefix}.{key}", f"{name}.{key}", v))
    return sorted(out)


def _feature(label: str, path: str, v) -> str:
    row = keys.KEYS.get(path)
    if row is not None and (row.type == "choice" or row.type == "bool"):
        return f"{label}={_value(v).strip(chr(34))}"
    if label.endswith(".mesh"):
        return f"{label}={v}"
    if path == "shapes.expression":
        return f"{label}={re.sub(r'-?[0-9.]+', 'c', str(v))}"
    return label


def signature(res: dict, reduced: dict) -> str:
    if res["status"] == "error":
        what = res["error"]
        what = re.sub(r"-?\d+(\.\d+)?(e-?\d+)?", "N", what.split(": ", 1)[0]) + ": " + re.sub(r"-?\d+(\.\d+)?(e[-+]?\d+)?", "N", what.split(": ", 1)[-1])
    elif res["status"] == "fail":
        what = "fail " + "+".join(sorted(set(res["metrics"])))
    else:
        what = re.sub(r"\b\d+\.\d+\b", "N", res["warnings"][0])
    return f"{what} | {' '.join(features(reduced)) or '(defaults)'}"


# --- the run ---------------------------------------------------------------------------------------------


def _affine(scene: dict) -> bool:
    return scene.get("render", {}).get("perspective_correct") is False


def _perspective(scene: dict) -> dict:
    s = json.loads(json.dumps(scene))
    del s["render"]["perspective_correct"]
    return s


# Deviations of the implementation that its baseline already names, with evidence: (reason, does
# the failing scene use the feature, the same scene without it). A failure is explained by one
# when the scene uses the feature and passes without it.
KNOWN_DEVIATIONS = [
    ("Mesa's clipper: noperspective varyings at clipped vertices are not linear in window space "
     "(baselines/mesa-22.3-*.txt, validation/affine_floor_crop and affine_near_eye)", _affine, _perspective),
]


def explain(scene: dict, res: dict, name: str) -> str | None:
    """The known deviation that explains a failing scene, or None."""
    if res["status"] != "fail":
        return None
    for reason, uses, without in KNOWN_DEVIATIONS:
        if uses(scene) and check(to_toml(without(scene)), f"{name}-explain")["status"] == "pass":
            return reason
    return None


def _one(args: tuple) -> dict:
    index, seed, reduce_budget = args
    scene, edges = make_scene(seed * 1_000_003 + index)
    name = f"fuzz_{seed}_{index:05d}"
    res = check(to_toml(scene), name)
    res.update(index=index, edges=edges, features=features(scene))
    if _finding(res) and not res["warnings"]:
        res["explained"] = explain(scene, res, name)
    if _finding(res) and reduce_budget:
        reduced, rres, spent = reduce_scene(scene, res, name, reduce_budget)
        res.update(reduced=reduced, reduced_result={k: rres.get(k) for k in ("status", "failures", "warnings", "error")},
                   reduce_renders=spent, signature=signature(rres, reduced))
    elif _finding(res):
        res.update(signature=signature(res, scene))
    res["scene"] = scene
    return res


def _write_volume(folder: Path) -> None:
    import numpy as np

    rng = np.random.default_rng(0)
    np.save(folder / VOLUME_FILE, rng.random((4, 5, 6, 3)).astype(np.float32))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=300)
    ap.add_argument("--mode", choices=("spec", "tolerance"), default="spec",
                    help="the verdict: spec (compare's default) or the scenes' tolerances")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", help="write every scene's result here")
    ap.add_argument("--keep", help="write each failing scene (and its reduced form) here as TOML")
    ap.add_argument("--reduce", type=int, default=60, help="renders spent reducing one failing scene (0: none)")
    args = ap.parse_args(argv)
    os.environ[MODE_VARIABLE] = args.mode  # the workers (forked or spawned) inherit it

    import tempfile

    work = Path(tempfile.mkdtemp(prefix="glpipe-fuzz-"))
    _write_volume(work)
    t0 = time.perf_counter()
    jobs = [(i, args.seed, args.reduce) for i in range(args.count)]
    results = []
    ctx = get_context("spawn")  # a fresh GL context per worker, none inherited
    with ProcessPoolExecutor(max_workers=max(1, args.jobs), mp_context=ctx, initializer=_init,
                             initargs=(str(work),)) as pool:
        for k, res in enumerate(pool.map(_one, jobs, chunksize=4), 1):
            results.append(res)
            if k % 50 == 0 or k == len(jobs):
                bad = sum(_finding(r) for r in results)
                print(f"  {k}/{len(jobs)} scenes, {bad} findings, {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    elapsed = time.perf_counter() - t0

    status = Counter(r["status"] for r in results)
    findings = [r for r in results if _finding(r)]
    groups: dict[str, list] = defaultdict(list)
    for r in findings:
        groups[r["signature"]].append(r)
    refused: dict[str, list] = defaultdict(list)
    for r in results:
        if r["status"] == "refused":
            refused[re.sub(r"fuzz_\d+_\d+:\d+: ", "", re.sub(r"got .*", "got ...", r["error"]))].append(r)

    explained = [r for r in findings if r.get("explained")]
    print(f"{len(results)} scenes in {elapsed:.0f} s (seed {args.seed}, {args.jobs} jobs): "
          f"{status['pass']} pass, {status['fail']} fail ({len(explained)} explained by a known deviation, "
          f"{len(findings) - len(explained)} unexplained findings), {status['error']} error, "
          f"{status['refused']} refused at load, {sum(bool(r['warnings']) for r in results)} with warnings")
    if groups:
        print(f"\n{'count':>5}  {'scenes':<24}  root-cause signature (what failed | features of the reduced scene)")
        for sig, rs in sorted(groups.items(), key=lambda kv: -len(kv[1])):
            names = ", ".join(str(r["index"]) for r in rs[:4]) + (" ..." if len(rs) > 4 else "")
            print(f"{len(rs):>5}  {names:<24}  {sig}")
            for reason in sorted({r["explained"] for r in rs if r.get("explained")}):
                print(f"{'':>5}  {'':<24}  explained: {reason}")
    if refused:
        print("\nrefused at load (the loader's rules; not findings):")
        for msg, rs in sorted(refused.items(), key=lambda kv: -len(kv[1])):
            print(f"{len(rs):>5}  {_short(msg, 150)}")
    all_warnings = Counter(w for r in results for w in r["warnings"])
    if all_warnings:
        print("\nwarnings printed while rendering or comparing:")
        for w, n in all_warnings.most_common():
            print(f"{n:>5}  {w}")

    if args.keep:
        keep = Path(args.keep)
        keep.mkdir(parents=True, exist_ok=True)
        if any(VOLUME_FILE in json.dumps(r["scene"]) for r in findings):
            _write_volume(keep)
        for r in findings:
            name = f"fuzz_{args.seed}_{r['index']:05d}"
            why = r.get("error") or "; ".join(r["failures"]) or r["warnings"][0]
            (keep / f"{name}.toml").write_text(to_toml(r["scene"], f"glpipe fuzz seed {args.seed} scene {r['index']}: {why}"))
            if "reduced" in r:
                (keep / f"{name}.reduced.toml").write_text(to_toml(r["reduced"], f"reduced: {r['signature']}"))
        print(f"\n{len(findings)} failing scenes written to {keep}/ (glpipe compare {keep}/NAME.toml)")
    if args.json:
        Path(args.json).write_text(json.dumps({"seed": args.seed, "count": args.count, "seconds": elapsed,
                                               "status": status, "groups": {k: [r["index"] for r in v] for k, v in groups.items()},
                                               "scenes": results}, indent=1, default=str))
    return 1 if len(findings) > len(explained) else 0


if __name__ == "__main__":
    sys.exit(main())
