"""Cube maps (face selection, orientation, seamless sampling, reflections, dynamic maps), solid
textures that move with their objects, volumes, and bad environment files."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from PIL import Image

import glpipe
from glpipe.cpu.cubemap import sample_cube, select_face
from glpipe.environment import DEBUG_COLORS, FACE_NAMES, CubeMap, load_cubemap
from conftest import SCENES, run_cli, scene_from


def gpu_faces(ctx, directions: np.ndarray) -> np.ndarray:
    """The face the GPU's samplerCube picks for each direction (one colour per face, nearest)."""
    import moderngl

    size = 4
    faces = b"".join(np.full((size, size, 4), [40 * (k + 1), 0, 0, 255], np.uint8).tobytes() for k in range(6))
    cube = ctx.texture_cube((size, size), 4, faces)
    cube.filter = (moderngl.NEAREST, moderngl.NEAREST)
    n = len(directions)
    prog = ctx.program(
        vertex_shader=f"#version 330 core\nin vec3 d; out vec3 v;\nvoid main() {{ v = d; gl_PointSize = 1.0;\n"
                      f"  gl_Position = vec4((float(gl_VertexID) + 0.5) / {n}.0 * 2.0 - 1.0, 0.0, 0.0, 1.0); }}\n",
        fragment_shader="#version 330 core\nuniform samplerCube c; in vec3 v; out vec4 o;\nvoid main() { o = texture(c, v); }\n")
    vao = ctx.vertex_array(prog, [(ctx.buffer(directions.astype("f4").tobytes()), "3f", "d")])
    fbo = ctx.framebuffer([ctx.renderbuffer((n, 1), 4)])
    fbo.use()
    ctx.viewport = (0, 0, n, 1)
    ctx.clear_samplers(0, 8)  # the texture's own (nearest) filtering, whatever ran before
    cube.use(0)
    prog["c"] = 0
    vao.render(moderngl.POINTS)
    return np.frombuffer(fbo.read(components=4), np.uint8).reshape(-1, 4)[:, 0] // 40 - 1


def test_face_selection_matches_gpu_including_ties(gl):
    ties = [d for d in itertools.product([-1.0, 0.0, 1.0], repeat=3) if any(d)]
    scaled = [tuple(2.5 * np.array(d)) for d in ties]
    rng = np.random.default_rng(0)
    directions = np.concatenate([np.array(ties + scaled), rng.normal(size=(200, 3))]).astype(np.float32)
    face, *_ = select_face(directions)
    assert np.array_equal(gpu_faces(gl.ctx, directions), face)
    # the diagonals are ties the spec leaves open; this table is what both decide
    assert face[ties.index((1.0, 1.0, 1.0))] == 4 and face[ties.index((1.0, 1.0, 0.0))] == 2
    assert face[ties.index((-1.0, 0.0, -1.0))] == 5


