"""Texture mapping on both backends: texel probes, wrap modes, mipmaps, affine vs perspective,
transparency, and bad texture files."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

import glpipe
from glpipe.cpu.texture import Sampler, sample, wrap_index
from glpipe.textures import load_texture, mip_chain
from conftest import SCENES, run_cli, scene_from

QUAD = """
lights = []
[render]
size = [{w}, {h}]
shading = "flat"
perspective_correct = {perspective}
[camera]
eye = [0.0, 0.0, 2.0]
projection = "orthographic"
ortho_height = 2.0
[lighting]
ambient = [1.0, 1.0, 1.0]
[[objects]]
mesh = "triangles"
params = {{ positions = [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, -1, 0], [1, 1, 0], [-1, 1, 0]], uvs = [[0, 0], [1, 0], [1, 1], [0, 0], [1, 1], [0, 1]] }}
[objects.material]
ambient = [1.0, 1.0, 1.0]
specular = [0.0, 0.0, 0.0]
texture = "{texture}"
texture_filter = "{filter}"
texture_wrap = "{wrap}"
uv_scale = {uv_scale}
"""


def quad(tmp_path, texture="tex.png", filter="nearest", wrap="repeat", uv_scale=1.0, size=(16, 16), perspective="true"):
    return scene_from(QUAD.format(w=size[0], h=size[1], texture=texture, filter=filter, wrap=wrap, uv_scale=uv_scale,
                                  perspective=perspective), tmp_path)


def write_texture(tmp_path, image: np.ndarray, name="tex.png"):
    Image.fromarray(image).save(tmp_path / name)


def test_nearest_probes_give_the_texels(gpu, tmp_path):
    """A 4x4 texture on a 16x16 quad: each 4x4 block of pixels shows one texel, image rows top down."""
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (4, 4, 4), dtype=np.uint8)
    image[..., 3] = 255
    write_texture(tmp_path, image)
    scene = quad(tmp_path)
    for frame in (gpu.render(scene), glpipe.render(scene, backend="cpu")):
        # pixel (row r, column c) of the output sees uv = ((c + .5) / 16, 1 - (r + .5) / 16): texel row r // 4 of the image
        expected = np.repeat(np.repeat(image, 4, axis=0), 4, axis=1)
        assert np.array_equal(frame.color, expected), frame.backend


def test_uv_scale_repeats(gpu, tmp_path):
    image = np.zeros((2, 2, 4), dtype=np.uint8)
    image[..., 3] = 255
    image[0, 0, :3] = (255, 0, 0)  # top-left texel of the picture
    write_texture(tmp_path, image)
    scene = quad(tmp_path, uv_scale=4.0)
    for frame in (gpu.render(scene), glpipe.render(scene, backend="cpu")):
        red = (frame.color[..., 0] == 255)
        # 4 repeats of 2 texels over 16 pixels: 2x2-pixel red blocks on every other block
        expected = np.zeros((16, 16), dtype=bool)
        for by in range(0, 16, 4):
            for bx in range(0, 16, 4):
                expected[by:by + 2, bx:bx + 2] = True
        assert np.array_equal(red, expected), frame.backend


@pytest.mark.parametrize("wrap,expected", [("repeat", [2, 3, 0, 1, 2, 3, 0, 1]), ("clamp", [0, 0, 0, 1, 2, 3, 3, 3]),
                                           ("mirror", [1, 0, 0, 1, 2, 3, 3, 2])])
def test_wrap_indices(wrap, expected):
    assert list(wrap_index(np.arange(-2, 6), 4, wrap)) == expected


@pytest.mark.parametrize("wrap", ["repeat", "clamp", "mirror"])
def test_wrap_modes_match_gpu(gpu, tmp_path, wrap):
    rng = np.random.default_rng(1)
    image = rng.integers(0, 256, (8, 8, 4), dtype=np.uint8)
    image[..., 3] = 255
    write_texture(tmp_path, image)
    scene = quad(tmp_path, wrap=wrap, uv_scale=3.0, size=(48, 48))
    g, c = gpu.render(scene), glpipe.render(scene, backend="cpu")
    assert np.array_equal(g.color, c.color)


def test_bilinear_between_texel_centres():
    texture = load_texture(SCENES / "assets" / "bricks.png")
    level = texture.levels[0].astype(int)
    st = np.array([[10.75 / 256, 20.25 / 256]], dtype=np.float32)  # a quarter way between centres
    got = sample(Sampler(texture, "linear", "repeat"), st)[0]
    # centres at 10.5 and 11.5 (weight 0.25 = 64/256 on column 11), 19.5 and 20.5 (0.75 = 192/256
    # on row 20); each interpolation in 8-bit fixed point, rounded, along s first
    lerp = lambda x, y, w: x + (((y - x) * w + 128) >> 8)
    expected = lerp(lerp(level[19, 10], level[19, 11], 64), lerp(level[20, 10], level[20, 11], 64), 192)
    assert np.array_equal(np.rint(got * 255).astype(int), expected)
    # and within one 8-bit step of the spec's real-number weights
    real = (0.75 * 0.25 * level[19, 10] + 0.25 * 0.25 * level[19, 11] + 0.75 * 0.75 * level[20, 10]
            + 0.25 * 0.75 * level[20, 11]) / 255
    assert np.abs(got - real).max() <= 1 / 255


def test_bilinear_magnification_is_the_gpus_bytes(gpu, tmp_path):
    """A random 2x2 texture stretched over a whole frame at a size whose pixel centres never fall
    on a 1/256 texel step: every weight and every rounding of the fixed-point filter shows, and
    the reference gives the GPU's bytes."""
    rng = np.random.default_rng(11)
    image = rng.integers(0, 256, (2, 2, 4)).astype(np.uint8)
    image[..., 3] = 255
    write_texture(tmp_path, image)
    scene = quad(tmp_path, filter="linear", wrap="clamp", size=(250, 150))
    g, c = gpu.render(scene), glpipe.render(scene, backend="cpu")
    assert len(np.unique(g.color[..., 0])) > 100  # a real ramp, not flat texels
    assert np.array_equal(g.color, c.color)


