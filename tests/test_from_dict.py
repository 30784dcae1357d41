"""Scenes built in Python: the TOML structure as data, validated by the same declaration."""
from __future__ import annotations

import dataclasses
import tomllib

import numpy as np
import pytest

import glpipe
from conftest import SCENES


@pytest.mark.parametrize("name", ["showcase", "texture_perspective", "polygons_and_curves", "transparency"])
def test_from_dict_is_the_scene_file(name):
    path = SCENES / f"{name}.toml"
    data = tomllib.loads(path.read_text())
    made = glpipe.Scene.from_dict(data, base=SCENES)
    loaded = glpipe.load_scene(path)
    assert dataclasses.replace(made, path=None) == dataclasses.replace(loaded, path=None)


def test_python_values_tuples_arrays_and_mesh_objects(gpu):
    import trimesh

    common = {"render": {"size": (64, 48), "cull": "none"}, "camera": {"eye": np.array([1.5, 1.2, 2.5])}}
    as_data = glpipe.Scene.from_dict({**common, "objects": [
        {"mesh": trimesh.creation.box((1.0, 1.0, 1.0)), "rotate": (0, 30, 0), "material": {"diffuse": np.float32([0.9, 0.2, 0.2])}}]})
    as_file = glpipe.Scene.from_dict({**common, "objects": [
        {"mesh": "box", "rotate": [0, 30, 0], "material": {"diffuse": [0.9, 0.2, 0.2]}}]})
    a, b = gpu.render(as_data), gpu.render(as_file)
    # the same unit box: the same pixels covered, at the same depths
    assert a.coverage.sum() > 500 and np.array_equal(a.coverage, b.coverage)
    assert np.abs(a.depth - b.depth).max() < 1e-6
    assert np.array_equal(a.color, glpipe.render(as_data, backend="cpu").color)
    # arrays: one triangle, counter-clockwise, filling the lower-left half of an orthographic view
    tri = glpipe.Scene.from_dict({"render": {"size": (32, 32)}, "lights": [],
                                  "camera": {"projection": "orthographic", "ortho_height": 2.0},
                                  "objects": [{"mesh": {"positions": [[-1, -1, 0], [1, -1, 0], [-1, 1, 0]], "faces": [[0, 1, 2]]}}]})
    frame = gpu.render(tri)
    y, x = np.mgrid[0:32, 0:32]
    below = (x + 0.5) + (31 - y + 0.5) < 32  # window x + y < 32: inside the triangle
    exact = (x + 0.5) + (31 - y + 0.5) == 32
    assert np.array_equal(frame.coverage[~exact], below[~exact])


@pytest.mark.parametrize("data,fragment", [
    ({"objects": [{"mesh": "box", "material": {"shininess": "high"}}]},
     "<dict>: objects[0].material.shininess: expected a finite number, got string 'high'"),
    ({"render": {"sise": 3}}, "<dict>: render.sise: unknown key"),
    ({"objects": [{"mesh": 42}]}, "objects[0].mesh: expected a primitive's name"),
    ({"objects": [{"mesh": {"positions": [[0, 0, 0]], "colour": 1}}]}, "objects[0].mesh: expected a dict of arrays"),
    ({"lights": [{}] * 17}, "lights: expected at most 16 lights"),
    ("not a dict", "expected the scene as a dict"),
])
def test_bad_data_names_the_key(data, fragment):
    with pytest.raises(glpipe.SceneError) as caught:
        glpipe.Scene.from_dict(data)
    assert fragment in str(caught.value) and "\n" not in str(caught.value)
