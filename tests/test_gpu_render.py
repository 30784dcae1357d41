"""Orientation, culling, depth test, CLI, atomic writes, size limits, mesh files, reuse, OSMesa."""
from __future__ import annotations

import io
import json
import threading

import numpy as np
import pytest
from PIL import Image

import glpipe
from conftest import SCENES, run_cli, scene_from

# Counter-clockwise (front-facing) triangle in the upper-left quadrant of the view; a clockwise
# one in the lower right. Orthographic view of [-1, 1]^2 from +z.
ASYMMETRIC = """
lights = []
[render]
size = [32, 16]
background = [0.0, 0.0, 1.0, 1.0]
cull = "{cull}"
[camera]
eye = [0.0, 0.0, 2.0]
projection = "orthographic"
ortho_height = 2.0
[lighting]
ambient = [1.0, 1.0, 1.0]
[[objects]]
mesh = "triangles"
params = {{ positions = [[-1.8, 0.1, 0.0], [-0.1, 0.1, 0.0], [-1.8, 0.9, 0.0]] }}
[objects.material]
ambient = [1.0, 0.0, 0.0]
[[objects]]
mesh = "triangles"
params = {{ positions = [[0.1, -0.1, 0.0], [1.8, -0.1, 0.0], [1.8, -0.9, 0.0]] }}
[objects.material]
ambient = [0.0, 1.0, 0.0]
"""
RED, GREEN, BLUE = (255, 0, 0, 255), (0, 255, 0, 255), (0, 0, 255, 255)


def asymmetric(cull):
    return scene_from(ASYMMETRIC.format(cull=cull))


def test_top_row_is_top_of_image(gpu, tmp_path):
    frame = gpu.render(asymmetric("none"))
    assert frame.color.shape == (16, 32, 4)
    # the red triangle sits in the upper-left: rows 0..7 (top), columns 0..15 (left)
    assert tuple(frame.color[5, 4]) == RED
    assert tuple(frame.color[12, 28]) == GREEN
    assert tuple(frame.color[12, 4]) == BLUE and tuple(frame.color[3, 28]) == BLUE
    path = tmp_path / "o.png"
    frame.save(path)
    png = np.asarray(Image.open(path))
    assert png.shape == (16, 32, 4) and np.array_equal(png, frame.color)


@pytest.mark.parametrize("cull,red_visible,green_visible", [("none", True, True), ("back", True, False), ("front", False, True)])
def test_culling(gpu, cull, red_visible, green_visible):
    frame = gpu.render(asymmetric(cull))
    assert (tuple(frame.color[5, 4]) == RED) == red_visible
    assert (tuple(frame.color[12, 28]) == GREEN) == green_visible


def test_depth_test_nearest_wins_regardless_of_order(gpu):
    base = """
lights = []
[render]
size = [8, 8]
[camera]
eye = [0.0, 0.0, 3.0]
projection = "orthographic"
[lighting]
ambient = [1.0, 1.0, 1.0]
"""
    near = '[[objects]]\nmesh = "plane"\nrotate = [90.0, 0.0, 0.0]\ntranslate = [0.0, 0.0, 0.5]\n[objects.material]\nambient = [1.0, 0.0, 0.0]\n'
    far = '[[objects]]\nmesh = "plane"\nrotate = [90.0, 0.0, 0.0]\n[objects.material]\nambient = [0.0, 1.0, 0.0]\n'
    for text in (base + near + far, base + far + near):
        frame = gpu.render(scene_from(text))
        assert (frame.color.reshape(-1, 4) == RED).all()


def test_closed_meshes_are_wound_outward(gpu):
    """Back-face culling must not change a closed mesh's picture: every primitive faces out."""
    for mesh in ("icosphere", "uv_sphere", "box", "cylinder", "torus"):
        text = f'[render]\nsize = [48, 48]\ncull = "{{cull}}"\n[camera]\neye = [1.5, 2.0, 2.5]\n[[objects]]\nmesh = "{mesh}"\nrotate = [10.0, 20.0, 0.0]\n'
        back = gpu.render(scene_from(text.format(cull="back")))
        none = gpu.render(scene_from(text.format(cull="none")))
        front = gpu.render(scene_from(text.format(cull="front")))
        assert back.coverage.sum() > 200, mesh
        assert np.array_equal(back.color, none.color), mesh
        assert not np.array_equal(front.color, none.color), mesh


