"""compare --mode spec: what the OpenGL spec permits, and nothing else.

Measured as a validator: correct implementations (llvmpipe, softpipe) pass beyond their
baselines of real deviations, and planted bugs — a plan executed on the GPU with one piece of
state wrong — fail, each at the stage whose bound it breaks.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os

import numpy as np
import pytest

import glpipe
from glpipe import plan as planning
from glpipe.compare import compare
from glpipe.cpu.pipeline import execute
from glpipe.spec import Evidence, _l1_to_segment, band_width, lod_bounds, nearest_segment, segment_distance
from conftest import ROOT, SCENES, run_cli

VALIDATION = SCENES / "validation"


def spec_result(gpu, the_plan, test_plan=None):
    """The spec verdict of the GPU executing ``test_plan`` (default: the same plan) against the
    reference's render of ``the_plan``."""
    evidence = Evidence(tuple(the_plan.size))
    reference = execute(the_plan, evidence)
    bits = gpu.context.ctx.info["GL_SUBPIXEL_BITS"]
    return compare(reference, gpu.execute(test_plan or the_plan), spec=(evidence, bits))


def mutated(the_plan, change):
    """The plan with ``change(draw) -> draw`` applied to every draw of its FRAME passes."""
    passes = tuple(dataclasses.replace(p, draws=tuple(change(d) for d in p.draws)) if p.target == planning.FRAME else p
                   for p in the_plan.passes)
    return dataclasses.replace(the_plan, passes=passes)


def with_state(draw, **changes):
    return dataclasses.replace(draw, state=dataclasses.replace(draw.state, **changes))


