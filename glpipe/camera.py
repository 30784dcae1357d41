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


def intrinsics_matrix(intrinsics, size, near: float, far: float) -> np.ndarray:
    """(4, 4) the perspective projection of a pinhole camera ``intrinsics = (fx, fy, cx, cy)``
    in pixels of ``size = (W, H)``, OpenCV's convention: a point (X, Y, Z) in OpenCV's camera
    frame (x right, y down, z forward) lands at column ``u = fx X / Z + cx``, row
    ``v = fy Y / Z + cy``, with pixel centres at whole (u, v) and row 0 the top of the image.

    OpenGL's eye frame is the same camera turned about x (x = X, y = -Y, z = -Z), and a pixel
    centre (u, v) is at window ``x_w = u + 1/2``, ``y_w = H - (v + 1/2)`` (window y points up).
    So ``x_ndc = 2 x_w / W - 1 = (2 fx / W) x / (-z) + 1 - 2 (cx + 1/2) / W``, which is the first
    row below over w = -z; the second row likewise; z and w are glFrustum's. With
    ``fx = fy = (H / 2) / tan(fov_y / 2)``, ``cx = (W - 1) / 2``, ``cy = (H - 1) / 2`` this is
    :func:`perspective_matrix` of that fov_y.
    """
    fx, fy, cx, cy = (float(v) for v in intrinsics)
    width, height = size
    m = np.zeros((4, 4))
    m[0, 0] = 2.0 * fx / width
    m[0, 2] = 1.0 - 2.0 * (cx + 0.5) / width
    m[1, 1] = 2.0 * fy / height
    m[1, 2] = 2.0 * (cy + 0.5) / height - 1.0
    m[2, 2] = -(far + near) / (far - near)
    m[2, 3] = -2.0 * far * near / (far - near)
    m[3, 2] = -1.0
    return m