def test_render_reuses_gl_objects(gpu):
    scene = glpipe.load_scene(SCENES / "showcase.toml").with_size((64, 36))
    first = gpu.render(scene)
    made = {k: id(v) for k, v in gpu.resources.values().items()}
    assert any(k[0] == "program" for k in made) and any(k[0] == "vao" for k in made) and ("target", (64, 36)) in made
    for _ in range(3):
        again = gpu.render(scene)
    assert np.array_equal(first.color, again.color)
    assert {k: id(v) for k, v in gpu.resources.values().items() if k in made} == made


def test_gl_objects_are_bounded_and_released(gl):
    """The cache keeps at most its bound: what falls out is released (its GL objects deleted),
    and close() releases everything; a closed renderer makes what it needs again."""
    from glpipe.gpu.renderer import GpuRenderer

    scene = glpipe.load_scene(SCENES / "phong_sphere.toml")
    with GpuRenderer(gl, max_entries=4) as renderer:
        first = renderer.render(scene.with_size((20, 16)))
        target = renderer.resources.objects(("target", (20, 16)))
        for width in range(21, 29):
            renderer.render(scene.with_size((width, 16)))
            assert len(renderer.resources) <= 4
        assert ("target", (20, 16)) not in renderer.resources
        assert all(type(obj.mglo).__name__ == "InvalidObject" for obj in target)
        kept = [obj for key in renderer.resources.values() for obj in renderer.resources.objects(key)]
        assert kept and all(type(obj.mglo).__name__ != "InvalidObject" for obj in kept)
    assert len(renderer.resources) == 0
    assert all(type(obj.mglo).__name__ == "InvalidObject" for obj in kept)
    assert np.array_equal(renderer.render(scene.with_size((20, 16))).color, first.color)
    renderer.close()


def test_mesh_files_in_every_format(gpu, tmp_path):
    import trimesh

    source = trimesh.load(SCENES / "assets" / "trefoil.obj", force="mesh")
    frames = {}
    for suffix in ("obj", "ply", "stl", "glb"):
        path = tmp_path / f"knot.{suffix}"
        if suffix == "obj":
            path.write_bytes((SCENES / "assets" / "trefoil.obj").read_bytes())
        else:
            source.export(path)
        scene = scene_from(f'[render]\nsize = [48, 48]\n[[objects]]\nmesh = "knot.{suffix}"\n', tmp_path, f"{suffix}.toml")
        frames[suffix] = gpu.render(scene)
    base = frames["obj"].coverage
    assert base.sum() > 300
    for suffix, frame in frames.items():
        overlap = (frame.coverage & base).sum() / (frame.coverage | base).sum()
        assert overlap > 0.99, suffix


def test_corrupt_mesh_file_is_exit_2(tmp_path):
    (tmp_path / "bad.obj").write_text("v 0 0 0\nthis is not obj\nf 9 9 9\n")
    (tmp_path / "s.toml").write_text('[[objects]]\nmesh = "bad.obj"\n')
    result = run_cli("render", tmp_path / "s.toml", "-o", tmp_path / "o.png")
    assert result.returncode == 2 and "bad.obj" in result.stderr and "Traceback" not in result.stderr


def test_cli_render_writes_png_and_depth(tmp_path):
    out, depth = tmp_path / "sub" / "o.png", tmp_path / "d.npy"
    result = run_cli("render", SCENES / "phong_sphere.toml", "-o", out, "--size", "40x30", "--depth-out", depth)
    assert result.returncode == 0, result.stderr
    image = np.asarray(Image.open(out))
    d = np.load(depth)
    assert image.shape == (30, 40, 4) and d.shape == (30, 40) and d.dtype == np.float32
    assert d[15, 20] < 1.0 and d[0, 0] == 1.0
    assert tuple(image[0, 0]) == (0, 0, 0, 255) and image[15, 20, 0] > 100


def test_cli_shipped_scene_by_name_from_any_folder(tmp_path):
    result = run_cli("render", "phong_sphere", "-o", "x.png", "--size", "16x16", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "x.png").exists()


def test_cli_size_over_limit_is_exit_2(tmp_path):
    result = run_cli("render", SCENES / "phong_sphere.toml", "-o", tmp_path / "o.png", "--size", "100000x8")
    assert result.returncode == 2
    assert "exceeds" in result.stderr and "16384" in result.stderr or "limit" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and not (tmp_path / "o.png").exists()


