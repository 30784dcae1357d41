"""Camera intrinsics and pose, and depth as linear or Euclidean distances, on both backends.

Expected pixels and distances come from the pinhole equation and the geometry, computed here
independently of glpipe.camera.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import glpipe
from conftest import run_cli

W, H = 64, 48
OBJECTS = [{"mesh": "icosphere"}, {"mesh": "box", "translate": [0.8, 0.3, -1.0], "rotate": [10, 30, 0]}]
BACKENDS = ["gpu", "cpu"]


def _render(scene, backend):
    return glpipe.render(scene, backend=backend, gl="egl" if backend == "gpu" else None)


def look_at_pose(eye, target, up) -> np.ndarray:
    """(4, 4) camera-to-world: columns x = right, y = up, z = backwards (the eye looks down -z), t = eye."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    back = (eye - target) / np.linalg.norm(eye - target)
    right = np.cross(up, back)
    right /= np.linalg.norm(right)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = right, np.cross(back, right), back, eye
    return pose


@pytest.mark.parametrize("backend", BACKENDS)
def test_intrinsics_equal_to_a_fov_render_the_same_image(gl, backend):
    fov = 40.0
    focal = (H / 2) / math.tan(math.radians(fov) / 2)
    common = {"render": {"size": [W, H]}, "environment": {"cubemap": "debug_faces"}, "objects": OBJECTS}
    by_fov = glpipe.Scene.from_dict({**common, "camera": {"eye": [0.5, 0.6, 3.0], "fov_y": fov}})
    by_intrinsics = glpipe.Scene.from_dict(
        {**common, "camera": {"eye": [0.5, 0.6, 3.0], "intrinsics": [focal, focal, (W - 1) / 2, (H - 1) / 2]}})
    a, b = _render(by_fov, backend), _render(by_intrinsics, backend)
    assert a.coverage.sum() > 300
    # the same projection up to float64 rounding: the same pixels, sky included
    assert np.array_equal(a.coverage, b.coverage)
    assert np.abs(a.color.astype(int) - b.color).max() <= 1
    assert np.abs(a.depth - b.depth).max() < 1e-6


@pytest.mark.parametrize("backend", BACKENDS)
def test_off_centre_principal_point_puts_a_square_where_the_pinhole_equation_says(gl, backend):
    fx, fy, cx, cy = 50.0, 60.0, 20.3, 30.1
    # a square facing the camera (at the origin, looking down -z) whose edges land at these
    # columns and rows (OpenCV's pixel coordinates: centres at whole numbers), a quarter pixel
    # from any centre, so that the GL fill rule's covered set is unambiguous
    u0, u1, v0, v1 = 8.25, 17.75, 33.25, 40.75
    depth = 4.0
    # u = fx X / Z + cx, v = fy Y / Z + cy in OpenCV's frame (y down, z forward); GL's eye has y up, z back
    x0, x1 = ((u - cx) * depth / fx for u in (u0, u1))
    y0, y1 = (-(v - cy) * depth / fy for v in (v0, v1))
    quad = {"positions": [[x0, y1, -depth], [x1, y1, -depth], [x1, y0, -depth], [x0, y0, -depth]],
            "faces": [[0, 1, 2], [0, 2, 3]]}
    scene = glpipe.Scene.from_dict({"render": {"size": [W, H], "cull": "none"}, "camera": {
        "intrinsics": [fx, fy, cx, cy], "pose": np.eye(4).tolist()}, "objects": [{"mesh": quad}]})
    frame = _render(scene, backend)
    rows, cols = np.mgrid[0:H, 0:W]
    expected = (cols > u0) & (cols < u1) & (rows > v0) & (rows < v1)
    assert expected.sum() == 9 * 7
    assert np.array_equal(frame.coverage, expected)


