"""Seeded random scenes from every key glpipe/keys.py declares: the generator ``glpipe fuzz``
and ``benchmarks/fuzz_scenes.py`` share.

A scene is built from the key rows: every row of a table is given (or left out) with a random
value inside its declared range or choices, objects from the built-in primitives, textures and
cube maps, random lights, and shapes of every type with the keys that apply to them. Sizes are
small (48x40 to 96x72) so a scene takes well under a second on the CPU. ``make_scene(seed)``
gives the scene as TOML tables, ``to_toml`` its text; scene ``index`` of a run with seed ``S``
is ``make_scene(scene_seed(S, index))``, named ``scene_name(S, index)``.
"""
from __future__ import annotations

import json
import math
import random
from pathlib import Path

from . import keys  # the standard library only: cheap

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


# --- a run's scenes ---------------------------------------------------------------------------------


def scene_seed(seed: int, index: int) -> int:
    """The generator seed of scene ``index`` of a run seeded ``seed``."""
    return seed * 1_000_003 + index


def scene_name(seed: int, index: int) -> str:
    return f"fuzz_{seed}_{index:05d}"


def _write_volume(folder: Path) -> None:
    """The volume texture the scenes may name (VOLUME_FILE), written into ``folder``."""
    import numpy as np

    rng = np.random.default_rng(0)
    np.save(folder / VOLUME_FILE, rng.random((4, 5, 6, 3)).astype(np.float32))