def test_cli_bad_size_argument(tmp_path):
    result = run_cli("render", SCENES / "phong_sphere.toml", "-o", tmp_path / "o.png", "--size", "big")
    assert result.returncode == 2 and "WxH" in result.stderr


def test_atomic_png_write_keeps_old_file_on_failure(tmp_path, monkeypatch):
    from glpipe import frame

    path = tmp_path / "keep.png"
    path.write_bytes(b"old contents")
    real_fdopen = frame.os.fdopen

    class DiskFull:
        """A file that takes a few bytes, then fails as a full disk does."""

        def __init__(self, handle):
            self.handle = handle

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.handle.close()

        def write(self, data):
            self.handle.write(data[:8])
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(frame.os, "fdopen", lambda fd, mode: DiskFull(real_fdopen(fd, mode)))
    with pytest.raises(glpipe.GlpipeError, match="keep.png: cannot write: No space left on device"):
        frame.write_png(path, np.zeros((2, 2, 4), np.uint8))
    monkeypatch.undo()
    assert path.read_bytes() == b"old contents"
    assert [p.name for p in tmp_path.iterdir()] == ["keep.png"]


def test_png_encoder_round_trips_through_pillow():
    """glpipe's own PNG writer (Up filter, ISA-L deflate) decodes, in Pillow, to the same pixels."""
    from PIL import Image as PILImage

    from glpipe.frame import encode_png

    rng = np.random.default_rng(3)
    for shape, mode in (((7, 5), "L"), ((3, 9, 2), "LA"), ((17, 4, 3), "RGB"), ((33, 65, 4), "RGBA"), ((1, 1, 4), "RGBA")):
        pixels = rng.integers(0, 256, shape, dtype=np.uint8)
        with PILImage.open(io.BytesIO(encode_png(pixels))) as image:
            assert image.mode == mode and image.size == (shape[1], shape[0])
            assert np.array_equal(np.asarray(image).reshape(shape), pixels)
    with pytest.raises(glpipe.GlpipeError, match="expected"):
        encode_png(np.zeros((2, 2, 5), np.uint8))


def test_info_json():
    result = run_cli("info", "--json", "--gl", "egl")
    assert result.returncode == 0, result.stderr
    info = json.loads(result.stdout)
    assert info["context"] == "egl" and info["max_texture_size"] >= 1024 and info["glsl_version"]
    assert "showcase" in info["shipped_scenes"]


def test_osmesa_context_renders_the_same_pixels(gpu, tmp_path):
    out = tmp_path / "osmesa.png"
    result = run_cli("render", SCENES / "phong_sphere.toml", "-o", out, "--size", "48x48", env={"GLPIPE_GL": "osmesa"})
    assert result.returncode == 0, result.stderr
    info = json.loads(run_cli("info", "--json", env={"GLPIPE_GL": "osmesa"}).stdout)
    assert info["context"] == "osmesa" and info["version"]
    assert info["subpixel_bits"] == gpu.context.ctx.info["GL_SUBPIXEL_BITS"] >= 4
    egl = gpu.render(glpipe.load_scene(SCENES / "phong_sphere.toml").with_size((48, 48)))
    assert np.array_equal(np.asarray(Image.open(out)), egl.color)


def test_no_context_message_names_packages(monkeypatch):
    from glpipe.gpu import context

    def unavailable():
        raise OSError("library not found")

    monkeypatch.setattr(context, "_local", threading.local())  # this thread has made no context yet
    monkeypatch.setattr(context, "_CREATORS", {"egl": unavailable, "osmesa": unavailable})
    with pytest.raises(glpipe.ContextError) as info:
        context.gl_context("auto")
    message = str(info.value)
    for fragment in ("EGL", "OSMESA", "libegl1", "libegl-mesa0", "libgl1-mesa-dri", "libosmesa6"):
        assert fragment in message
    assert "\n" not in message


def test_bad_gl_variable_is_exit_2():
    result = run_cli("info", env={"GLPIPE_GL": "vulkan"})
    assert result.returncode == 2 and "GLPIPE_GL" in result.stderr and "vulkan" in result.stderr


