"""Every shipped scene through both backends: coverage exact, colour within a step, depth within 1e-5."""
from __future__ import annotations

import numpy as np
import pytest

import glpipe
from conftest import SCENES, run_cli, scene_from

SCENE_FILES = sorted(SCENES.glob("*.toml"))


def untextured(path) -> bool:
    """No sampled texture: image maps, volumes, cube maps (procedural solid textures are computed)."""
    scene = glpipe.load_scene(path)
    if scene.environment.cubemap is not None or scene.shapes:
        return False  # shapes: GL's line rule and sign changes differ within a pixel (test_shapes.py)
    return not any(o.material.texture or o.material.specular_map or o.material.bump_map or o.material.volume
                   or o.material.reflectivity > 0 for o in scene.objects)


# texture sampling may differ within the spec's latitude (LOD, filter weights): those scenes are
# judged by their own [compare] tolerance in test_validation.py; the rest must agree to one step
LIGHTING_SCENES = [p for p in SCENE_FILES if untextured(p)]


def agreement(gpu, cpu):
    diff = np.abs(gpu.color.astype(int) - cpu.color.astype(int)).max(axis=-1)
    both = gpu.coverage & cpu.coverage
    return {
        "coverage_mismatch": int((gpu.coverage != cpu.coverage).sum()),
        "within_1": float((diff <= 1).mean()),
        "max_abs": int(diff.max()),
        "depth_max_abs": float(np.abs(gpu.depth - cpu.depth)[both].max()) if both.any() else 0.0,
    }


@pytest.mark.parametrize("path", LIGHTING_SCENES, ids=[p.stem for p in LIGHTING_SCENES])
def test_scene_agrees(gpu, path):
    scene = glpipe.load_scene(path)
    g = gpu.render(scene)
    c = glpipe.render(scene, backend="cpu")
    assert c.color.shape == g.color.shape and c.color.dtype == np.uint8
    assert c.depth.dtype == np.float32
    a = agreement(g, c)
    assert a["coverage_mismatch"] == 0, a
    assert a["within_1"] >= 0.999, a
    assert a["max_abs"] <= 3, a
    assert a["depth_max_abs"] <= 1e-5, a
    assert (c.depth[~c.coverage] == 1.0).all()


CAMERA_INSIDE = """
[render]
size = [64, 48]
cull = "{cull}"
[camera]
eye = [0.2, 0.1, 0.3]
target = [1.0, 0.3, -1.0]
near = 0.05
[[lights]]
position = [0.0, 0.0, 0.0]
[[objects]]
mesh = "box"
params = {{ size = [3.0, 2.0, 4.0] }}
[objects.material]
diffuse = [0.7, 0.6, 0.5]
[[objects]]
mesh = "icosphere"
translate = [0.6, 0.0, -0.6]
scale = 0.4
"""


@pytest.mark.parametrize("cull", ["front", "none"])
def test_near_plane_clipping_scene(gpu, cull):
    """The eye inside a box: most of its triangles cross the near plane or lie behind the eye."""
    scene = scene_from(CAMERA_INSIDE.format(cull=cull))
    g, c = gpu.render(scene), glpipe.render(scene, backend="cpu")
    a = agreement(g, c)
    assert g.coverage.mean() > 0.9
    assert a["coverage_mismatch"] == 0, a
    assert a["within_1"] >= 0.995 and a["depth_max_abs"] <= 1e-5, a


def test_orthographic_and_every_shading_mode(gpu):
    text = """
[render]
size = [48, 48]
[camera]
eye = [2.0, 1.0, 3.0]
projection = "orthographic"
ortho_height = 3.0
[lighting]
attenuation = "inverse_square"
[[lights]]
position = [1.5, 2.0, 2.0]
color = [3.0, 3.0, 3.0]
[[objects]]
mesh = "torus"
shading = "{shading}"
"""
    for shading in ("flat", "gouraud", "phong"):
        scene = scene_from(text.format(shading=shading))
        a = agreement(gpu.render(scene), glpipe.render(scene, backend="cpu"))
        assert a["coverage_mismatch"] == 0 and a["max_abs"] <= 1, (shading, a)


def test_cpu_is_deterministic():
    scene = glpipe.load_scene(SCENES / "showcase.toml").with_size((96, 54))
    first = glpipe.render(scene, backend="cpu")
    second = glpipe.render(scene, backend="cpu")
    assert first.color.tobytes() == second.color.tobytes()
    assert first.depth.tobytes() == second.depth.tobytes()


def test_cli_cpu_backend(tmp_path):
    out, depth = tmp_path / "cpu.png", tmp_path / "cpu.npy"
    result = run_cli("render", "phong_sphere", "-o", out, "--backend", "cpu", "--size", "32x24", "--depth-out", depth)
    assert result.returncode == 0, result.stderr
    d = np.load(depth)
    assert d.shape == (24, 32) and d.min() < 1.0 and d[0, 0] == 1.0


def test_affine_interpolation_option_differs_only_inside():
    """Screen-space affine interpolation agrees at the vertices and differs inside a slanted triangle."""
    from glpipe.cpu import interpolation, raster
    from glpipe.cpu.state import RasterState, Viewport

    # one triangle receding in depth (w from 1 to 4) carrying the value w itself
    clip = np.array([[[-0.9, -0.9, 0, 1], [3.6, -3.6, 0, 4], [-3.6, 3.6, 0, 4]]], dtype=np.float32)
    window = raster.viewport_transform(clip.reshape(-1, 4), Viewport(0, 0, 32, 32)).reshape(-1, 3, 3)
    tris = raster.setup_triangles(window, RasterState())
    values = clip[:, :, 3:4]
    f = next(raster.rasterize(tris, (32, 32)))
    correct = interpolation.setup(tris.window, values, clip[:, :, 3], True).at(f.triangle, f.x, f.y)[:, 0]
    affine = interpolation.setup(tris.window, values, clip[:, :, 3], False).at(f.triangle, f.x, f.y)[:, 0]
    # perspective-correct interpolation of w gives 1 / (interpolated 1/w): below the affine blend
    assert (correct <= affine + 1e-4).all() and (affine - correct).max() > 0.5
