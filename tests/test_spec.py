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


# --- bounds found by fuzzing in spec mode -------------------------------------------------------

def test_transform_depth_error_bounds_every_float32_evaluation_order():
    """The depth bound of a vertex holds for float32 dot products summed in any order, with or
    without fused multiply-adds, and is far tighter than a per-scene threshold."""
    from glpipe import camera
    from glpipe.spec import transform_depth_error

    rng = np.random.default_rng(3)
    view = camera.view_matrix((30.0, 21.0, -14.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    for near, far in ((0.1, 100.0), (0.97, 9.7e8)):
        mvp = (camera.perspective_matrix(50.0, 1.3, near, far) @ view).astype(np.float32)
        points = rng.uniform(-3, 3, (400, 3)).astype(np.float32)
        v = np.concatenate([points, np.ones((len(points), 1), np.float32)], axis=1)
        results = []
        for order in ((0, 1, 2, 3), (3, 2, 1, 0), (1, 3, 0, 2)):
            for fused in (False, True):
                row = []
                for r in (2, 3):
                    acc = np.zeros(len(v), np.float32)
                    for j in order:
                        product = mvp[r, j].astype(np.float64) * v[:, j]
                        acc = (acc + product).astype(np.float32) if fused else acc + (mvp[r, j] * v[:, j]).astype(np.float32)
                    row.append(acc)
                z_w = (row[0] / row[1]) * np.float32(0.5) + np.float32(0.5)
                results.append(z_w.astype(np.float64))
        spread = np.max(results, axis=0) - np.min(results, axis=0)
        bound = transform_depth_error(mvp, points)
        assert (spread <= bound).all()
        assert spread.max() > 0  # the orders do round differently
        assert np.median(bound) < 64 * 2.0 ** -24 * (1 if far < 1e3 else 8)


def test_a_far_depth_range_is_judged_by_the_transforms_rounding(gpu):
    """far / near = 1e9: window z of a small far-off sphere is many buffer units off between
    float32 evaluations (found by the fuzzer); a polygon offset of 64 units still fails."""
    from conftest import scene_from

    scene = scene_from("""
[render]
size = [48, 40]
[camera]
eye = [3.0, 2.0, 4.0]
near = 0.974
far = 974197280.7
[[objects]]
mesh = "icosphere"
translate = [0.4, -0.2, 0.1]
""")
    the_plan = planning.plan(scene)
    assert spec_result(gpu, the_plan).passed
    bug = spec_result(gpu, the_plan, mutated(the_plan, lambda d: with_state(d, polygon_offset=(0.0, 64.0))))
    assert not bug.passed and bug.spec.failing["depth"] > 0


def test_a_dynamic_reflection_is_judged_given_the_faces_the_gpu_drew(gpu):
    """Each face of a dynamic cube map is judged as a picture of its own, and the frame as the
    reference draws it sampling the GPU's faces; a bug in the faces' draws fails at its face."""
    from glpipe.validate import spec_reference, subpixel_bits

    scene = glpipe.load_scene("dynamic_reflection").with_size((64, 48))
    the_plan = planning.plan(scene)
    faces = the_plan.offscreen
    assert len(faces) == 6
    tested = gpu.execute(the_plan)
    reference, spec = spec_reference(the_plan, tested, subpixel_bits())
    result = compare(reference, tested, spec=spec)
    assert result.passed, result.failures
    assert set(result.spec.inputs) == set(faces)
    assert set(result.metrics()["spec"]["inputs"]) == set(faces)

    # the mirror of the reference shows the GPU's faces: a face drawn wrong changes the reference's mirror too
    def cull_front(d):
        return with_state(d, cull=dataclasses.replace(d.state.cull, enabled=True, face="front"))

    passes = tuple(dataclasses.replace(p, draws=tuple(cull_front(d) for d in p.draws)) if p.target in faces else p
                   for p in the_plan.passes)
    broken = gpu.execute(dataclasses.replace(the_plan, passes=passes))
    reference, spec = spec_reference(the_plan, broken, subpixel_bits())
    result = compare(reference, broken, spec=spec)
    assert not result.passed
    failing_faces = [t for t, v in result.spec.inputs.items() if not v.passed]
    assert failing_faces and all(f"{t}: " in " ".join(result.failures) for t in failing_faces)


def test_a_curve_a_pixel_over_may_show_under_a_line_left_out(gpu):
    """A circle (an implicit curve, which may sit a pixel over) crossed by a parametric line: the
    GPU may leave a line pixel out and show the circle there, a pixel from where the reference drew
    it (found by the fuzzer); leaving the line out altogether still fails.

    The GPU's circle pixel beside one the reference's line covers is not accepted: a rule for it
    let two planted curve bugs (distance curves a pixel wide, curves from pixel corners) through in
    the shipped scenes, where lines run along curves."""
    from conftest import scene_from

    scene = scene_from("""
[render]
size = [70, 54]
[[shapes]]
type = "circle"
center = [51, 6]
radius = 33
color = [0.742, 0.422, 0.082, 1.0]
[[shapes]]
type = "parametric"
expression_x = "0.06 * t * cos(t)"
expression_y = "0.13 * t * sin(t)"
t_range = [0.0, 9.83]
color = [0.567, 0.074, 0.098, 1.0]
""")
    the_plan = planning.plan(scene)
    result = spec_result(gpu, the_plan)
    assert result.spec.failing["line"] == 0 and result.spec.failing["curve"] + result.spec.failing["color"] <= 1, result.failures
    no_line = mutated(the_plan, lambda d: dataclasses.replace(d, geometry=dataclasses.replace(
        d.geometry, attributes={"a_pixel": d.geometry.attributes["a_pixel"] + np.float32(1000.0)}))
        if d.shape is not None and d.shape.type == "parametric" else d)
    bug = spec_result(gpu, the_plan, no_line)
    assert not bug.passed and bug.spec.failing["line"] > 0


FOUND = ROOT / "tests" / "fuzz_found"


def _without(evidence, name):
    """The evidence with one of its latitudes taken away."""
    old = getattr(evidence, name)
    # a layer of colours holds -1 where it has none; behind (uint8) is then transparent black
    if isinstance(old, list):
        setattr(evidence, name, [])
        return
    setattr(evidence, name, None if callable(old) else (np.zeros_like(old) if old.dtype.kind in "bu" else np.full_like(old, -1)))


@pytest.mark.parametrize("name,hooks,stage", [("undefined", ["undefined"], None),
                                               ("curve_behind", ["curve_behind", "below_shapes"], "line"),
                                               ("sky_corners", ["sky_corners"], None),
                                               ("clipped_curve", ["clipped_curve"], None),
                                               ("curve_under_line", ["curve_color"], None),
                                               ("undefined_blended", ["undefined", "nudged_blend"], None),
                                               ("polygon_fan_edge", ["behind"], "coverage"),
                                               ("nudged_blend", ["nudged_blend"], None),
                                               ("mirror_corner", ["mirror_corners"], None),
                                               ("curve_over_line", ["below_shapes"], "curve"),
                                               ("polygon_edge_border", ["surfaces"], None),
                                               ("partition_boundary", ["curve_color"], "line"),
                                               ("line_over_undefined", ["undefined"], "line"),
                                               ("curve_under_curve", ["earlier_curves"], None),
                                               ("line_under_polygon", ["surfaces"], "line"),
                                               ("curves_cross", ["below_shapes"], "curve")])
def test_scenes_the_fuzzer_found_pass_by_their_latitude_and_fail_without_it(gpu, name, hooks, stage):
    """Each scene failed spec mode on llvmpipe until its latitude was added: a bump map over
    zero-area texture coordinates normalizes a zero vector (undefined, any colour); a curve left
    out under a line left out shows what lay behind both (its line pixel; ``stage``: the bound
    judged, None for the whole verdict); a sky ray at a cube corner takes the implementation's
    corner texel; a circle a pixel over shows just inside the [clip] window, beside a pixel of the
    reference's circle that the window cut away; a circle a pixel over shows beside the reference's
    circle pixel that a later polyline covers; a transparent triangle whose normals cancel blends
    an undefined colour (a zero normal nudged has a direction: the nudge explains it too); a self-intersecting polygon leaves out a pixel on an edge of its
    winding-number fan, inside its outline, showing what was under it; a transparent box whose
    faces lie on its solid checker's cell boundaries takes either cell in each blended layer; a
    mirror's lookup into a tiny dynamic cube map takes the implementation's corner texel; a circle
    left out over a parametric curve left out shows the sphere below both; a polygon covers a
    band pixel at the image border where no neighbour in the reference shows it; two lines left
    out over a partition show its boundary a pixel over; a line left out over a surface whose
    shader gave NaN shows the GPU's value of it; a circle a pixel over shows beside the reference's
    circle pixel that a later curve covers; a later polygon covers a line's pixel in its edge band;
    where two circles cross, the GPU leaves both out."""
    from glpipe.validate import spec_reference, subpixel_bits

    scene = glpipe.load_scene(FOUND / f"{name}.toml")
    tested = gpu.render(scene)
    reference, spec = spec_reference(scene, tested, subpixel_bits())

    def judged(result):
        return result.passed if stage is None else result.spec.failing[stage] == 0

    assert judged(compare(reference, tested, spec=spec))
    for hook in hooks:
        _without(spec[0], hook)
    assert not judged(compare(reference, tested, spec=spec))


def test_a_sliver_seen_edge_on_takes_its_depth_bound_from_its_own_plane(gpu):
    """An icosahedron seen edge-on from a mirror's centre (found by the fuzzer in a dynamic cube
    map's face): one pixel per row, so no neighbour on the same triangle gives the depth slope;
    the triangle's plane does. The bound stays finite: depth moved by 0.05 still fails."""
    from glpipe.spec import verdict
    from glpipe.validate import subpixel_bits

    the_plan = planning.plan(glpipe.load_scene(FOUND / "sliver_depth.toml")).target_plan("objects[0].face2")
    tested = gpu.execute(the_plan)
    evidence = Evidence(tuple(the_plan.size))
    reference = execute(the_plan, evidence)
    assert verdict(reference, tested, evidence, subpixel_bits()).passed
    moved = dataclasses.replace(tested, depth=np.where(tested.depth < 1, tested.depth - 0.05, 1.0).astype(tested.depth.dtype))
    assert verdict(reference, moved, evidence, subpixel_bits()).failing["depth"] > 0
    evidence.depth_slope = None
    assert verdict(reference, tested, evidence, subpixel_bits()).failing["depth"] > 0


def test_a_step_in_a_varying_may_go_either_way_within_its_precision(gpu):
    """A solid checker whose cell boundary runs through a face (found by the fuzzer in a dynamic
    cube map's face): the GPU streaks where the varying is within rounding of the step; a checker
    of twice the scale still fails."""
    from glpipe.spec import verdict
    from glpipe.validate import subpixel_bits

    the_plan = planning.plan(glpipe.load_scene(FOUND / "nudged.toml")).target_plan("objects[0].face1")
    tested = gpu.execute(the_plan)
    evidence = Evidence(tuple(the_plan.size))
    reference = execute(the_plan, evidence)
    assert verdict(reference, tested, evidence, subpixel_bits()).passed
    evidence.nudged = None
    assert not verdict(reference, tested, evidence, subpixel_bits()).passed
    doubled = mutated(the_plan, lambda d: dataclasses.replace(d, uniforms={
        **d.uniforms, "u_solid_scale": np.float32(2.0 * d.uniforms["u_solid_scale"])}) if "u_solid_scale" in d.uniforms else d)
    bug = spec_result(gpu, the_plan, doubled)
    assert not bug.passed and bug.spec.failing["color"] > 0


@pytest.mark.parametrize("second_faces,accepted", [([[0, 2, 1]], True), ([[0, 1, 2]], False)])
def test_a_tie_between_two_primitives_may_go_either_way(gpu, second_faces, accepted):
    """Two coplanar triangles, red then green: which wins GL_LESS depends on rounding when the
    second lists its vertices in another order (a GPU whose second draw wins is accepted), not
    when it repeats the first's order (invariance: equal depths, the first wins)."""
    from conftest import scene_from

    scene = scene_from(f"""
[render]
size = [40, 32]
cull = "none"
[camera]
eye = [0.3, 0.4, 3.0]
[[objects]]
mesh = "triangles"
params = {{ positions = [[-1.0, -0.8, 0.0], [1.0, -0.6, 0.2], [0.1, 0.9, -0.3]], faces = [[0, 1, 2]] }}
material = {{ diffuse = [0.9, 0.1, 0.1], specular = [0.0, 0.0, 0.0] }}
[[objects]]
mesh = "triangles"
params = {{ positions = [[-1.0, -0.8, 0.0], [1.0, -0.6, 0.2], [0.1, 0.9, -0.3]], faces = {second_faces} }}
material = {{ diffuse = [0.1, 0.9, 0.1], specular = [0.0, 0.0, 0.0] }}
""")
    the_plan = planning.plan(scene)
    green_wins = mutated(the_plan, lambda d: with_state(d, depth=dataclasses.replace(d.state.depth, func="lequal"))
                         if d.label == "objects[1]" else d)
    result = spec_result(gpu, the_plan, green_wins)
    assert result.max_abs > 100  # the green triangle shows on the GPU
    assert result.passed == accepted, result.failures
