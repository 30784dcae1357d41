"""Clipping must not change the picture (spec 13.7.1): noperspective attributes stay linear in
window space, so a clipped view equals the matching crop of a wider view that clips nothing."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import glpipe
from glpipe.cpu import clipping
from conftest import scene_from

# a floor seen from above at 45 degrees: it crosses the bottom corners of the view, and a view
# three times as wide (same pixel centres in its middle) holds all of it
FLOOR = """
lights = []
[render]
size = [64, 48]
perspective_correct = {perspective}
cull = "none"
[camera]
eye = [0.0, 2.0, 2.0]
fov_y = 50.0
[lighting]
ambient = [1.0, 1.0, 1.0]
[[objects]]
mesh = "plane"
params = {{ size = [3.0, 3.0] }}
[objects.material]
texture = "uv_grid"
texture_filter = "nearest"
ambient = [1.0, 1.0, 1.0]
specular = [0.0, 0.0, 0.0]
"""


def wider(scene, k: int):
    """The same camera with k times the pixels and tan(fov / 2) times k: the centre crop of its
    picture has exactly the pixel centres of ``scene``'s."""
    fov = math.degrees(2 * math.atan(k * math.tan(math.radians(scene.camera.fov_y / 2))))
    w, h = scene.size
    return dataclasses.replace(scene, camera=dataclasses.replace(scene.camera, fov_y=fov),
                               render=dataclasses.replace(scene.render, size=(k * w, k * h)))


@pytest.mark.parametrize("perspective", ["false", "true"])
def test_clipped_view_is_the_crop_of_an_unclipped_one(perspective):
    scene = scene_from(FLOOR.format(perspective=perspective))
    narrow = glpipe.render(scene, backend="cpu")
    wide = glpipe.render(wider(scene, 3), backend="cpu")
    w, h = scene.size
    crop = wide.color[h:2 * h, w:2 * w]
    assert narrow.coverage.sum() > 1500
    assert (wide.coverage[:h].sum() + wide.coverage[2 * h:].sum()) > 0  # the wide view holds more floor
    # the floor leaves the narrow view at both bottom corners: its triangles were clipped
    assert narrow.coverage[-1, 0] and narrow.coverage[-1, -1]
    assert np.array_equal(narrow.coverage, wide.coverage[h:2 * h, w:2 * w])
    assert np.array_equal(narrow.color, crop)


def affine_at(window_xy: np.ndarray, values: np.ndarray, point: np.ndarray) -> np.ndarray:
    """The affine function of window position through three (x, y) -> value pairs, at ``point``,
    in float64: what a noperspective attribute is over its triangle."""
    a = np.c_[window_xy, np.ones(3)]
    coefficients = np.linalg.solve(a, values)
    return np.r_[point, 1.0] @ coefficients


def test_noperspective_values_at_new_vertices_are_the_window_space_affine_function():
    """For triangles crossing the view volume's sides and reaching behind the eye, every vertex
    the clipper makes carries the value of the unclipped triangle's window-space affine function."""
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(300):
        clip = np.c_[rng.uniform(-3, 3, (3, 3)), rng.uniform(-0.6, 2.0, 3)].astype(np.float32)
        values = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        window = clip[:, :2].astype(np.float64) / clip[:, 3:4]
        if np.linalg.matrix_rank(np.c_[window, np.ones(3)]) < 3 or np.abs(clip[:, 3]).min() < 0.05:
            continue
        mask = int(np.bitwise_or.reduce(clipping.outcodes(clip)))
        if mask == 0:
            continue
        result = clipping.clip_polygon(clip, values, mask, perspective=False)
        if result is None:
            continue
        new_clip, new_values = result
        for c, v in zip(new_clip, new_values):
            expected = affine_at(window, values.astype(np.float64), c[:2].astype(np.float64) / c[3])
            scale = max(1.0, np.abs(values).max())
            assert np.abs(v - expected).max() < 2e-4 * scale * max(1.0, np.abs(c[:2] / c[3]).max())
            checked += 1
    assert checked > 300