def test_texture_past_the_gpus_limit_is_refused(gl, monkeypatch):
    """A texture larger than GL_MAX_TEXTURE_SIZE would be incomplete and sample black: refused."""
    from glpipe.gpu.renderer import GpuRenderer

    scene = glpipe.load_scene(SCENES / "texture_perspective.toml").with_size((32, 32))
    info = dict(gl.ctx.info)
    info["GL_MAX_TEXTURE_SIZE"] = 64  # as a small GPU would say
    monkeypatch.setattr(type(gl.ctx), "info", property(lambda self: info))
    with GpuRenderer(gl) as renderer, pytest.raises(glpipe.ContextError) as caught:
        renderer.render(scene)
    assert "GL_MAX_TEXTURE_SIZE of 64" in str(caught.value) and "\n" not in str(caught.value)


def test_a_dead_meshs_vertex_arrays_are_released(gl):
    """A new mesh every frame (an animation): each one's GL buffers go when the mesh does."""
    import dataclasses
    import gc

    from glpipe import meshes, plan as planning
    from glpipe.gpu.renderer import GpuRenderer

    scene = glpipe.load_scene(SCENES / "phong_sphere.toml").with_size((24, 24))
    base = planning.plan(scene)
    with GpuRenderer(gl) as renderer:
        renderer.render(scene)
        before = len(renderer.resources)
        made = []
        for frame in range(5):
            mesh = meshes.icosphere(1, radius=0.5 + 0.1 * frame)
            attributes, faces = mesh.program_inputs(False)
            geometry = planning.Geometry(attributes, faces, "triangles", len(attributes["a_position"]), (mesh, False, False))
            passes = tuple(dataclasses.replace(p, draws=tuple(dataclasses.replace(d, geometry=geometry) for d in p.draws))
                           if p.name == "opaque" else p for p in base.passes)
            frame_image = renderer.execute(dataclasses.replace(base, passes=passes))
            made.append(frame_image.coverage.sum())
            vao = [k for k in renderer.resources.values() if k[0] == "vao" and k[1] == id(mesh)]
            objects = [o for k in vao for o in renderer.resources.objects(k)]
            del mesh, geometry, passes, attributes, faces
            gc.collect()
            renderer.resources.trim()
            assert all(type(o.mglo).__name__ == "InvalidObject" for o in objects) and objects
        assert len(renderer.resources) == before
        assert made == sorted(made) and made[0] < made[-1]  # each frame drew its own, growing sphere


def test_an_owner_dying_inside_an_iteration_over_the_cache_is_safe():
    """A finalizer runs at any allocation, also while the cache walks its entries (found by the
    fuzzer as a KeyError from the ordered table): a death only leaves a note, taken out of the
    table before the next lookup, and its objects are released at the next trim."""
    from glpipe.gpu.resources import ResourceCache

    class Owner:
        pass

    class Handle:
        released = False

        def release(self):
            self.released = True

    cache = ResourceCache()
    owners = [Owner() for _ in range(20)]
    handles = [Handle() for _ in owners]
    for owner, handle in zip(owners, handles):
        cache.get(("vao", id(owner)), lambda h=handle: (h, [h], 10, []), owner)
    del owner
    walked = 0
    for _ in cache._entries.items():  # as release() and trim() walk the table
        walked += 1
        if owners:
            owners.pop()  # the last reference: the finalizer runs now, inside the walk
    assert walked == 20 and not owners
    assert len(cache) == 0 and cache.nbytes == 0
    assert not any(h.released for h in handles)  # no GL call from a finalizer
    cache.trim()
    assert all(h.released for h in handles)


def test_a_new_owner_with_a_dead_owners_id_gets_its_own_entry():
    """CPython gives a new object the address of one just freed, so a mesh's vertex arrays keyed
    by ``id(mesh)`` could be found for the next mesh made there (found by the fuzzer: a scene
    drew another scene's triangles, only when its meshes happened to land at a freed address).
    The lookup takes the dead owners out first."""
    from glpipe.gpu.resources import ResourceCache

    class Owner:
        pass

    cache = ResourceCache()
    first = Owner()
    key = ("vao", id(first))
    assert cache.get(key, lambda: ("first's", [], 10, []), first) == "first's"
    del first  # its finalizer notes the key; the next object may be made at its address
    second = Owner()
    assert cache.get(key, lambda: ("second's", [], 10, []), second) == "second's"
    assert cache.get(key, lambda: ("third's", [], 10, []), second) == "second's"