@pytest.mark.parametrize("backend", ["gpu", "cpu"])
def test_skybox_shows_the_face_the_camera_looks_at(backend):
    for k, name in enumerate(FACE_NAMES):
        forward = np.zeros(3)
        forward[k // 2] = 1.0 if k % 2 == 0 else -1.0
        up = [0.0, 0.0, 1.0] if k // 2 == 1 else [0.0, 1.0, 0.0]
        scene = scene_from(f"""
[render]
size = [9, 9]
[camera]
eye = [0.0, 0.0, 0.0]
target = {list(map(float, forward))}
up = {up}
fov_y = 30.0
[environment]
cubemap = "debug_faces"
""")
        frame = glpipe.render(scene, backend=backend)
        # the face's colour, perhaps darkened by its grid lines: compare the hue
        got = frame.color[4, 4, :3].astype(float)
        expected = np.array(DEBUG_COLORS[name])
        assert np.abs(got / got.max() - expected / expected.max()).max() < 0.05, name
        assert (frame.depth == 1.0).all()  # the environment is background, not geometry


@pytest.mark.parametrize("backend", ["gpu", "cpu"])
def test_mirror_reflects_the_face_behind_the_camera(backend):
    """Camera on +z looking at a mirror sphere: at its centre R = reflect(-V, N) = +z, the blue face."""
    scene = scene_from("""
[render]
size = [33, 33]
[camera]
eye = [0.0, 0.0, 4.0]
[environment]
cubemap = "debug_faces"
background = false
lights = []
[[objects]]
mesh = "uv_sphere"
params = { segments = 64, rings = 32 }
[objects.material]
reflectivity = 1.0
specular = [0.0, 0.0, 0.0]
""".replace("lights = []\n", "").replace("[render]", "lights = []\n[render]"))
    frame = glpipe.render(scene, backend=backend)
    got = frame.color[16, 16, :3].astype(float)
    expected = np.array(DEBUG_COLORS["pz"])
    assert np.abs(got / got.max() - expected / expected.max()).max() < 0.05


def test_seamless_filtering_blends_across_a_face_edge():
    """Straight at the edge between +X and +Z, bilinear filtering mixes the two faces' colours."""
    faces = [np.full((8, 8, 4), [255 * (k == 0), 0, 255 * (k == 4), 255], np.uint8) for k in range(6)]
    cube = CubeMap(tuple(faces))
    edge = sample_cube(cube, np.array([[1.0, 0.0, 1.0]]))[0]
    assert abs(edge[0] - 0.5) < 0.02 and abs(edge[2] - 0.5) < 0.02
    inside = sample_cube(cube, np.array([[1.0, 0.0, 0.2]]))[0]
    assert inside[0] == 1.0 and inside[2] == 0.0


def test_cross_image_equals_the_face_folder(tmp_path):
    cube = load_cubemap("debug_faces")
    s = cube.size
    cross = np.zeros((3 * s, 4 * s, 4), np.uint8)
    cells = {"px": (1, 2), "nx": (1, 0), "py": (0, 1), "ny": (2, 1), "pz": (1, 1), "nz": (1, 3)}
    folder = tmp_path / "faces"
    folder.mkdir()
    for name, face in zip(FACE_NAMES, cube.faces):
        r, c = cells[name]
        cross[r * s:(r + 1) * s, c * s:(c + 1) * s] = face
        Image.fromarray(face).save(folder / f"{name}.png")
    Image.fromarray(cross).save(tmp_path / "cross.png")
    from_cross, from_folder = load_cubemap(tmp_path / "cross.png"), load_cubemap(folder)
    for a, b, c in zip(from_cross.faces, from_folder.faces, cube.faces):
        assert np.array_equal(a, c) and np.array_equal(b, c)


def _solid_box(rotate_y, eye, light):
    return scene_from(f"""
[render]
size = [64, 64]
shading = "phong"
[camera]
eye = {list(map(float, eye))}
fov_y = 40.0
[[lights]]
type = "directional"
direction = {list(map(float, light))}
[[objects]]
mesh = "box"
params = {{ size = [1.2, 1.2, 1.2] }}
rotate = [0.0, {rotate_y}, 0.0]
[objects.material]
specular = [0.0, 0.0, 0.0]
solid_texture = "marble"
solid_scale = 2.5
""")


@pytest.mark.parametrize("backend", ["gpu", "cpu"])
def test_rotating_an_object_rotates_its_solid_texture(backend):
    """A box turned 90 degrees looks like the unturned box seen from a camera turned -90 degrees:
    the pattern went round with the box (a box maps onto itself, so only the pattern can tell)."""
    eye, light = np.array([1.4, 1.5, 2.6]), np.array([-0.3, -1.0, -0.5])
    turn = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # -90 degrees about y
    turned = glpipe.render(_solid_box(90.0, eye, light), backend=backend)
    same_view_of_unturned = glpipe.render(_solid_box(0.0, turn @ eye, turn @ light), backend=backend)
    unturned = glpipe.render(_solid_box(0.0, eye, light), backend=backend)
    differs = np.abs(turned.color.astype(int) - same_view_of_unturned.color.astype(int)).max(axis=2)
    assert (differs > 3).mean() < 0.01
    moved = np.abs(turned.color.astype(int) - unturned.color.astype(int)).max(axis=2)
    assert (moved > 16).mean() > 0.1


def test_volume_sampled_at_object_space_positions(gpu, tmp_path):
    """A volume whose colour is its own (s, t, r) coordinate: the box's faces show the gradients."""
    n = 8
    k, j, i = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    volume = np.stack([(i + 0.5) / n, (j + 0.5) / n, (k + 0.5) / n], axis=3).astype(np.float32)
    np.save(tmp_path / "ramp.npy", volume)
    scene = scene_from("""
lights = []
[render]
size = [32, 32]
shading = "flat"
[camera]
eye = [0.0, 0.0, 3.0]
projection = "orthographic"
ortho_height = 1.0
[lighting]
ambient = [1.0, 1.0, 1.0]
[[objects]]
mesh = "box"
[objects.material]
ambient = [1.0, 1.0, 1.0]
specular = [0.0, 0.0, 0.0]
volume = "ramp.npy"
""", tmp_path)
    for frame in (gpu.render(scene), glpipe.render(scene, backend="cpu")):
        # the +z face (r = 1): red grows to the right, green upwards, blue is the last slice
        img = frame.color.astype(int)
        assert img[16, 2, 0] < img[16, 29, 0] and img[29, 16, 1] < img[2, 16, 1]
        assert abs(img[16, 16, 2] - round((n - 0.5) / n * 255)) <= 2


@pytest.mark.parametrize("make,fragment", [
    (lambda d: [Image.new("RGB", (8, 8)).save(d / f"{n}.png") for n in FACE_NAMES[:5]], "face nz missing"),
    (lambda d: [Image.new("RGB", (8, 8) if n != "py" else (4, 4)).save(d / f"{n}.png") for n in FACE_NAMES], "same size"),
    (lambda d: [Image.new("RGB", (8, 6)).save(d / f"{n}.png") for n in FACE_NAMES], "square"),
])
def test_bad_cube_map_folders_exit_2(tmp_path, make, fragment):
    folder = tmp_path / "sky"
    folder.mkdir()
    make(folder)
    (tmp_path / "s.toml").write_text('[environment]\ncubemap = "sky"\n')
    result = run_cli("render", tmp_path / "s.toml", "-o", tmp_path / "o.png")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "sky" in result.stderr and fragment in result.stderr and "environment.cubemap" in result.stderr


def test_bad_cross_image_and_volumes_exit_2(tmp_path):
    Image.new("RGB", (100, 40)).save(tmp_path / "wide.png")
    (tmp_path / "s.toml").write_text('[environment]\ncubemap = "wide.png"\n')
    result = run_cli("render", tmp_path / "s.toml", "-o", tmp_path / "o.png")
    assert result.returncode == 2 and "wide.png" in result.stderr and "4:3" in result.stderr
    for name, array, fragment in [("flat.npy", np.zeros((4, 4)), "(D, H, W)"), ("big.npy", np.full((2, 2, 2), 3.0), "[0, 1]"),
                                  ("two.npy", np.zeros((2, 2, 2, 2), np.uint8), "C = 1, 3 or 4")]:
        np.save(tmp_path / name, array)
        (tmp_path / "v.toml").write_text(f'[[objects]]\nmesh = "box"\n[objects.material]\nvolume = "{name}"\n')
        result = run_cli("render", tmp_path / "v.toml", "-o", tmp_path / "o.png")
        assert result.returncode == 2 and name in result.stderr and fragment in result.stderr, result.stderr
    (tmp_path / "junk.npy").write_bytes(b"not numpy")
    (tmp_path / "v.toml").write_text('[[objects]]\nmesh = "box"\n[objects.material]\nvolume = "junk.npy"\n')
    result = run_cli("render", tmp_path / "v.toml", "-o", tmp_path / "o.png")
    assert result.returncode == 2 and "junk.npy: cannot read volume" in result.stderr


def test_reflectivity_needs_phong_and_an_environment(tmp_path):
    for text, fragment in [('[[objects]]\nmesh = "box"\n[objects.material]\nreflectivity = 0.5\n', "something to reflect"),
                           ('[environment]\ncubemap = "gradient_sky"\n[[objects]]\nmesh = "box"\nshading = "flat"\n'
                            '[objects.material]\nreflectivity = 0.5\n', 'shading = "phong"')]:
        (tmp_path / "s.toml").write_text(text)
        with pytest.raises(glpipe.SceneError) as info:
            glpipe.load_scene(tmp_path / "s.toml")
        assert fragment in str(info.value) and "objects[0].material.reflectivity" in str(info.value)


def test_dynamic_cube_map_shows_the_neighbours(gpu):
    """The chrome sphere of dynamic_reflection.toml shows the red box and the green torus beside
    it: pixels of their colours appear that the same scene without reflection does not have."""
    import dataclasses

    scene = glpipe.load_scene(SCENES / "dynamic_reflection.toml")
    sphere = scene.objects[0]
    matte = dataclasses.replace(scene, objects=(dataclasses.replace(
        sphere, material=dataclasses.replace(sphere.material, reflectivity=0.0, environment=None)),) + scene.objects[1:])

    def colored(img):
        img = img.astype(int)
        red = (img[..., 0] > 120) & (img[..., 1] < 80) & (img[..., 2] < 80)
        green = (img[..., 1] > 100) & (img[..., 0] < 80) & (img[..., 2] < 100)
        return red, green

    for backend in ("gpu", "cpu"):
        with_mirror = colored(glpipe.render(scene, backend=backend).color)
        without = colored(glpipe.render(matte, backend=backend).color)
        for now, before in zip(with_mirror, without):
            assert (now & ~before).sum() > 5, backend
