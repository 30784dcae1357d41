"""Cube maps and volumes for both backends: files, built-ins and the face conventions.

A :class:`CubeMap` holds six square faces in GL's order +X, -X, +Y, -Y, +Z, -Z, each (S, S, 4)
uint8 with row 0 at t = 0 and column 0 at s = 0 (the spec's face coordinates, table 8.19). With
that table, t = 0 is the "up" edge of a side face (tc = -ry), so a face image is stored as it is
seen, top row first, and rendered faces (``camera_for_face``) come out the same way.
"""
from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import SceneError

FACE_NAMES = ("px", "nx", "py", "ny", "pz", "nz")
# the names a folder's six faces may have, each in GL's order +X, -X, +Y, -Y, +Z, -Z: glpipe's,
# three.js's and LearnOpenGL's (whose front is +Z); any image format Pillow reads
FACE_NAMINGS = (FACE_NAMES, ("posx", "negx", "posy", "negy", "posz", "negz"),
                ("right", "left", "top", "bottom", "front", "back"))
BUILTIN_CUBEMAPS = ("gradient_sky", "debug_faces")

# the spec's table 8.19: for each face, (major axis, sign, sc = (axis, sign), tc = (axis, sign))
FACE_TABLE = (
    (0, 1.0, (2, -1.0), (1, -1.0)),   # +X: sc = -rz, tc = -ry
    (0, -1.0, (2, 1.0), (1, -1.0)),   # -X: sc = +rz, tc = -ry
    (1, 1.0, (0, 1.0), (2, 1.0)),     # +Y: sc = +rx, tc = +rz
    (1, -1.0, (0, 1.0), (2, -1.0)),   # -Y: sc = +rx, tc = -rz
    (2, 1.0, (0, 1.0), (1, -1.0)),    # +Z: sc = +rx, tc = -ry
    (2, -1.0, (0, -1.0), (1, -1.0)),  # -Z: sc = -rx, tc = -ry
)


@dataclass(frozen=True, eq=False)
class CubeMap:
    """faces : six (S, S, 4) uint8 arrays, +X, -X, +Y, -Y, +Z, -Z."""

    faces: tuple
    name: str = ""

    @property
    def size(self) -> int:
        return self.faces[0].shape[0]

    @functools.cached_property
    def float_faces(self) -> np.ndarray:
        """(6, S, S, 4) float32 in [0, 1]: what a float sampler reads (v times float32(1/255))."""
        return np.stack(self.faces).astype(np.float32) * np.float32(1.0 / 255.0)


def face_directions(size: int, face: int) -> np.ndarray:
    """(S, S, 3) float64 unit directions through the texel centres of a face (row = t, column = s)."""
    t, s = np.meshgrid((np.arange(size) + 0.5) / size, (np.arange(size) + 0.5) / size, indexing="ij")
    axis, sign, (sa, ss), (ta, ts) = FACE_TABLE[face]
    d = np.zeros((size, size, 3))
    d[..., axis] = sign
    d[..., sa] = ss * (2 * s - 1)
    d[..., ta] = ts * (2 * t - 1)
    return d / np.linalg.norm(d, axis=2, keepdims=True)


def camera_for_face(face: int):
    """(forward, up) of the 90-degree camera whose picture (top row first) is face ``face``."""
    forward = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)][face]
    up = [(0, -1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1), (0, -1, 0), (0, -1, 0)][face]
    return forward, up


def _rgba(color: np.ndarray) -> np.ndarray:
    out = np.empty(color.shape[:2] + (4,), dtype=np.uint8)
    out[..., :3] = np.clip(np.rint(color * 255), 0, 255)
    out[..., 3] = 255
    return out