def test_segment_distances_match_brute_force():
    rng = np.random.default_rng(5)
    a, b = rng.uniform(0, 20, (200, 2)), rng.uniform(0, 20, (200, 2))
    points = rng.uniform(0, 20, (200, 2))
    t = np.linspace(0, 1, 4001)[None, :, None]
    along = a[:, None] + t * (b - a)[:, None]
    assert np.allclose(_l1_to_segment(points, a, b), np.abs(along - points[:, None]).sum(axis=2).min(axis=1), atol=1e-2)
    # the binned search finds the same nearest distance as testing every segment
    segments = np.stack([a, b], axis=1) * 3
    pixels = rng.integers(0, 64 * 64, 300)
    got = nearest_segment(pixels, 64, [segments], 4.0)
    centres = np.stack([pixels % 64 + 0.5, pixels // 64 + 0.5], axis=1)
    every = np.stack([segment_distance(np.repeat(c[None], len(segments), 0), segments[:, 0], segments[:, 1])
                      for c in centres])
    d = every.min(axis=1)
    assert (d <= 4.0).sum() > 50
    assert np.allclose(got[d <= 4.0], d[d <= 4.0]) and np.isinf(got[d > 4.0]).all()


def test_band_width_and_lod_interval_follow_the_spec():
    assert math.isclose(band_width(8), math.sqrt(2) * 2 / 256, abs_tol=2e-4)
    assert band_width(4) > band_width(8)
    # minified along one axis only (m_v = 0): rho is exact, the interval a single lambda
    lo, hi = lod_bounds(type("T", (), {"size": (64, 64)}), np.array([[1 / 16, 0.0]]), np.array([[0.0, 1 / 64]]))
    assert lo[0] == pytest.approx(2.0) and hi[0] == pytest.approx(math.log2(4 + 1))
    lo, hi = lod_bounds(type("T", (), {"size": (64, 64)}), np.array([[1 / 16, 0.0]]), np.array([[0.0, 0.0]]))
    assert lo[0] == hi[0] == pytest.approx(2.0)


def test_correct_gpu_passes_spec_mode(gpu):
    for name in ("phong_sphere", "texture_perspective", "transparency", "polygons_and_curves", "bsp_painter"):
        scene = glpipe.load_scene(name)
        result = spec_result(gpu, planning.plan(scene))
        assert result.passed, (name, result.failures)
        assert result.metrics()["mode"] == "spec"


PLANTED = [
    # (scene, what goes wrong on the GPU, the stage that must catch it)
    ("texture_perspective", "mipmap levels picked nearest, not blended",
     lambda d: dataclasses.replace(d, textures=tuple(dataclasses.replace(
         b, sampler=dataclasses.replace(b.sampler, min_filter="linear_mipmap_nearest")) for b in d.textures)), "texture"),
    ("transparency", "destination alpha blended with ONE",
     lambda d: with_state(d, blend=dataclasses.replace(d.state.blend, dst_rgb="one")) if d.state.blend.enabled else d,
     "color"),
    ("phong_sphere", "front faces culled",
     lambda d: with_state(d, cull=dataclasses.replace(d.state.cull, enabled=True, face="front")), "depth"),
    # a line may lie a unit off the diamond-exit rule's fragments (14.5.1): two units are a bug
    ("lines_and_circles", "lines shifted two pixels",
     lambda d: dataclasses.replace(d, geometry=dataclasses.replace(
         d.geometry, attributes={"a_pixel": d.geometry.attributes["a_pixel"] + np.float32([0.0, 2.0])}))
     if d.geometry.mode == "lines" else d, "line"),
    ("polygons_and_curves", "polygons shifted half a pixel",
     lambda d: dataclasses.replace(d, geometry=dataclasses.replace(
         d.geometry, attributes={"a_pixel": d.geometry.attributes["a_pixel"] + np.float32(0.5)}))
     if d.shape is not None and d.shape.type == "polygon" and d.prepass is None else d, "coverage"),
    ("bsp_zbuffer", "depth test GREATER",
     lambda d: with_state(d, depth=dataclasses.replace(d.state.depth, func="greater")) if d.state.depth.test else d,
     "coverage"),
]


@pytest.mark.parametrize("scene_name,bug,change,stage", PLANTED, ids=[p[1] for p in PLANTED])
def test_planted_bugs_fail_at_their_stage(gpu, scene_name, bug, change, stage):
    the_plan = planning.plan(glpipe.load_scene(scene_name))
    result = spec_result(gpu, the_plan, mutated(the_plan, change))
    assert not result.passed, bug
    assert result.spec.failing[stage] > 0, (bug, result.spec.failing)
    # the composite shows the failing pixels in a panel of their own
    from glpipe.report import panels

    assert panels(result)[-1][0].startswith("spec: ")


def _mesa(env=None):
    info = json.loads(run_cli("info", "--json", env=env).stdout)
    return info["renderer"], info["version"]


@pytest.mark.parametrize("driver", ["llvmpipe", "softpipe"])
def test_both_software_rasterizers_pass_beyond_their_baselines(tmp_path, driver):
    env = {"GALLIUM_DRIVER": driver}
    renderer, version = _mesa(env)
    if not renderer.startswith(driver) or "Mesa 22.3" not in version:
        pytest.skip(f"the baselines are Mesa 22.3's; this is {renderer}, {version}")
    scenes = sorted(str(p) for p in SCENES.glob("*.toml")) + sorted(str(p) for p in VALIDATION.glob("*.toml"))
    baseline = ROOT / "baselines" / f"mesa-22.3-{driver}.txt"
    out = tmp_path / "m.json"
    result = run_cli("compare", *scenes, "--expect", baseline, "--json", out, env=env)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr
    data = json.loads(out.read_text())
    assert data["mode"] == "spec" and not data["unexpected_failures"] and not data["unexpected_passes"]
    listed = [line.split("#")[0].strip() for line in baseline.read_text().splitlines() if line.split("#")[0].strip()]
    expected = [name for name, m in data["scenes"].items() if m["expected_failure"]]
    assert len(expected) == len(listed) and all(not data["scenes"][n]["passed"] for n in expected)


def test_expected_failures_file_semantics(tmp_path):
    passing = SCENES / "phong_sphere.toml"
    baseline = tmp_path / "base.txt"
    baseline.write_text("phong_sphere  # listed, but it passes\n")
    result = run_cli("compare", passing, "--size", "48x40", "--expect", baseline, "--json", tmp_path / "m.json")
    assert result.returncode == 1 and "unexpected pass" in result.stderr
    assert json.loads((tmp_path / "m.json").read_text())["unexpected_passes"] == [str(passing)]
    baseline.write_text("# nothing expected\n")
    assert run_cli("compare", passing, "--size", "48x40", "--expect", baseline).returncode == 0
    baseline.write_text("two names  # not one\n")
    bad = run_cli("compare", passing, "--expect", baseline)
    assert bad.returncode == 2 and "base.txt:1" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
