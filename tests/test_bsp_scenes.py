"""[render] hidden_surface = "bsp": the painter's algorithm over the BSP tree, on both backends."""
from __future__ import annotations

import numpy as np
import pytest

import glpipe
import glpipe.painter as painter
from conftest import SCENES, scene_from


def differing(a, b, step=2):
    return (np.abs(a.color.astype(int) - b.color.astype(int)).max(axis=2) > step).mean()


@pytest.mark.parametrize("backend", ["gpu", "cpu"])
def test_painter_over_bsp_equals_zbuffer(backend):
    bsp = glpipe.render(glpipe.load_scene(SCENES / "bsp_painter.toml"), backend=backend)
    zbuffer = glpipe.render(glpipe.load_scene(SCENES / "bsp_zbuffer.toml"), backend=backend)
    assert differing(bsp, zbuffer) < 0.005
    assert (bsp.depth == 1.0).all()  # the depth test is off, so nothing writes depth
    assert zbuffer.coverage.mean() > 0.1


@pytest.mark.parametrize("backend", ["gpu", "cpu"])
def test_the_order_is_what_hides_surfaces(backend, monkeypatch):
    """The same runs drawn front to back instead are badly wrong: the tree's order does the work."""
    scene = glpipe.load_scene(SCENES / "bsp_painter.toml")
    zbuffer = glpipe.render(glpipe.load_scene(SCENES / "bsp_zbuffer.toml"), backend=backend)
    original = painter.runs
    monkeypatch.setattr(painter, "runs", lambda s: list(reversed(original(s))))
    painter._geometry_tree.cache_clear()
    # a different eye makes a new scene value, so the GPU prepares (and orders) it afresh
    import dataclasses
    nudged = dataclasses.replace(scene, camera=dataclasses.replace(scene.camera, fov_y=45.0001))
    wrong = glpipe.render(nudged, backend=backend)
    assert differing(wrong, zbuffer) > 0.05


def test_bsp_mode_limits(tmp_path):
    """Refused when the scene is loaded, naming the key and its line (not when it is rendered)."""
    text = '[render]\nhidden_surface = "bsp"\n[[objects]]\nmesh = "box"\n[objects.material]\nopacity = 0.5\n'
    with pytest.raises(glpipe.SceneError, match="opaque objects") as caught:
        scene_from(text)
    assert "inline.toml:6: objects[0].material.opacity" in str(caught.value)
    with pytest.raises(glpipe.SceneError, match="at most 8192 triangles"):
        scene_from('[render]\nhidden_surface = "bsp"\n[[objects]]\nmesh = "icosphere"\nparams = { subdivisions = 5 }\n')


def test_the_faces_of_a_dynamic_cube_map_share_the_frames_tree():
    """The tree depends on the objects' geometry, not on the eye or the materials: a mirror's six
    faces (the other objects, their own mirrors turned off) are one more tree, not six."""
    text = ('[render]\nsize = [24, 20]\nhidden_surface = "bsp"\n'
            '[[objects]]\nmesh = "box"\n[objects.material]\nenvironment = "scene"\nreflectivity = 0.5\ncubemap_size = 8\n'
            '[[objects]]\nmesh = "torus"\ntranslate = [1.5, 0, 0]\n[objects.params]\nmajor_segments = 8\nminor_segments = 6\n[objects.material]\nenvironment = "scene"\nreflectivity = 0.5\ncubemap_size = 8\n')
    scene = scene_from(text)
    painter._geometry_tree.cache_clear()
    glpipe.render(scene, backend="cpu")
    # the frame (both objects), the box's faces (the torus), the torus's faces (the box)
    assert painter._geometry_tree.cache_info().misses == 3
    assert painter._geometry_tree.cache_info().hits == 10  # 13 views in all
