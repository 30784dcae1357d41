"""One plan, two executors: both backends execute the same draws, and no draw inherits state."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import glpipe
from glpipe import plan as planning
from glpipe.cpu import pipeline
from conftest import SCENES, scene_from

# three squares seen from above, side by side: each binds a different texture, filter, wrap and
# unit (colour texture on 0, specular map on 1, bump map on 2)
TEXTURED_ROW = """
[render]
size = [96, 40]
cull = "none"
[camera]
eye = [0.0, 5.0, 0.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
projection = "orthographic"
ortho_height = 1.0
[lighting]
ambient = [0.3, 0.3, 0.3]
[[lights]]
type = "point"
position = [0.3, 2.0, 0.4]
[[objects]]
mesh = "plane"
params = { size = [0.7, 0.7] }
translate = [-0.8, 0.0, 0.0]
[objects.material]
texture = "checker"
texture_filter = "mipmap"
texture_wrap = "repeat"
uv_scale = 5.0
[[objects]]
mesh = "plane"
params = { size = [0.7, 0.7] }
[objects.material]
specular_map = "uv_grid"
texture_filter = "nearest"
texture_wrap = "clamp"
uv_scale = [1.6, 0.7]
shininess = 4.0
specular = [1.0, 1.0, 1.0]
[[objects]]
mesh = "plane"
params = { size = [0.7, 0.7] }
translate = [0.8, 0.0, 0.0]
[objects.material]
texture = "uv_grid"
texture_filter = "linear"
texture_wrap = "mirror"
uv_scale = 2.5
bump_map = "checker"
bump_scale = 0.5
"""


def executors(gpu):
    return {"gpu": gpu.execute, "cpu": pipeline.execute}


def with_draws(the_plan, draws):
    """The plan with its opaque pass holding ``draws`` instead."""
    passes = tuple(dataclasses.replace(p, draws=tuple(draws)) if p.name == "opaque" else p for p in the_plan.passes)
    return dataclasses.replace(the_plan, passes=passes)


@pytest.mark.parametrize("backend", ["gpu", "cpu"])
def test_each_draw_is_the_same_whatever_came_before(gpu, backend):
    """Draws that bind different textures, samplers and units, in either order or alone, give
    each object the same pixels: nothing is inherited from the draw before."""
    execute = executors(gpu)[backend]
    the_plan = planning.plan(scene_from(TEXTURED_ROW))
    draws = next(p for p in the_plan.passes if p.name == "opaque").draws
    units = [sorted(b.unit for b in d.textures) for d in draws]
    assert units == [[0], [1], [0, 2]]
    assert len({b.sampler for d in draws for b in d.textures}) == 3
    together = execute(the_plan)
    assert np.array_equal(execute(with_draws(the_plan, draws[::-1])).color, together.color)
    covered = 0
    for k, d in enumerate(draws):
        # alone, then after each of the others (which leaves its own state behind)
        for before in [()] + [(o,) for o in draws if o is not d]:
            alone = execute(with_draws(the_plan, (*before, d)))
            others = execute(with_draws(the_plan, before)).coverage if before else np.zeros_like(alone.coverage)
            mine = alone.coverage & ~others
            assert mine.sum() > 300, (k, before)
            assert np.array_equal(alone.color[mine], together.color[mine]), (backend, d.label, [o.label for o in before])
            covered += mine.sum()
    assert covered > 2000


def test_both_backends_agree_on_the_textured_row(gpu):
    scene = scene_from(TEXTURED_ROW)
    g, c = gpu.render(scene), glpipe.render(scene, backend="cpu")
    assert np.array_equal(g.coverage, c.coverage)
    diff = np.abs(g.color.astype(int) - c.color.astype(int)).max(axis=2)
    assert (diff > 2).sum() <= 0.01 * g.coverage.sum()


def floor_textured(scene):
    """The scene with its first object's material taking the mipmapped checker texture."""
    floor = scene.objects[0]
    material = dataclasses.replace(floor.material, texture="checker", texture_filter="mipmap", uv_scale=(4.0, 4.0))
    return dataclasses.replace(scene, objects=(dataclasses.replace(floor, material=material), *scene.objects[1:]))


def test_abuffer_with_a_mipmapped_texture_in_the_scene(gpu):
    """Depth peeling's layers are read on unit 0 right after a mipmapped texture was: they must
    not be sampled through its sampler (incomplete: the glass would vanish)."""
    scene = floor_textured(glpipe.load_scene(SCENES / "abuffer.toml"))
    opaque_only = dataclasses.replace(scene, objects=scene.objects[:1])
    g, c = gpu.render(scene), glpipe.render(scene, backend="cpu")
    glass = np.abs(g.color.astype(int) - gpu.render(opaque_only).color.astype(int)).max(axis=2) > 20
    assert glass.sum() > 0.2 * glass.size  # the panes show on the GPU
    diff = np.abs(g.color.astype(int) - c.color.astype(int)).max(axis=2)
    assert (diff > 3).sum() <= 0.002 * diff.size


def test_self_intersecting_polygon_with_a_mipmapped_texture_in_the_scene(gpu):
    """The winding numbers are read on unit 0 after a mipmapped texture: the fill stays."""
    angles = np.pi / 2 + np.arange(5) * 4 * np.pi / 5
    star = np.stack([40 + 30 * np.cos(angles), 40 + 30 * np.sin(angles)], axis=1)
    points = ", ".join(f"[{x:.4f}, {y:.4f}]" for x, y in star)
    scene = scene_from(f"""
[render]
size = [80, 80]
[camera]
eye = [0.0, 0.0, 3.0]
[[objects]]
mesh = "plane"
rotate = [90.0, 0.0, 0.0]
params = {{ size = [3.0, 3.0] }}
[objects.material]
texture = "checker"
texture_filter = "mipmap"
uv_scale = 6.0
[[shapes]]
type = "polygon"
fill = "non-zero"
points = [{points}]
color = [1.0, 0.0, 1.0, 1.0]
""")
    g, c = gpu.render(scene), glpipe.render(scene, backend="cpu")
    magenta = lambda f: (f.color[..., 0] == 255) & (f.color[..., 1] == 0) & (f.color[..., 2] == 255)
    assert magenta(c).sum() > 800
    assert np.array_equal(magenta(g), magenta(c))


@pytest.mark.parametrize("transparency", ["abuffer", "sorted"])
def test_transparent_object_hidden_behind_opaque_ones(gpu, transparency):
    """Every fragment of the glass is behind the wall: the image is the wall's, on both."""
    text = f"""
[render]
size = [48, 40]
transparency = "{transparency}"
[[objects]]
mesh = "box"
params = {{ size = [3.0, 3.0, 0.2] }}
[[objects]]
mesh = "icosphere"
translate = [0.0, 0.0, -1.5]
scale = 0.4
[objects.material]
opacity = 0.5
"""
    scene = scene_from(text)
    wall = dataclasses.replace(scene, objects=scene.objects[:1])
    for render in (gpu.render, lambda s: glpipe.render(s, backend="cpu")):
        frame = render(scene)
        assert np.array_equal(frame.color, render(wall).color)
        assert np.array_equal(frame.depth, render(wall).depth)
    assert np.array_equal(gpu.render(scene).color, glpipe.render(scene, backend="cpu").color)


def counting(monkeypatch, owner, name, counts, key):
    original = getattr(owner, name)

    def counted(*args, **kwargs):
        counts[key] = counts.get(key, 0) + 1
        return original(*args, **kwargs)

    monkeypatch.setattr(owner, name, counted)


def test_both_backends_perform_the_plans_draws_and_renders(gpu, monkeypatch):
    """A BSP scene with a dynamic cube map: one plan, the same draws and targets on both."""
    scene = scene_from("""
[render]
size = [48, 40]
hidden_surface = "bsp"
cull = "none"
[environment]
cubemap = "gradient_sky"
[camera]
eye = [0.0, 1.0, 4.0]
[[objects]]
mesh = "icosphere"
params = { subdivisions = 1 }
scale = 0.6
[objects.material]
reflectivity = 0.8
environment = "scene"
cubemap_size = 8
[[objects]]
mesh = "box"
translate = [-1.4, 0.0, 0.0]
rotate = [0.0, 30.0, 0.0]
[[objects]]
mesh = "box"
translate = [1.4, 0.0, -0.5]
scale = [0.5, 1.5, 0.5]
""")
    the_plan = planning.plan(scene)
    assert len(the_plan.targets) == 7  # six faces of the mirror's cube map, then the picture
    expected = len(the_plan.draws())
    gpu_counts, cpu_counts = {}, {}
    counting(monkeypatch, type(gpu), "draw", gpu_counts, "draws")
    counting(monkeypatch, type(gpu), "target", gpu_counts, "targets")
    for name in ("draw", "sky", "draw_shape", "blended_draw"):
        counting(monkeypatch, pipeline, name, cpu_counts, "draws")
    counting(monkeypatch, pipeline.Framebuffer, "cleared", cpu_counts, "targets")
    gpu.render(scene)
    glpipe.render(scene, backend="cpu")
    assert cpu_counts["draws"] == gpu_counts["draws"] == expected > 20
    # the GPU looks its target up once per pass and once to read the picture back
    assert cpu_counts["targets"] == 7
    assert gpu_counts["targets"] == len(the_plan.passes) + 1


def test_plan_state_is_spelled_out():
    """Every draw carries its whole fixed-function state and every binding its sampler."""
    scene = glpipe.load_scene(SCENES / "transparency.toml")
    the_plan = planning.plan(scene)
    for d in the_plan.draws():
        assert isinstance(d.state, planning.FixedState)
        assert all(isinstance(b.sampler, planning.SamplerState) for b in d.textures)
    transparent = next(p for p in the_plan.passes if p.name == "transparent").draws
    assert all(d.state.blend == planning.OVER and not d.state.depth.write and d.state.depth.test for d in transparent)
    opaque = next(p for p in the_plan.passes if p.name == "opaque").draws
    assert all(d.state.depth.write and d.state.depth.test and not d.state.blend.enabled for d in opaque)
    # the plan is made once per scene value
    assert planning.plan(scene) is the_plan


def test_a_blended_draw_is_blended_in_primitive_order(gpu):
    """One transparent object overlapping itself, with small and large triangles (the reference
    rasterizes them in separate chunks): blended in primitive order, the GPU's bytes."""
    scene = scene_from("""
[render]
size = [96, 72]
cull = "none"
[camera]
eye = [0.4, 1.2, 2.6]
[[objects]]
mesh = "torus"
params = { minor_radius = 0.35, major_segments = 12, minor_segments = 6 }
rotate = [40.0, 0.0, 10.0]
[objects.material]
opacity = 0.6
diffuse = [0.9, 0.5, 0.2]
""")
    g, c = gpu.render(scene), glpipe.render(scene, backend="cpu")
    assert g.coverage.sum() == 0 and (c.color != c.color[0, 0]).any()  # transparent: no depth written
    assert np.array_equal(g.color, c.color)


def test_a_colour_mask_the_reference_does_not_draw_is_refused_not_ignored(gpu):
    """glColorMask: the GPU writes only the channels a draw's state lets through; the reference
    draws every channel, so a plan with another mask is refused rather than drawn wrong."""
    scene = glpipe.load_scene(SCENES / "phong_sphere.toml").with_size((32, 24))
    the_plan = planning.plan(scene)
    opaque = next(p for p in the_plan.passes if p.name == "opaque")
    red_only = [dataclasses.replace(d, state=dataclasses.replace(d.state, color_mask=(True, False, False, True)))
                for d in opaque.draws]
    masked = with_draws(the_plan, red_only)
    whole, only = gpu.execute(the_plan), gpu.execute(masked)
    drawn = (whole.color != only.color).any(axis=2)
    assert drawn.any() and np.array_equal(only.color[..., 0], whole.color[..., 0])
    assert (only.color[..., 1:3][drawn] == only.color[0, 0, 1:3]).all()  # green and blue kept the clear colour's
    with pytest.raises(NotImplementedError, match="glColorMask"):
        pipeline.execute(masked)