def gradient_sky(size: int = 128) -> CubeMap:
    """A sky: deep blue overhead, pale at the horizon, a brown ground below, and a sun."""
    faces = []
    sun = np.array([0.4, 0.55, -0.73])
    sun /= np.linalg.norm(sun)
    for face in range(6):
        d = face_directions(size, face)
        y = d[..., 1:2]
        sky = np.array([0.75, 0.85, 0.95]) * (1 - y) + np.array([0.2, 0.4, 0.85]) * y
        ground = np.array([0.35, 0.3, 0.25]) * (1 + y) + np.array([0.2, 0.17, 0.14]) * (-y)
        color = np.where(y >= 0, sky, ground)
        glow = np.clip(d @ sun, 0, 1)[..., None] ** 64
        faces.append(_rgba(np.clip(color + glow * np.array([1.0, 0.9, 0.6]), 0, 1)))
    return CubeMap(tuple(faces), "gradient_sky")


DEBUG_COLORS = {"px": (0.85, 0.2, 0.2), "nx": (0.2, 0.75, 0.75), "py": (0.2, 0.8, 0.25),
                "ny": (0.8, 0.25, 0.8), "pz": (0.2, 0.3, 0.9), "nz": (0.9, 0.8, 0.2)}


def debug_faces(size: int = 64) -> CubeMap:
    """Each face its own colour (+X red, -X cyan, +Y green, -Y magenta, +Z blue, -Z yellow), a
    grid, and a white mark in the s = 0, t = 0 corner to show the face's orientation."""
    faces = []
    t, s = np.meshgrid((np.arange(size) + 0.5) / size, (np.arange(size) + 0.5) / size, indexing="ij")
    for name in FACE_NAMES:
        color = np.broadcast_to(np.array(DEBUG_COLORS[name]), (size, size, 3)).copy()
        grid = (np.minimum((s * 4) % 1, (t * 4) % 1) < 0.06)
        color[grid] *= 0.55
        color[(s < 0.2) & (t < 0.2)] = 1.0
        faces.append(_rgba(color))
    return CubeMap(tuple(faces), "debug_faces")


def cubemap_source(value: str, base_dir: Path):
    if value in BUILTIN_CUBEMAPS:
        return value
    return (base_dir / value).resolve()


def _read_image(path: Path) -> np.ndarray:
    from .textures import read_image

    return read_image(path, "cube map face", SceneError)


@functools.lru_cache(maxsize=16)
def load_cubemap(source) -> CubeMap:
    """A built-in name, a folder of px/nx/py/ny/pz/nz images, or one cross-layout image.

    Cross layouts: horizontal (4 x 3 faces: +Y above, -X +Z +X -Z across, -Y below, in the
    second column) or vertical (3 x 4: +Y, -X +Z +X, -Y, then -Z upside down at the bottom).
    """
    if isinstance(source, str) and source in BUILTIN_CUBEMAPS:
        return {"gradient_sky": gradient_sky, "debug_faces": debug_faces}[source]()
    path = Path(source)
    if path.is_dir():
        naming, files = _face_files(path)
        faces = [_read_image(f) for f in files]
        names = [f"{n} {f.shape[1]}x{f.shape[0]}" for n, f in zip(naming, faces)]
        if any(f.shape[0] != f.shape[1] for f in faces):
            raise SceneError(f"{path}: cube map faces must be square, got {', '.join(names)}")
        if len({f.shape for f in faces}) != 1:
            raise SceneError(f"{path}: cube map faces must all be the same size, got {', '.join(names)}")
        return CubeMap(tuple(np.ascontiguousarray(f) for f in faces), path.name)
    if not path.exists():
        raise SceneError(f"{path}: cube map not found (a folder of six faces, a cross image, or {', '.join(BUILTIN_CUBEMAPS)})")
    image = _read_image(path)  # refuses a FIFO, a device and the like by name
    h, w = image.shape[:2]
    if w * 3 == h * 4 and w % 4 == 0:
        s = w // 4
        cells = {"px": (1, 2), "nx": (1, 0), "py": (0, 1), "ny": (2, 1), "pz": (1, 1), "nz": (1, 3)}
        faces = [image[r * s:(r + 1) * s, c * s:(c + 1) * s] for r, c in (cells[n] for n in FACE_NAMES)]
    elif h * 3 == w * 4 and h % 4 == 0:
        s = w // 3
        cells = {"px": (1, 2), "nx": (1, 0), "py": (0, 1), "ny": (2, 1), "pz": (1, 1), "nz": (3, 1)}
        faces = [image[r * s:(r + 1) * s, c * s:(c + 1) * s] for r, c in (cells[n] for n in FACE_NAMES)]
        faces[5] = faces[5][::-1, ::-1]  # the vertical cross keeps -Z upside down
    else:
        raise SceneError(f"{path}: a single cube map image must be a cross, 4:3 (horizontal) or 3:4 (vertical) "
                         f"with square faces, got {w}x{h}")
    return CubeMap(tuple(np.ascontiguousarray(f) for f in faces), path.name)


