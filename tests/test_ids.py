"""Object ids: object index + 1 of the opaque object each pixel shows, on both backends alike."""
from __future__ import annotations

import numpy as np
import pytest

import glpipe
from conftest import pixel_centres, run_cli, scene_from

# two squares side by side in an orthographic view (object 0 left, 1 right), a glass square over
# both and a 2D line: neither of the last two has an id
SCENE = """
[render]
size = [48, 32]
cull = "none"
[camera]
eye = [0.0, 0.0, 3.0]
projection = "orthographic"
ortho_height = 2.0
[[objects]]
mesh = "plane"
rotate = [90.0, 0.0, 0.0]
params = { size = [1.0, 1.0] }
translate = [-0.75, 0.0, 0.0]
[[objects]]
mesh = "plane"
rotate = [90.0, 0.0, 0.0]
params = { size = [1.0, 1.0] }
translate = [0.75, 0.0, 0.0]
[[objects]]
mesh = "plane"
rotate = [90.0, 0.0, 0.0]
params = { size = [3.0, 0.5] }
translate = [0.0, 0.0, 0.5]
[objects.material]
opacity = 0.5
[[shapes]]
type = "line"
points = [[0, 2], [47, 2]]
"""


def expected_ids():
    """From the geometry: the view spans x in [-1.5, 1.5], y in [-1, 1]; squares of side 1."""
    x, y = pixel_centres(48, 32)
    wx, wy = (x / 48) * 3 - 1.5, (y / 32) * 2 - 1
    ids = np.zeros((32, 48), np.uint32)
    inside_y = np.abs(wy) < 0.5
    ids[inside_y & (np.abs(wx + 0.75) < 0.5)] = 1
    ids[inside_y & (np.abs(wx - 0.75) < 0.5)] = 2
    return ids[::-1]  # pixel_centres counts rows from the bottom; a Frame's row 0 is the top


@pytest.mark.parametrize("backend", ["gpu", "cpu"])
def test_ids_name_the_opaque_object_at_each_pixel(gpu, backend):
    scene = scene_from(SCENE)
    frame = glpipe.render(scene, backend=backend, ids=True)
    assert frame.ids.dtype == np.uint32 and frame.ids.shape == (32, 48)
    expected = expected_ids()
    x, y = pixel_centres(48, 32)
    # centres exactly on a square's edge may go either way (the fill rule): leave those out
    on_edge = np.isclose(np.abs((x / 48) * 3 - 1.5 + 0.75), 0.5) | np.isclose(np.abs((x / 48) * 3 - 1.5 - 0.75), 0.5)
    assert np.array_equal(frame.ids[~on_edge[::-1]], expected[~on_edge[::-1]])
    assert set(np.unique(frame.ids)) == {0, 1, 2}  # the glass (object 2) and the line have none
    # asking for ids changes nothing else
    plain = glpipe.render(scene, backend=backend)
    assert plain.ids is None and np.array_equal(plain.color, frame.color)


def test_both_backends_agree_on_ids_of_shipped_scenes(gpu):
    for name in ("showcase", "primitives", "bsp_painter", "abuffer", "dynamic_reflection"):
        scene = glpipe.load_scene(name).with_size((96, 72))
        g, c = glpipe.render(scene, ids=True), glpipe.render(scene, backend="cpu", ids=True)
        assert np.array_equal(g.ids, c.ids), name
        assert g.ids.max() == max(i + 1 for i, o in enumerate(scene.objects) if not o.material.transparent), name


def test_ids_out(tmp_path):
    from PIL import Image

    (tmp_path / "s.toml").write_text(SCENE)
    for name in ("ids.png", "ids.npy"):
        assert run_cli("render", tmp_path / "s.toml", "-o", tmp_path / "c.png", "--ids-out", tmp_path / name).returncode == 0
    assert np.array_equal(np.load(tmp_path / "ids.npy"), np.asarray(Image.open(tmp_path / "ids.png")).astype(np.uint32))
    assert set(np.unique(np.load(tmp_path / "ids.npy"))) == {0, 1, 2}
    bad = run_cli("render", tmp_path / "s.toml", "-o", tmp_path / "c.png", "--ids-out", tmp_path / "ids.jpg")
    assert bad.returncode == 2 and "object-id file suffix" in bad.stderr