@pytest.mark.parametrize("backend", BACKENDS)
def test_pose_equal_to_look_at_renders_the_same_image(gl, backend):
    eye, target, up = [2.0, 1.5, 3.0], [0.0, 0.2, 0.0], [0.0, 1.0, 0.0]
    common = {"render": {"size": [W, H]}, "environment": {"cubemap": "debug_faces"}, "objects": OBJECTS,
              "lights": [{"type": "point", "position": [2, 3, 2]}]}
    by_look_at = glpipe.Scene.from_dict({**common, "camera": {"eye": eye, "target": target, "up": up}})
    by_pose = glpipe.Scene.from_dict({**common, "camera": {"pose": look_at_pose(eye, target, up)}})
    # the pose also places the eye that lighting, sorting and the BSP walk use
    assert np.allclose(by_pose.camera.eye, eye)
    a, b = _render(by_look_at, backend), _render(by_pose, backend)
    assert a.coverage.sum() > 300
    assert np.array_equal(a.coverage, b.coverage)
    assert np.abs(a.color.astype(int) - b.color).max() <= 1


def test_intrinsics_scale_with_the_render_size(gl):
    scene = glpipe.Scene.from_dict({"render": {"size": [W, H]}, "camera": {"intrinsics": [50, 60, 20.3, 30.1]},
                                    "objects": OBJECTS})
    doubled = scene.with_size((2 * W, 2 * H))
    # the principal point keeps its place on the picture: (c + 1/2) doubles, pixel centres at whole numbers
    assert doubled.camera.intrinsics == (100.0, 120.0, 41.1, 60.7)
    small, large = _render(scene, "gpu"), _render(doubled, "gpu")
    assert abs(large.coverage.mean() - small.coverage.mean()) < 0.01


def test_sky_rays_follow_an_off_centre_camera():
    """The sky's NDC-to-direction matrix against the inverse of projection @ view, in float64."""
    from glpipe.camera import sky_matrix

    scene = glpipe.Scene.from_dict({"render": {"size": [W, H]}, "camera": {
        "intrinsics": [50, 60, 5.0, 40.0], "pose": look_at_pose([1, 2, 3], [0, 0, 0], [0, 1, 0]).tolist()}})
    fx, fy, cx, cy = scene.camera.intrinsics
    pose = np.asarray(scene.camera.pose)
    sky = sky_matrix(scene.camera, scene.size).astype(np.float64)
    for u, v in [(0, 0), (63, 0), (10, 47), (31.5, 23.5)]:
        x_ndc, y_ndc = 2 * (u + 0.5) / W - 1, 2 * (H - v - 0.5) / H - 1
        ray = sky @ [x_ndc, y_ndc, 1.0, 1.0]
        # the pinhole ray through (u, v) in OpenCV's frame, turned into GL's eye frame, then world
        eye_ray = np.array([(u - cx) / fx, -(v - cy) / fy, -1.0])
        world_ray = pose[:3, :3] @ eye_ray
        got = ray[:3] / ray[3]
        assert np.allclose(got / np.linalg.norm(got), world_ray / np.linalg.norm(world_ray), atol=1e-6)


def _wall(distance: float, camera: dict, size=(W, H)):
    """A wall at z = 0 filling the view of a camera at z = ``distance`` looking down -z."""
    wall = {"positions": [[-50, -50, 0], [50, -50, 0], [50, 50, 0], [-50, 50, 0]], "faces": [[0, 1, 2], [0, 2, 3]]}
    return glpipe.Scene.from_dict({"render": {"size": list(size)}, "camera": {"eye": [0, 0, distance], **camera},
                                   "objects": [{"mesh": wall}]})


@pytest.mark.parametrize("backend", BACKENDS)
def test_linear_depth_and_distance_of_a_wall(gl, backend):
    d, fov = 5.0, 50.0
    frame = _render(_wall(d, {"fov_y": fov}), backend)
    assert frame.coverage.all()
    # window z of a 24- or 32-bit depth buffer: about 1e-7, times d^2 (f - n) / (f n) = 250
    assert np.allclose(frame.linear_depth, d, rtol=1e-4)
    t = math.tan(math.radians(fov) / 2)
    cols, rows = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    slope_x = (2 * cols / W - 1) * t * W / H
    slope_y = (1 - 2 * rows / H) * t
    assert np.allclose(frame.distance, d * np.sqrt(1 + slope_x ** 2 + slope_y ** 2), rtol=1e-4)
    assert frame.depth_as("window") is frame.depth