def _face_files(folder: Path) -> tuple[tuple, list]:
    """(the naming, the six files +X .. -Z) of a cube-map folder: the first of FACE_NAMINGS whose
    six names all have a file (any suffix, any case); SceneError listing every name looked for."""
    # a face that is a FIFO or a device is found too, so that reading it refuses it by name
    by_stem = {}
    for p in sorted(folder.iterdir()):
        if not p.is_dir():
            by_stem.setdefault(p.stem.lower(), p)
    for naming in FACE_NAMINGS:
        if all(name in by_stem for name in naming):
            return naming, [by_stem[name] for name in naming]
    nearest = max(FACE_NAMINGS, key=lambda naming: sum(name in by_stem for name in naming))
    for name in nearest:
        if name in by_stem:
            _read_image(by_stem[name])  # a face there but unreadable (a FIFO, not an image) is named first
    missing = [name for name in nearest if name not in by_stem]
    looked_for = "; ".join(" ".join(naming) for naming in FACE_NAMINGS)
    raise SceneError(f"{folder}: cube map face{'s' if len(missing) > 1 else ''} {', '.join(missing)} missing: expected "
                     f"six images (any format Pillow reads) named {looked_for}")


@dataclass(frozen=True, eq=False)
class Volume:
    """A discrete 3D texture: (D, H, W, 4) uint8, index [k, j, i] at r, t, s = (k, j, i) + 1/2 over the size."""

    data: np.ndarray
    name: str = ""


# the largest volume taken: 512^3 voxels (0.5 GiB as RGBA), and GL's usual 3D texture side
MAX_VOLUME_VOXELS = 512 ** 3
MAX_VOLUME_SIDE = 2048


