"""The shared transform maths: model, view, projection and viewport, for both backends.

Every matrix here is (4, 4) float64 for column vectors (``p_clip = P @ V @ M @ p``). pyrr builds
matrices for row vectors, so its results are transposed on the way in. The GPU path uploads
``matrix.T`` (OpenGL expects column-major memory); the CPU path multiplies the same arrays.
"""
from __future__ import annotations

import math

import numpy as np
import pyrr


def rotation_matrix(degrees_xyz) -> np.ndarray:
    """(4, 4) rotation about x, then y, then z (``Rz @ Ry @ Rx``), angles in degrees, right-handed."""
    ax, ay, az = (math.radians(float(a)) for a in degrees_xyz)
    cx, sx, cy, sy, cz, sz = math.cos(ax), math.sin(ax), math.cos(ay), math.sin(ay), math.cos(az), math.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    m = np.eye(4)
    m[:3, :3] = rz @ ry @ rx
    return m


def model_matrix(translate=(0, 0, 0), rotate=(0, 0, 0), scale=(1, 1, 1)) -> np.ndarray:
    """(4, 4) object-to-world matrix ``T @ R @ S``: scale first, then rotate, then translate."""
    t = pyrr.matrix44.create_from_translation(np.asarray(translate, dtype=np.float64)).T
    s = pyrr.matrix44.create_from_scale(np.asarray(scale, dtype=np.float64)).T
    return t @ rotation_matrix(rotate) @ s


def view_matrix(eye, target, up) -> np.ndarray:
    """(4, 4) world-to-eye matrix; the eye looks down its -z axis, as in OpenGL."""
    return pyrr.matrix44.create_look_at(
        np.asarray(eye, dtype=np.float64), np.asarray(target, dtype=np.float64), np.asarray(up, dtype=np.float64)
    ).T


def perspective_matrix(fov_y_degrees: float, aspect: float, near: float, far: float) -> np.ndarray:
    """(4, 4) the classic glFrustum-style projection; clip z = -w at near, +w at far."""
    return pyrr.matrix44.create_perspective_projection_matrix(fov_y_degrees, aspect, near, far, dtype=np.float64).T


def orthographic_matrix(height: float, aspect: float, near: float, far: float) -> np.ndarray:
    """(4, 4) glOrtho for a view volume ``height`` world units tall, centred on the view axis."""
    half_h = height / 2.0
    half_w = half_h * aspect
    return pyrr.matrix44.create_orthogonal_projection_matrix(-half_w, half_w, -half_h, half_h, near, far, dtype=np.float64).T


def normal_matrix(model: np.ndarray) -> np.ndarray:
    """(3, 3) inverse transpose of the model's linear part: keeps normals perpendicular under scale."""
    return np.linalg.inv(model[:3, :3]).T


def camera_matrices(camera, size) -> tuple[np.ndarray, np.ndarray]:
    """(view, projection) for a ``scene.Camera`` and a framebuffer ``size = (width, height)``."""
    width, height = size
    aspect = width / height
    view = view_matrix(camera.eye, camera.target, camera.up)
    if camera.projection == "orthographic":
        proj = orthographic_matrix(camera.ortho_height, aspect, camera.near, camera.far)
    else:
        proj = perspective_matrix(camera.fov_y, aspect, camera.near, camera.far)
    return view, proj


def window_from_ndc(ndc_xyz: np.ndarray, size) -> np.ndarray:
    """(n, 3) GL window coordinates from (n, 3) normalized device coordinates.

    glViewport(0, 0, W, H) and glDepthRange(0, 1): ``x_w = (x_d + 1) W / 2``, ``z_w = (z_d + 1) / 2``.
    Window y points up: row 0 of a glpipe image is window y = H - 1.
    """
    width, height = size
    out = np.empty_like(ndc_xyz)
    out[:, 0] = (ndc_xyz[:, 0] + 1.0) * (width / 2.0)
    out[:, 1] = (ndc_xyz[:, 1] + 1.0) * (height / 2.0)
    out[:, 2] = (ndc_xyz[:, 2] + 1.0) * 0.5
    return out


def object_matrices(obj, view: np.ndarray, projection: np.ndarray):
    """(model (4, 4), mvp (4, 4), normal (3, 3)) as float32, the exact values both backends use.

    The products are formed in float64 and rounded once, so the GPU's uniforms and the CPU's
    arrays hold the same floats.
    """
    model = model_matrix(obj.translate, obj.rotate, obj.scale)
    mvp = projection @ view @ model
    return model.astype(np.float32), mvp.astype(np.float32), normal_matrix(model).astype(np.float32)


def sky_matrix(camera, size) -> np.ndarray:
    """(4, 4) float32: NDC ``(x_ndc, y_ndc, 1, 1)`` to a point whose xyz / w lies along the world
    view ray through that pixel, as ``inverse(projection @ view-without-translation)`` maps it
    (the far-plane point; the sky shader passes z = w = 1 and uses only the direction).

    Built from the camera's numbers rather than by inverting the projection: that inverse's w is
    (f + n) / 2fn - (f - n) / 2fn = 1 / f, two nearly equal terms that cancel to 0 in float32 once
    far / near passes about 1e7 (and in float64 past 1e16), which made the sky black or flat. Here
    w is 1 and xyz is scaled into [-1, 1]: the same direction, no cancellation.
    """
    width, height = size
    aspect = width / height
    view = view_matrix(camera.eye, camera.target, camera.up)
    if camera.projection == "orthographic":
        # the exact inverse's far-plane point (x w/2, y h/2, -far): parallel rays would all be -z,
        # but the sky has always looked up this point, and far / (h/2) keeps it close to -z
        sx, sy, sz = camera.ortho_height / 2.0 * aspect, camera.ortho_height / 2.0, camera.far
    else:
        # the far-plane point divided by far: (x tan(fov/2) aspect, y tan(fov/2), -1)
        t = math.tan(math.radians(camera.fov_y) / 2.0)
        sx, sy, sz = t * aspect, t, 1.0
    scale = max(sx, sy, sz)
    eye_from_ndc = np.zeros((4, 4))
    eye_from_ndc[0, 0], eye_from_ndc[1, 1], eye_from_ndc[2, 3], eye_from_ndc[3, 3] = sx / scale, sy / scale, -sz / scale, 1.0
    world_from_eye = np.eye(4)
    world_from_eye[:3, :3] = view[:3, :3].T  # the look-at rotation is orthonormal: its inverse is its transpose
    return (world_from_eye @ eye_from_ndc).astype(np.float32)


def object_centre(obj) -> np.ndarray:
    """(3,) float64 world-space centre of an object's bounding box (what transparency sorting
    and dynamic cube maps are measured from)."""
    p = obj.load_mesh().positions.astype(np.float64)
    centre = (p.min(axis=0) + p.max(axis=0)) / 2
    return (model_matrix(obj.translate, obj.rotate, obj.scale) @ np.append(centre, 1.0))[:3]