def scale_intrinsics(intrinsics, old_size, new_size) -> tuple[float, float, float, float]:
    """``(fx, fy, cx, cy)`` for an image of ``new_size`` showing what ``old_size`` showed: the
    focal lengths scale with the size, the principal point's distance from the image's corner
    (``c + 1/2``: pixel centres are at whole numbers) too."""
    sx, sy = new_size[0] / old_size[0], new_size[1] / old_size[1]
    fx, fy, cx, cy = (float(v) for v in intrinsics)
    return (fx * sx, fy * sy, (cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5)


def fov_y_of_intrinsics(intrinsics, height: int) -> float:
    """The vertical field of view in degrees of a centred camera with focal length ``fy``."""
    return math.degrees(2.0 * math.atan(height / 2.0 / float(intrinsics[1])))


def pose_view_matrix(pose) -> np.ndarray:
    """(4, 4) world-to-eye matrix of a rigid camera-to-world ``pose`` (4 rows of 4): its inverse,
    ``[R^T, -R^T t]``, formed exactly rather than by a general inversion."""
    m = np.asarray(pose, dtype=np.float64)
    rotation_t = m[:3, :3].T
    view = np.eye(4)
    view[:3, :3] = rotation_t
    view[:3, 3] = -rotation_t @ m[:3, 3]
    return view


def normal_matrix(model: np.ndarray) -> np.ndarray:
    """(3, 3) inverse transpose of the model's linear part: keeps normals perpendicular under scale."""
    return np.linalg.inv(model[:3, :3]).T


def camera_matrices(camera, size) -> tuple[np.ndarray, np.ndarray]:
    """(view, projection) for a ``scene.Camera`` and a framebuffer ``size = (width, height)``."""
    width, height = size
    aspect = width / height
    view = camera_view(camera)
    if camera.projection == "orthographic":
        proj = orthographic_matrix(camera.ortho_height, aspect, camera.near, camera.far)
    elif getattr(camera, "intrinsics", None) is not None:
        proj = intrinsics_matrix(camera.intrinsics, size, camera.near, camera.far)
    else:
        proj = perspective_matrix(camera.fov_y, aspect, camera.near, camera.far)
    return view, proj


def camera_view(camera) -> np.ndarray:
    """(4, 4) world-to-eye matrix of a ``scene.Camera``: its pose's inverse, or its look-at."""
    if getattr(camera, "pose", None) is not None:
        return pose_view_matrix(camera.pose)
    return view_matrix(camera.eye, camera.target, camera.up)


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
    view = camera_view(camera)
    offset_x = offset_y = 0.0
    if camera.projection == "orthographic":
        # the exact inverse's far-plane point (x w/2, y h/2, -far): parallel rays would all be -z,
        # but the sky has always looked up this point, and far / (h/2) keeps it close to -z
        sx, sy, sz = camera.ortho_height / 2.0 * aspect, camera.ortho_height / 2.0, camera.far
    elif getattr(camera, "intrinsics", None) is not None:
        # x_ndc = P00 x / (-z) - P02 (intrinsics_matrix): the ray through x_ndc has
        # x / (-z) = (x_ndc + P02) / P00, and likewise y
        p = intrinsics_matrix(camera.intrinsics, size, camera.near, camera.far)
        sx, sy, sz = 1.0 / p[0, 0], 1.0 / p[1, 1], 1.0
        offset_x, offset_y = p[0, 2] / p[0, 0], p[1, 2] / p[1, 1]
    else:
        # the far-plane point divided by far: (x tan(fov/2) aspect, y tan(fov/2), -1)
        t = math.tan(math.radians(camera.fov_y) / 2.0)
        sx, sy, sz = t * aspect, t, 1.0
    scale = max(sx, sy, sz, abs(offset_x), abs(offset_y))
    eye_from_ndc = np.zeros((4, 4))
    eye_from_ndc[0, 0], eye_from_ndc[1, 1], eye_from_ndc[2, 3], eye_from_ndc[3, 3] = sx / scale, sy / scale, -sz / scale, 1.0
    eye_from_ndc[0, 3], eye_from_ndc[1, 3] = offset_x / scale, offset_y / scale
    world_from_eye = np.eye(4)
    world_from_eye[:3, :3] = view[:3, :3].T  # the look-at rotation is orthonormal: its inverse is its transpose
    return (world_from_eye @ eye_from_ndc).astype(np.float32)


def object_centre(obj) -> np.ndarray:
    """(3,) float64 world-space centre of an object's bounding box (what transparency sorting
    and dynamic cube maps are measured from)."""
    p = obj.load_mesh().positions.astype(np.float64)
    centre = (p.min(axis=0) + p.max(axis=0)) / 2
    return (model_matrix(obj.translate, obj.rotate, obj.scale) @ np.append(centre, 1.0))[:3]


DEPTH_KINDS = ("window", "linear", "distance")


def eye_points(depth: np.ndarray, projection: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, z), each (H, W) float64: the eye-space positions of the pixel centres of a (H, W)
    window-z ``depth`` (row 0 the top row) rendered with ``projection`` (4, 4); NaN where depth
    is 1.0 (nothing drawn).

    A pixel centre's window (x_w, y_w, z_w) is NDC ``(2 x_w / W - 1, 2 y_w / H - 1, 2 z_w - 1)``
    (glViewport, glDepthRange(0, 1)); the inverse projection takes that to homogeneous eye space,
    and the division by its w to the point. One (H, W) array per component: a 4096² frame needs
    no (H, W, 4) float64 stack.
    """
    height, width = depth.shape
    x_ndc = ((np.arange(width) + 0.5) * (2.0 / width) - 1.0)[None, :]
    y_ndc = ((height - (np.arange(height) + 0.5)) * (2.0 / height) - 1.0)[:, None]
    z_ndc = 2.0 * depth.astype(np.float64) - 1.0
    z_ndc[depth >= 1.0] = np.nan
    inverse = np.linalg.inv(np.asarray(projection, dtype=np.float64))

    def row(k):
        return inverse[k, 0] * x_ndc + inverse[k, 1] * y_ndc + inverse[k, 2] * z_ndc + inverse[k, 3]

    w = row(3)
    return row(0) / w, row(1) / w, row(2) / w


def depth_of_kind(depth: np.ndarray, projection: np.ndarray, kind: str) -> np.ndarray:
    """(H, W) float32 depth as ``kind``: "window" (GL window z in [0, 1], as stored, 1.0 where
    nothing was drawn), "linear" (the eye-space distance along the view axis, -z_eye) or
    "distance" (the Euclidean distance from the eye); the last two are inf where nothing was drawn."""
    if kind not in DEPTH_KINDS:
        raise ValueError(f"depth kind: expected one of {', '.join(DEPTH_KINDS)}, got {kind!r}")
    if kind == "window":
        return depth
    x, y, z = eye_points(depth, projection)
    out = -z if kind == "linear" else np.sqrt(x * x + y * y + z * z)
    return np.where(np.isnan(out), np.inf, out).astype(np.float32)