@pytest.mark.parametrize("backend", BACKENDS)
def test_distance_through_an_off_centre_camera_and_background(gl, backend):
    fx, fy, cx, cy = 40.0, 45.0, 10.0, 35.0
    scene = _wall(3.0, {"intrinsics": [fx, fy, cx, cy]})
    frame = _render(scene, backend)
    cols, rows = np.meshgrid(np.arange(W), np.arange(H))
    expected = 3.0 * np.sqrt(1 + ((cols - cx) / fx) ** 2 + ((rows - cy) / fy) ** 2)
    assert np.allclose(frame.distance, expected, rtol=1e-4)
    empty = _render(glpipe.Scene.from_dict({"render": {"size": [16, 16]}}), backend)
    assert np.isinf(empty.linear_depth).all() and np.isinf(empty.distance).all() and (empty.depth == 1.0).all()


def test_orthographic_linear_depth(gl):
    frame = _render(_wall(7.0, {"projection": "orthographic", "ortho_height": 4.0}), "gpu")
    assert np.allclose(frame.linear_depth, 7.0, rtol=1e-4)
    # the eye's own position is the ray's origin only in perspective: here each pixel's own point
    cols, rows = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    x, y = (2 * cols / W - 1) * 2.0 * W / H, (1 - 2 * rows / H) * 2.0
    assert np.allclose(frame.distance, np.sqrt(49 + x ** 2 + y ** 2), rtol=1e-4)


def test_cli_depth_kind(tmp_path):
    scene = tmp_path / "wall.toml"
    scene.write_text('[render]\nsize = [32, 24]\n[camera]\neye = [0.0, 0.0, 4.0]\nnear = 1.0\n'
                     '[[objects]]\nmesh = "plane"\nrotate = [90.0, 0.0, 0.0]\nscale = 20.0\n')
    result = run_cli("render", scene, "-o", tmp_path / "c.png", "--depth-out", tmp_path / "d.npy", "--depth-kind", "linear")
    assert result.returncode == 0, result.stderr
    linear = np.load(tmp_path / "d.npy")
    assert linear.dtype == np.float32 and linear.shape == (24, 32)
    assert np.allclose(linear, 4.0, rtol=1e-4)
    refused = run_cli("render", scene, "-o", tmp_path / "c2.png", "--depth-out", tmp_path / "d.png", "--depth-kind",
                      "distance")
    assert refused.returncode == 2 and "d.png: expected .npy or .tif for distance depth" in refused.stderr
    assert not (tmp_path / "c2.png").exists() and len(refused.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("camera,fragment", [
    ('intrinsics = [50.0, 50.0, 10.0, 10.0]\nfov_y = 30.0', "camera.fov_y: expected no fov_y with intrinsics"),
    ('intrinsics = [-50.0, 50.0, 10.0, 10.0]', "camera.intrinsics: expected [fx, fy, cx, cy] with fx > 0"),
    ('intrinsics = [50.0, 50.0, 10.0]', "camera.intrinsics: expected an array of 4 finite numbers"),
    ('intrinsics = [50.0, 50.0, 10.0, 10.0]\nprojection = "orthographic"',
     'camera.intrinsics: expected projection = "perspective"'),
    ('intrinsics = [1e9, 1e9, 10.0, 10.0]', "camera.intrinsics: expected fy at most"),
    ('pose = [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 3], [0, 0, 0, 1]]', "camera.pose: expected a camera-to-world matrix"),
    ('pose = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, 3], [0, 0, 0, 1]]', "camera.pose: expected a camera-to-world matrix"),
    ('pose = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 3]]', "camera.pose: expected 4 rows of 4 finite numbers"),
    ('pose = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 3], [0, 0, 0, 1]]\neye = [0.0, 0.0, 1.0]',
     "camera.eye: expected no eye with pose"),
])
def test_bad_intrinsics_and_pose_exit_2_naming_the_key(tmp_path, camera, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(f"[camera]\n{camera}\n")
    result = run_cli("render", path, "-o", tmp_path / "out.png")
    assert result.returncode == 2, result.stderr
    assert fragment in result.stderr and f"{path}:" in result.stderr, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