def test_mip_chain_is_a_box_filter():
    base = np.arange(4 * 6 * 4, dtype=np.uint8).reshape(4, 6, 4)
    levels = mip_chain(base)
    assert [lv.shape[:2] for lv in levels] == [(4, 6), (2, 3), (1, 1)]
    b = base.astype(int)
    assert np.array_equal(levels[1][0, 0], (b[0, 0] + b[0, 1] + b[1, 0] + b[1, 1] + 2) // 4)
    l1 = levels[1].astype(int)
    # the last level averages the top-left 2x2 of level 1 (the odd column is dropped)
    assert np.array_equal(levels[2][0, 0], (l1[0, 0] + l1[0, 1] + l1[1, 0] + l1[1, 1] + 2) // 4)


def test_mipmaps_are_used_when_minified(gpu, tmp_path):
    """A fine checker on a small quad averages to grey with mipmaps and aliases without."""
    image = np.zeros((64, 64, 4), dtype=np.uint8)
    image[..., 3] = 255
    image[(np.arange(64)[:, None] + np.arange(64)[None, :]) % 2 == 0, :3] = 255
    write_texture(tmp_path, image)
    for backend in ("gpu", "cpu"):
        mip = glpipe.render(quad(tmp_path, filter="mipmap", size=(8, 8)), backend=backend)
        near = glpipe.render(quad(tmp_path, filter="nearest", size=(8, 8)), backend=backend)
        assert np.abs(mip.color[..., 0].astype(int) - 128).max() <= 2, backend
        assert set(np.unique(near.color[..., 0])) <= {0, 255}, backend


FORESHORTENED = """
lights = []
[render]
size = [96, 96]
shading = "flat"
perspective_correct = {perspective}
[camera]
eye = [0.0, 1.6, 2.2]
target = [0.0, 0.0, -0.4]
fov_y = 60.0
[lighting]
ambient = [1.0, 1.0, 1.0]
[[objects]]
mesh = "plane"
params = {{ size = [1.6, 2.4] }}
translate = [0.0, 0.0, -0.4]
[objects.material]
ambient = [1.0, 1.0, 1.0]
specular = [0.0, 0.0, 0.0]
texture = "uv_grid"
texture_filter = "nearest"
texture_wrap = "clamp"
"""


def test_affine_differs_inside_not_at_vertices(gpu):
    """The seed's foreshortening: affine and perspective-correct agree at the vertices, not inside."""
    from glpipe import camera

    correct, affine = (scene_from(FORESHORTENED.format(perspective=p)) for p in ("true", "false"))
    view, proj = camera.camera_matrices(correct.camera, correct.size)
    _, mvp, _ = camera.object_matrices(correct.objects[0], view, proj)
    for backend in ("gpu", "cpu"):
        a, b = glpipe.render(correct, backend=backend), glpipe.render(affine, backend=backend)
        differs = np.abs(a.color.astype(int) - b.color.astype(int)).max(axis=2) > 0
        assert differs[a.coverage].mean() > 0.3, backend
        # at the near vertices a texel covers several pixels, so the nearest pixel centre shows the
        # vertex's own texel; at the far ones a pixel spans many texels and any offset shows
        for corner in ([-0.8, 0, 1.2], [0.8, 0, 1.2]):
            clip = mvp.astype(np.float64) @ np.array([*corner, 1.0])
            col = (clip[0] / clip[3] + 1) / 2 * 96
            row = (1 - clip[1] / clip[3]) / 2 * 96
            # the covered pixel centre nearest to the projected vertex
            rows, cols = np.nonzero(a.coverage)
            k = np.argmin((rows + 0.5 - row) ** 2 + (cols + 0.5 - col) ** 2)
            assert not differs[rows[k], cols[k]], (backend, corner)


def test_both_interpolations_pass_through_the_vertex_values():
    """Exactly at a vertex, affine and perspective-correct interpolation give the vertex's value;
    at the screen-space centroid of a triangle receding in depth they do not."""
    from glpipe.cpu import interpolation, raster
    from glpipe.cpu.state import RasterState, Viewport

    clip = np.array([[[-0.8, -0.8, 0.0, 1.0], [2.4, -2.4, 0.0, 3.0], [-2.4, 2.4, 0.0, 3.0]]], dtype=np.float32)
    window = raster.viewport_transform(clip.reshape(-1, 4), Viewport(0, 0, 64, 64)).reshape(-1, 3, 3)
    tris = raster.setup_triangles(window, RasterState())
    uv = np.array([[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]], dtype=np.float32)
    w = clip[:, :, 3]
    tri = np.zeros(3, dtype=np.int64)
    # planes are evaluated at pixel centres (x + 1/2): ask for the point p at x = p - 1/2
    x, y = window[0, :, 0] - 0.5, window[0, :, 1] - 0.5
    for perspective in (True, False):
        planes = interpolation.setup(tris.window, uv, w, perspective)
        at_vertices = raster.evaluate_planes(planes.values, tri, x, y)
        if perspective:
            at_vertices = at_vertices / raster.evaluate_planes(planes.inv_w, tri, x, y)
        assert np.abs(at_vertices - uv[0]).max() < 1e-4
    cx, cy = window[0, :, 0].mean() - 0.5, window[0, :, 1].mean() - 0.5
    centre = {p: interpolation.setup(tris.window, uv, w, p).at(tri[:1], np.array([cx]), np.array([cy])) for p in (True, False)}
    assert np.allclose(centre[False], [[1 / 3, 1 / 3]], atol=1e-4)
    # perspective-correct weights by 1/w: the near vertex (w = 1) dominates, uv = (1/3, 1/3) / (1 + 2/3)
    assert np.allclose(centre[True], [[0.2, 0.2]], atol=1e-4)


def test_transparency_blends_by_the_equation(gpu, tmp_path):
    text = """
lights = []
[render]
size = [8, 8]
background = [0.2, 0.4, 0.6, 1.0]
[camera]
projection = "orthographic"
[lighting]
ambient = [1.0, 1.0, 1.0]
[[objects]]
mesh = "plane"
rotate = [90.0, 0.0, 0.0]
[objects.material]
ambient = [1.0, 0.5, 0.0]
specular = [0.0, 0.0, 0.0]
opacity = 0.25
[[objects]]
mesh = "plane"
rotate = [90.0, 0.0, 0.0]
translate = [0.0, 0.0, 0.5]
[objects.material]
ambient = [0.0, 0.0, 1.0]
specular = [0.0, 0.0, 0.0]
opacity = 0.5
"""
    scene = scene_from(text)
    # back to front: the far plane (z = 0) over the background, then the near one over that
    under = np.array([0.2, 0.4, 0.6])
    step1 = np.floor((0.25 * np.array([1.0, 0.5, 0.0]) + 0.75 * under) * 255 + 0.5) / 255
    step2 = np.floor((0.5 * np.array([0.0, 0.0, 1.0]) + 0.5 * step1) * 255 + 0.5)
    for frame in (gpu.render(scene), glpipe.render(scene, backend="cpu")):
        assert np.abs(frame.color[..., :3].astype(int) - step2).max() <= 1, frame.backend
        assert (frame.color[..., 3] == 255).all()
        # transparent objects do not write depth
        assert (frame.depth == 1.0).all()


def test_transparent_objects_are_sorted_back_to_front(gpu):
    scene = glpipe.load_scene(SCENES / "transparency.toml")
    reordered = scene.__class__(**{**scene.__dict__, "objects": tuple(reversed(scene.objects))})
    for backend in ("gpu", "cpu"):
        a = glpipe.render(scene, backend=backend).color
        b = glpipe.render(reordered, backend=backend).color
        assert np.abs(a.astype(int) - b.astype(int)).max() <= 1, backend


@pytest.mark.parametrize("content,message", [
    (None, "not found"),
    (b"this is not an image", "cannot read texture"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x00", "cannot read texture"),
])
def test_bad_texture_files_exit_2(tmp_path, content, message):
    if content is not None:
        (tmp_path / "tex.png").write_bytes(content)
    (tmp_path / "s.toml").write_text('[[objects]]\nmesh = "box"\n[objects.material]\ntexture = "tex.png"\n')
    result = run_cli("render", tmp_path / "s.toml", "-o", tmp_path / "o.png")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    line = result.stderr.strip()
    assert "tex.png" in line and message in line and "objects[0].material.texture" in line
    assert len(line.splitlines()) == 1


def test_texture_key_errors(tmp_path):
    cases = [
        ('texture = "bricks.txt"', "built-in texture"),
        ('texture_filter = "cubic"', '"nearest" | "linear" | "mipmap"'),
        ('texture_wrap = "tile"', '"repeat" | "clamp" | "mirror"'),
        ('opacity = 1.5', "<= 1.0"),
        ('bump_map = "checker"', 'shading = "phong"'),
    ]
    for line, fragment in cases:
        shading = 'shading = "gouraud"\n' if "bump" in line else ""
        (tmp_path / "s.toml").write_text(f'[[objects]]\nmesh = "box"\n{shading}[objects.material]\n{line}\n')
        with pytest.raises(glpipe.SceneError, match=None) as info:
            glpipe.load_scene(tmp_path / "s.toml")
        assert fragment in str(info.value), (line, str(info.value))


def test_mesh_file_uvs_reach_the_texture(gpu):
    """The OBJ's vt coordinates are used: the knot shows the uv_grid's colours, not one texel."""
    frame = gpu.render(glpipe.load_scene(SCENES / "textured_mesh.toml"))
    covered = frame.color[frame.coverage][:, :3].astype(int)
    assert len(np.unique(covered // 32, axis=0)) > 20


@pytest.mark.parametrize("name", ["bump_sphere", "primitives"])
def test_shading_on_threads_in_chunks_equals_one_call(name, monkeypatch):
    """Fragments are shaded in chunks, and the visibility buffer resolved in spans of pixels, on
    several threads (glpipe/cpu/workers.py); the image does not depend on the chunk or span size
    (a span may end inside a row) or the number of threads, with one draw or several."""
    from glpipe.cpu import pipeline, workers

    scene = glpipe.load_scene(SCENES / f"{name}.toml").with_size((96, 96))
    monkeypatch.setenv("GLPIPE_THREADS", "1")
    single = glpipe.render(scene, backend="cpu", ids=True)
    monkeypatch.setenv("GLPIPE_THREADS", "3")
    monkeypatch.setattr(workers, "CHUNK", 777)
    monkeypatch.setattr(pipeline, "RESOLVE_PIXELS", 1000)
    chunked = glpipe.render(scene, backend="cpu", ids=True)
    drawn = len(np.unique(single.ids)) - 1  # the objects seen (id 0: none)
    assert np.count_nonzero(single.depth < 1) > 1500 and drawn >= (1 if name == "bump_sphere" else 3)
    assert np.array_equal(single.color, chunked.color) and np.array_equal(single.depth, chunked.depth)
    assert np.array_equal(single.ids, chunked.ids)


def test_chunks_on_threads_come_back_in_order_and_errors_reach_the_caller(monkeypatch):
    """workers.run_chunks: every chunk once, results in chunk order, the calling thread working
    beside the pool; an error in any chunk (the caller's or a worker's) is raised to the caller."""
    import threading

    from glpipe.cpu import workers

    monkeypatch.setenv("GLPIPE_THREADS", "3")
    seen = []

    def rows(r):
        seen.append((r.start, threading.current_thread().name))
        return list(range(r.start, r.stop))

    chunks = workers.run_chunks(rows, 1000, 7)
    assert [v for c in chunks for v in c] == list(range(1000)) and len(seen) == len(chunks) == 143
    assert any(not name.startswith("glpipe-cpu") for _, name in seen), "the caller takes chunks too"
    for bad in (0, 500, 993):
        def failing(r, bad=bad):
            if r.start <= bad < r.stop:
                raise ValueError(bad)
            return r.start
        with pytest.raises(ValueError):
            workers.run_chunks(failing, 1000, 7)


def test_fast_log2_is_piecewise_linear_between_powers_of_two():
    from glpipe.cpu.texture import fast_log2

    x = np.array([1.0, 2.0, 4.0, 0.5, 3.0, 1.5, 6.0, 0.75, 0.0], dtype=np.float32)
    expected = np.array([0.0, 1.0, 2.0, -1.0, 1.5, 0.5, 2.5, -0.5, -np.inf], dtype=np.float32)
    assert np.array_equal(fast_log2(x), expected)
    between = np.linspace(1.0, 2.0, 101, dtype=np.float32)
    gap = np.log2(between) - fast_log2(between)
    assert gap.min() >= 0 and 0.08 < gap.max() < 0.09  # below log2 by up to 0.086, never above


def test_trilinear_floor_agrees_with_the_gpu_almost_everywhere(gpu):
    """Level of detail, level blend and bilinear filtering together: the perspective floor of the
    seed's picture (minification at every angle) differs from the GPU at very few pixels."""
    scene = glpipe.load_scene(SCENES / "texture_perspective.toml").with_size((240, 180))
    g, c = gpu.render(scene), glpipe.render(scene, backend="cpu")
    differs = np.abs(g.color.astype(int) - c.color.astype(int)).max(axis=2)
    floor = np.count_nonzero(g.depth < 1)
    assert floor > 10_000
    assert np.count_nonzero(differs) <= floor // 1000 and differs.max() <= 1


def test_blending_is_the_gpus_bytes(gpu, tmp_path):
    """A random image under transparent quads of random colours and opacities: the reference's
    8-bit blend gives the GPU's bytes at every pixel, and stays within one step of the real
    equation a C_s + (1 - a) C_d."""
    rng = np.random.default_rng(7)
    image = rng.integers(0, 256, (32, 32, 4)).astype(np.uint8)
    image[..., 3] = 255
    write_texture(tmp_path, image, "under.png")
    for _ in range(4):
        colour, opacity = rng.random(3).round(4), round(float(rng.random()), 4)
        text = QUAD.format(w=32, h=32, texture="under.png", filter="nearest", wrap="clamp", uv_scale=1.0,
                           perspective="true") + f"""
[[objects]]
mesh = "triangles"
params = {{ positions = [[-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, -1, 1], [1, 1, 1], [-1, 1, 1]] }}
[objects.material]
ambient = [{colour[0]}, {colour[1]}, {colour[2]}]
diffuse = [0.0, 0.0, 0.0]
specular = [0.0, 0.0, 0.0]
opacity = {opacity}
"""
        scene = scene_from(text, tmp_path)
        g, c = gpu.render(scene), glpipe.render(scene, backend="cpu")
        assert np.array_equal(g.color, c.color)
        under = image[::-1].astype(float) / 255  # texture row 0 is the bottom of the picture
        real = opacity * colour + (1 - opacity) * under[..., :3]
        assert np.abs(c.color[::-1, :, :3] / 255 - real).max() <= 1.5 / 255


def test_mul8_is_within_rounding_of_the_product():
    from glpipe.cpu.fragment_ops import mul8

    x, y = np.meshgrid(np.arange(256), np.arange(256))
    got = mul8(x, y)
    error = np.abs(got - x * y / 255)
    # correctly rounded but for 24 of the 65536 products, which miss by 1/510 beyond the half
    assert error.max() < 0.503 and np.count_nonzero(error > 0.5 + 1e-9) == 24
    assert (mul8(x, np.full_like(x, 255)) == x).all() and (mul8(x, np.zeros_like(x)) == 0).all()
