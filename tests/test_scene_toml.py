"""Scene.to_toml round-trips through the loader; Scene.with_keys changes keys as the loader checks them."""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

import glpipe
from glpipe.frame import write_png
from conftest import SCENES

SHIPPED = sorted(SCENES.glob("**/*.toml"))


@pytest.mark.parametrize("path", SHIPPED, ids=[str(p.relative_to(SCENES)) for p in SHIPPED])
def test_every_shipped_scene_round_trips(path):
    scene = glpipe.load_scene(path)
    text = scene.to_toml()
    again = glpipe.Scene.from_dict(tomllib.loads(text))
    assert again == scene
    # and as a file of its own, read from another folder: every file is named by its absolute path
    assert glpipe.parse_scene(text, "/nonexistent/elsewhere.toml") == scene


def test_round_trip_of_what_the_shipped_scenes_do_not_use(tmp_path):
    folder = tmp_path / 'a "quoted" folder, é'
    folder.mkdir()
    write_png(folder / "tex.png", np.full((4, 4, 4), 200, np.uint8))
    pose = np.eye(4)
    pose[:3, 3] = (0.5, 0.25, 4.0)
    scene = glpipe.Scene.from_dict({
        "lights": [],
        "render": {"size": [40, 30], "shading": "flat"},
        "camera": {"intrinsics": [30.0, 31.0, 18.5, 12.25], "pose": pose, "near": 1e-3, "far": 1e6},
        "objects": [{"mesh": "box", "material": {"texture": "tex.png", "ambient": [0.1, 0.2, 0.3], "opacity": 0.5}}],
        "shapes": [{"type": "curve", "expression": "x*x + y*y - 0.25", "color": [1, 0, 0, 1]},
                   {"type": "line", "points": [[1, 2], [30, 20]]}],
        "clip": {"window": [2, 2, 38, 28]},
        "compare": {"channel": 3},
    }, base=folder)
    text = scene.to_toml()
    assert "lights = []" in text.splitlines()[0]
    again = glpipe.Scene.from_dict(tomllib.loads(text))
    assert again == scene
    assert again.lights == () and again.camera.pose == scene.camera.pose and again.shapes[1].points == ((1, 2), (30, 20))
    assert again.objects[0].material.texture == folder / "tex.png"
    # what a scene does not say is not written: the defaults stay the loader's
    assert "fov_y" not in text and "eye" not in text and "cull" not in text


def test_a_mesh_given_as_data_is_a_clear_error():
    scene = glpipe.Scene.from_dict({"objects": [
        {"mesh": "box"}, {"mesh": {"positions": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "faces": [[0, 1, 2]]}}]})
    with pytest.raises(glpipe.SceneError, match=r"objects\[1\]\.mesh: a mesh given as data \(Mesh\) has no file") as caught:
        scene.to_toml()
    assert "export" in str(caught.value) and "\n" not in str(caught.value)


def test_with_keys_changes_what_it_names_and_nothing_else():
    scene = glpipe.load_scene(SCENES / "showcase.toml")
    swept = scene.with_keys({"camera.fov_y": 30, "render.shading": "flat", "objects[1].material.diffuse": [1, 0, 0]})
    assert swept.camera.fov_y == 30.0 and swept.render.shading == "flat"
    assert swept.objects[1].material.diffuse == (1.0, 0.0, 0.0)
    # the file gives no k_a, so k_a follows k_d, as it would had the file said diffuse = [1, 0, 0]
    assert swept.objects[1].material.ambient == (1.0, 0.0, 0.0)
    assert swept.path == scene.path
    import dataclasses

    assert dataclasses.replace(swept.camera, fov_y=scene.camera.fov_y) == scene.camera
    assert swept.objects[0] == scene.objects[0] and swept.lights == scene.lights
    # None: back to the default
    assert scene.with_keys({"camera.fov_y": None}).camera.fov_y == 45.0
    assert scene.with_keys({}) == scene


@pytest.mark.parametrize("changes,fragment", [
    ({"camera.fov_y": "wide"}, "camera.fov_y: expected a finite number, got string 'wide'"),
    ({"render.shading": "toon"}, 'render.shading: expected one of "flat" | "gouraud" | "phong"'),
    ({"camera.fov": 30}, "camera.fov: unknown key"),
    ({"objects[9].scale": 2}, "objects[9].scale: the scene has no objects[9] (it has 5)"),
    ({"camera..fov_y": 2}, "expected a key path such as camera.fov_y"),
])
def test_with_keys_refuses_what_the_loader_refuses(changes, fragment):
    scene = glpipe.load_scene(SCENES / "showcase.toml")
    with pytest.raises(glpipe.SceneError) as caught:
        scene.with_keys(changes)
    assert fragment in str(caught.value) and "\n" not in str(caught.value)


def test_with_keys_keeps_a_mesh_given_as_data_and_resolves_files_beside_the_scene(tmp_path, gpu):
    import trimesh

    scene = glpipe.Scene.from_dict({"render": {"size": [32, 32]}, "objects": [{"mesh": trimesh.creation.box((1, 1, 1))}]})
    moved = scene.with_keys({"objects[0].translate": [0.25, 0, 0]})
    assert moved.objects[0].mesh_object is scene.objects[0].mesh_object
    a, b = gpu.render(scene), gpu.render(moved)
    # a quarter unit right at distance ~2.5 with a 45-degree view 32 pixels wide: the box's right edge moves right
    assert np.flatnonzero(b.coverage.any(axis=0)).max() > np.flatnonzero(a.coverage.any(axis=0)).max()
    write_png(tmp_path / "t.png", np.zeros((2, 2, 4), np.uint8))
    (tmp_path / "s.toml").write_text('[[objects]]\nmesh = "box"\n')
    textured = glpipe.load_scene(tmp_path / "s.toml").with_keys({"objects[0].material.texture": "t.png"})
    assert textured.objects[0].material.texture == (tmp_path / "t.png").resolve()


def test_a_comparison_shows_in_a_notebook_as_verdict_metrics_and_composite(gpu):
    import base64
    import html.parser
    import io

    from PIL import Image

    scene = glpipe.load_scene(SCENES / "phong_sphere.toml").with_size((32, 32))
    good = gpu.render(scene)
    broken = good.color.copy()
    broken[8:12, 8:12] = 0
    result = glpipe.compare(good.color, broken, labels=("approved", "new <build>"))
    page = result._repr_html_()

    class Reader(html.parser.HTMLParser):
        cells, images, text = [], [], []

        def handle_starttag(self, tag, attrs):
            if tag == "img":
                self.images.append(dict(attrs)["src"])

        def handle_data(self, data):
            self.text.append(data)

    reader = Reader()
    reader.feed(page)
    text = " ".join(reader.text)
    assert "approved vs new <build>" in text and "failed" in text  # escaped in the page, read back as written
    assert f"pixels_over_tol {result.pixels_over_tol}" in " ".join(t.strip() for t in reader.text if t.strip())
    (src,) = reader.images
    picture = Image.open(io.BytesIO(base64.b64decode(src.removeprefix("data:image/png;base64,"))))
    assert picture.size == tuple(result.composite().shape[1::-1])