def _read_volume_array(path: Path) -> np.ndarray:
    """The array of a .npy file, its header checked (shape, dtype, size) before the data is read."""
    from .outputs import open_input

    with open_input(path, "volume", None, SceneError) as handle:
        try:
            version = np.lib.format.read_magic(handle)
            if version == (1, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(handle)
            elif version == (2, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_2_0(handle)
            else:
                raise ValueError(f"unsupported .npy format version {version[0]}.{version[1]}")
        except (ValueError, EOFError, OSError, SyntaxError, TypeError) as exc:
            reason = str(exc).strip().splitlines()[0] if str(exc).strip() else "not a .npy file"
            raise SceneError(f"{path}: cannot read volume: {reason}") from None
        voxels = 1
        for side in shape[:3]:
            voxels *= side
        if len(shape) not in (3, 4) or (len(shape) == 4 and shape[3] not in (1, 3, 4)) or min(shape[:3], default=0) < 1:
            raise SceneError(f"{path}: volume must be (D, H, W) or (D, H, W, C) with C = 1, 3 or 4, got shape {tuple(shape)}")
        if max(shape[:3]) > MAX_VOLUME_SIDE or voxels > MAX_VOLUME_VOXELS:
            raise SceneError(f"{path}: volume of shape {tuple(shape)} is too large: expected at most {MAX_VOLUME_SIDE} "
                             f"per side and {MAX_VOLUME_VOXELS} voxels (512^3) in all")
        if dtype != np.uint8 and dtype.kind != "f":
            raise SceneError(f"{path}: volume must be uint8 or float in [0, 1], got {dtype}")
        expected = handle.tell() + voxels * (shape[3] if len(shape) == 4 else 1) * dtype.itemsize
        if os.fstat(handle.fileno()).st_size < expected:
            raise SceneError(f"{path}: cannot read volume: the file is shorter than its header's shape {tuple(shape)} needs")
        handle.seek(0)
        try:
            return np.lib.format.read_array(handle, allow_pickle=False)
        except (ValueError, EOFError, OSError) as exc:
            raise SceneError(f"{path}: cannot read volume: {str(exc).splitlines()[0]}") from None


@functools.lru_cache(maxsize=16)
def load_volume(path) -> Volume:
    """A .npy volume: (D, H, W) or (D, H, W, C) with C = 1, 3 or 4; uint8, or floats in [0, 1].

    At most MAX_VOLUME_SIDE per side and MAX_VOLUME_VOXELS in all, checked from the header.
    """
    path = Path(path)
    array = _read_volume_array(path)
    if array.ndim == 3:
        array = array[..., None]
    if array.ndim != 4 or array.shape[3] not in (1, 3, 4) or min(array.shape[:3]) < 1:
        raise SceneError(f"{path}: volume must be (D, H, W) or (D, H, W, C) with C = 1, 3 or 4, got shape {array.shape}")
    if array.dtype == np.uint8:
        data = array
    elif array.dtype.kind == "f":
        if not np.isfinite(array).all() or array.min() < 0 or array.max() > 1:
            raise SceneError(f"{path}: a float volume must hold finite values in [0, 1], got [{array.min():g}, {array.max():g}]")
        data = np.rint(array * 255).astype(np.uint8)
    else:
        raise SceneError(f"{path}: volume must be uint8 or float in [0, 1], got {array.dtype}")
    if data.shape[3] == 1:
        data = np.concatenate([np.repeat(data, 3, axis=3), np.full(data.shape[:3] + (1,), 255, np.uint8)], axis=3)
    elif data.shape[3] == 3:
        data = np.concatenate([data, np.full(data.shape[:3] + (1,), 255, np.uint8)], axis=3)
    return Volume(np.ascontiguousarray(data), path.name)


# the nearest a dynamic cube map's face camera sees: a surface through the object's centre is
# seen edge-on there, and with a nearer plane float32 clip coordinates of its clipped vertices
# (w ~ near) no longer lie on one line (the fuzzer: near = 1e-9 drew 7,730 pixels of an edge-on plane)
FACE_NEAR_MIN = 1e-3


def face_scenes(scene, index: int) -> list:
    """The six scenes whose renders are the faces of object ``index``'s dynamic cube map.

    Seen from the object's centre with 90-degree cameras (``camera_for_face``), without the
    object itself and without the 2D shapes; mirrors in them reflect the static environment only
    (no recursion).
    """
    import dataclasses

    from .camera import object_centre

    obj = scene.objects[index]
    size = obj.material.cubemap_size
    centre = object_centre(obj)
    others = []
    for k, other in enumerate(scene.objects):
        if k == index:
            continue
        m = other.material
        if m.environment == "scene":
            reflectivity = m.reflectivity if scene.environment.cubemap is not None else 0.0
            m = dataclasses.replace(m, environment=None, reflectivity=reflectivity)
        others.append(dataclasses.replace(other, material=m))
    scenes = []
    for face in range(6):
        forward, up = camera_for_face(face)
        camera = dataclasses.replace(scene.camera, eye=tuple(centre), target=tuple(centre + np.array(forward)), up=up,
                                     fov_y=90.0, projection="perspective", near=min(max(scene.camera.near, FACE_NEAR_MIN), 0.05),
                                     intrinsics=None, pose=None)
        render = dataclasses.replace(scene.render, size=(size, size))
        # the 2D shapes (and their clip window) are drawn over the picture in its pixels: not part
        # of the world a mirror reflects
        scenes.append(dataclasses.replace(scene, render=render, camera=camera, objects=tuple(others), compare=(),
                                          shapes=(), clip=type(scene.clip)()))
    return scenes


def cubemap_from_frames(frames) -> CubeMap:
    """A cube map from six Frames rendered by ``face_scenes``: face row 0 is the frame's bottom row."""
    return CubeMap(tuple(np.ascontiguousarray(f.color[::-1]) for f in frames), "scene")
