"""Triangle meshes: the built-in primitives and mesh files (through trimesh).

A :class:`Mesh` is indexed triangles with per-vertex normals and texture coordinates, front faces
counter-clockwise seen from outside (OpenGL's default front face). Both backends draw the same
arrays, so the geometry each receives is identical to the bit.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import SceneError


@dataclass(frozen=True, eq=False)
class Mesh:
    """Indexed triangles.

    positions : (n, 3) float32   object-space vertex positions
    normals   : (n, 3) float32   unit vertex normals
    uvs       : (n, 2) float32   texture coordinates
    faces     : (m, 3) uint32    vertex indices, counter-clockwise from outside
    """

    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray
    faces: np.ndarray
    # what a mesh file says of its surface: (n, 4) float32 RGBA vertex colours in [0, 1], and
    # its material (colour, texture, alpha mode); None where it says nothing
    colors: np.ndarray | None = None
    file_material: "FileMaterial | None" = None

    @functools.cached_property
    def face_normals(self) -> np.ndarray:
        """(m, 3) float32 unit normals of the faces, from the winding."""
        p = self.positions.astype(np.float64)[self.faces]
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        length = np.linalg.norm(n, axis=1, keepdims=True)
        return (n / np.where(length > 0, length, 1.0)).astype(np.float32)

    @functools.cached_property
    def face_centroids(self) -> np.ndarray:
        """(m, 3) float32 object-space centroids of the faces."""
        return self.positions.astype(np.float64)[self.faces].mean(axis=1).astype(np.float32)

    @functools.cached_property
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """((3,), (3,)) float32 minimum corner and size of the object-space bounding box (sizes of
        zero replaced by one, so the box always maps onto [0, 1]^3)."""
        low = self.positions.min(axis=0).astype(np.float32)
        size = (self.positions.max(axis=0) - low).astype(np.float32)
        return low, np.where(size > 0, size, np.float32(1.0)).astype(np.float32)

    @functools.cached_property
    def tangents(self) -> np.ndarray:
        """(n, 4) float32 unit tangents along +u, orthogonal to the normals; w = +-1 is the
        handedness, so the bitangent (along +v) is ``w * cross(N, T)``."""
        p = self.positions.astype(np.float64)
        uv = self.uvs.astype(np.float64)
        f = self.faces
        e1, e2 = p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]]
        d1, d2 = uv[f[:, 1]] - uv[f[:, 0]], uv[f[:, 2]] - uv[f[:, 0]]
        det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
        r = np.where(np.abs(det) > 1e-20, 1.0 / np.where(det == 0, 1.0, det), 0.0)[:, None]
        t_face = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * r
        b_face = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * r
        t = np.zeros_like(p)
        b = np.zeros_like(p)
        for k in range(3):
            np.add.at(t, f[:, k], t_face)
            np.add.at(b, f[:, k], b_face)
        n = self.normals.astype(np.float64)
        t -= n * np.einsum("ij,ij->i", n, t)[:, None]
        length = np.linalg.norm(t, axis=1)
        # where the UVs give no direction, any unit vector perpendicular to the normal
        fallback = np.cross(n, np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]]))
        t = np.where(length[:, None] > 1e-12, t / np.where(length > 0, length, 1)[:, None], fallback)
        with np.errstate(invalid="ignore", divide="ignore"):  # a zero normal has no tangent plane: NaN
            t /= np.linalg.norm(t, axis=1, keepdims=True)
        w = np.where(np.einsum("ij,ij->i", np.cross(n, t), b) < 0, -1.0, 1.0)
        return np.concatenate([t, w[:, None]], axis=1).astype(np.float32)

    def program_inputs(self, flat: bool):
        """(attributes, faces) the mesh programs read, the same arrays for both backends: indexed
        (faces (m, 3)), or for flat shading unindexed corners that carry their face's normal and
        centroid (faces None: corner 3i + k is corner k of face i)."""
        if flat:
            f = self.flat
            out = {"a_position": f.positions, "a_normal": f.normals, "a_centroid": f.centroids, "a_uv": f.uvs}
            if f.colors is not None:
                out["a_color"] = f.colors
            return out, None
        out = {"a_position": self.positions, "a_normal": self.normals, "a_uv": self.uvs}
        if self.colors is not None:
            out["a_color"] = self.colors
        return out, self.faces

    @functools.cached_property
    def flat(self) -> "FlatMesh":
        """The unindexed form flat shading draws: every corner carries its face's normal and centroid."""
        corners = self.faces.reshape(-1)
        return FlatMesh(
            positions=np.ascontiguousarray(self.positions[corners]),
            normals=np.ascontiguousarray(np.repeat(self.face_normals, 3, axis=0)),
            centroids=np.ascontiguousarray(np.repeat(self.face_centroids, 3, axis=0)),
            uvs=np.ascontiguousarray(self.uvs[corners]),
            colors=None if self.colors is None else np.ascontiguousarray(self.colors[corners]),
        )


@dataclass(frozen=True, eq=False)
class FlatMesh:
    """Unindexed triangles for flat shading; corner ``3i + k`` is corner k of face i. All (3m, c)."""

    positions: np.ndarray
    normals: np.ndarray
    centroids: np.ndarray
    uvs: np.ndarray
    colors: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class FileMaterial:
    """What a mesh file says of its surface, before the scene's material keys (which override it).

    color        : (4,) float RGBA in [0, 1], glTF's baseColorFactor or MTL's Kd; None: not said
    texture      : glpipe.textures.Texture, glTF's baseColorTexture (embedded or not) or MTL's map_Kd
    alpha_mode   : "opaque" | "mask" | "blend" (glTF's alphaMode); None: not said
    alpha_cutoff : glTF's alphaCutoff; None: not said
    """

    color: tuple | None = None
    texture: object = None
    alpha_mode: str | None = None
    alpha_cutoff: float | None = None


def _make(positions, normals, uvs, faces, orient=True, colors=None, file_material=None) -> Mesh:
    positions = np.ascontiguousarray(positions, dtype=np.float32)
    normals = np.asarray(normals, dtype=np.float64)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.ascontiguousarray(normals / np.where(length > 0, length, 1.0), dtype=np.float32)
    faces = np.ascontiguousarray(faces, dtype=np.uint32)
    if orient and len(faces):
        # one decision for the whole primitive: its winding must agree with its outward normals
        p = positions.astype(np.float64)[faces]
        cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        agreement = np.einsum("ij,ij->i", cross, normals[faces].sum(axis=1).astype(np.float64))
        if agreement.sum() < 0:
            faces = np.ascontiguousarray(faces[:, ::-1])
    if colors is not None:
        colors = np.ascontiguousarray(colors, dtype=np.float32)
    return Mesh(positions, normals, np.ascontiguousarray(uvs, dtype=np.float32), faces, colors, file_material)


def _grid_faces(nu: int, nv: int, offset: int = 0) -> np.ndarray:
    """(2 nu nv, 3) triangles of an (nu+1) x (nv+1) vertex grid, vertex (i, j) at ``i (nv+1) + j``."""
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a = (i * (nv + 1) + j).ravel() + offset
    b = a + (nv + 1)
    tri1 = np.stack([a, b, a + 1], axis=1)
    tri2 = np.stack([a + 1, b, b + 1], axis=1)
    return np.concatenate([tri1, tri2])


def _grid_uv(nu: int, nv: int):
    u, v = np.meshgrid(np.linspace(0.0, 1.0, nu + 1), np.linspace(0.0, 1.0, nv + 1), indexing="ij")
    return u.ravel(), v.ravel()


def _spherical_uv(unit: np.ndarray) -> np.ndarray:
    u = 0.5 + np.arctan2(-unit[:, 2], unit[:, 0]) / (2 * math.pi)
    v = 0.5 + np.arcsin(np.clip(unit[:, 1], -1, 1)) / math.pi
    return np.stack([u, v], axis=1)


def icosphere(subdivisions: int = 3, radius: float = 1.0) -> Mesh:
    """Subdivided icosahedron: 20 * 4**subdivisions faces, normals exact (radial)."""
    t = (1.0 + math.sqrt(5.0)) / 2.0
    verts = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                      [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], dtype=np.float64)
    faces = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
                      [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
                      [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int64)
    verts /= np.linalg.norm(verts, axis=1, keepdims=True)
    for _ in range(subdivisions):
        # one midpoint per unique edge, then each face becomes four
        edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
        # an edge (a, b), a < b, as the number a n + b: sorted as the rows (a, b) are, but one
        # np.unique of integers instead of one of rows (several times faster)
        keys, inverse = np.unique(edges[:, 0] * len(verts) + edges[:, 1], return_inverse=True)
        unique = np.stack([keys // len(verts), keys % len(verts)], axis=1)
        mid = verts[unique[:, 0]] + verts[unique[:, 1]]
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        m = len(faces)
        ab, bc, ca = (inverse.reshape(-1)[k * m:(k + 1) * m] + len(verts) for k in range(3))
        a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
        faces = np.concatenate([np.stack(x, axis=1) for x in ((a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca))])
        verts = np.concatenate([verts, mid])
    return _make(verts * radius, verts, _spherical_uv(verts), faces)


def uv_sphere(segments: int = 32, rings: int = 16, radius: float = 1.0) -> Mesh:
    """Latitude/longitude sphere with a texture seam at u = 0 = 1."""
    u, v = _grid_uv(segments, rings)
    phi, theta = 2 * math.pi * u, math.pi * v
    unit = np.stack([np.sin(theta) * np.cos(phi), np.cos(theta), -np.sin(theta) * np.sin(phi)], axis=1)
    return _make(unit * radius, unit, np.stack([u, 1.0 - v], axis=1), _grid_faces(segments, rings))


def torus(major_radius: float = 0.75, minor_radius: float = 0.25, major_segments: int = 48,
          minor_segments: int = 24) -> Mesh:
    """Ring around the y axis."""
    u, v = _grid_uv(major_segments, minor_segments)
    a, b = 2 * math.pi * u, 2 * math.pi * v
    ring = major_radius + minor_radius * np.cos(b)
    pos = np.stack([ring * np.cos(a), minor_radius * np.sin(b), -ring * np.sin(a)], axis=1)
    nrm = np.stack([np.cos(b) * np.cos(a), np.sin(b), -np.cos(b) * np.sin(a)], axis=1)
    return _make(pos, nrm, np.stack([u, v], axis=1), _grid_faces(major_segments, minor_segments))


def cylinder(radius: float = 0.5, height: float = 1.0, segments: int = 32) -> Mesh:
    """Closed cylinder along y, centred at the origin; caps are separate fans with flat normals."""
    u, v = _grid_uv(segments, 1)
    a = 2 * math.pi * u
    side = np.stack([radius * np.cos(a), height * (v - 0.5), -radius * np.sin(a)], axis=1)
    side_n = np.stack([np.cos(a), np.zeros_like(a), -np.sin(a)], axis=1)
    parts = [(side, side_n, np.stack([u, v], axis=1), _grid_faces(segments, 1))]
    ring = np.linspace(0, 2 * math.pi, segments + 1)
    for sign in (1.0, -1.0):
        pos = np.concatenate([[[0, sign * height / 2, 0]],
                              np.stack([radius * np.cos(ring), np.full_like(ring, sign * height / 2), -radius * np.sin(ring)], 1)])
        nrm = np.tile([0.0, sign, 0.0], (segments + 2, 1))
        uv = np.concatenate([[[0.5, 0.5]], np.stack([0.5 + 0.5 * np.cos(ring), 0.5 + 0.5 * np.sin(ring) * sign], 1)])
        k = np.arange(1, segments + 1)
        fan = np.stack([np.zeros_like(k), k, k + 1], axis=1) if sign > 0 else np.stack([np.zeros_like(k), k + 1, k], axis=1)
        parts.append((pos, nrm, uv, fan))
    return _concat(parts)


def box(size=(1.0, 1.0, 1.0)) -> Mesh:
    """Axis-aligned box centred at the origin, 4 vertices per face so each face keeps its normal."""
    half = np.asarray(size, dtype=np.float64) / 2
    parts = []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            # two tangents (s, t) with s x t = n, so the quad (0,0)(1,0)(1,1)(0,1) is counter-clockwise
            s = np.zeros(3)
            s[(axis + 1) % 3] = 1.0
            t = np.cross(n, s)
            corners = np.array([n - s - t, n + s - t, n + s + t, n - s + t]) * half
            uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float64)
            parts.append((corners, np.tile(n, (4, 1)), uv, np.array([[0, 1, 2], [0, 2, 3]])))
    return _concat(parts)


def plane(size=(2.0, 2.0), subdivisions: int = 1) -> Mesh:
    """Square in the xz plane facing +y (a floor); texture v grows towards -z (away from a default camera)."""
    n = subdivisions
    u, v = _grid_uv(n, n)
    pos = np.stack([(u - 0.5) * size[0], np.zeros_like(u), (0.5 - v) * size[1]], axis=1)
    return _make(pos, np.tile([0.0, 1.0, 0.0], (len(u), 1)), np.stack([u, v], axis=1), _grid_faces(n, n))


def triangles(positions, faces=None, uvs=None) -> Mesh:
    """A triangle soup given inline: (n, 3) positions; faces default to consecutive triples.

    Normals are the area-weighted mean of the adjacent face normals; the winding given is kept.
    """
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    f = np.arange(len(pos) - len(pos) % 3).reshape(-1, 3) if faces is None else np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    p = pos[f]
    face_n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    nrm = np.zeros_like(pos)
    for k in range(3):
        np.add.at(nrm, f[:, k], face_n)
    uv = np.zeros((len(pos), 2)) if uvs is None else np.asarray(uvs, dtype=np.float64)
    return _make(pos, nrm, uv, f, orient=False)


def _concat(parts) -> Mesh:
    pos, nrm, uv, faces, offset = [], [], [], [], 0
    for p, n, t, f in parts:
        pos.append(p)
        nrm.append(n)
        uv.append(t)
        faces.append(np.asarray(f) + offset)
        offset += len(p)
    return _make(np.concatenate(pos), np.concatenate(nrm), np.concatenate(uv), np.concatenate(faces), orient=False)


# name -> (builder, {param: (kind, default)}); kinds: "int>=N", "float>0", "vec2", "vec3"
PRIMITIVES = {
    "icosphere": (icosphere, {"subdivisions": ("int", 3, 0, 8), "radius": ("float", 1.0)}),
    "uv_sphere": (uv_sphere, {"segments": ("int", 32, 3, 4096), "rings": ("int", 16, 2, 4096), "radius": ("float", 1.0)}),
    "box": (box, {"size": ("vec3", (1.0, 1.0, 1.0))}),
    "plane": (plane, {"size": ("vec2", (2.0, 2.0)), "subdivisions": ("int", 1, 1, 4096)}),
    "cylinder": (cylinder, {"radius": ("float", 0.5), "height": ("float", 1.0), "segments": ("int", 32, 3, 4096)}),
    "torus": (torus, {"major_radius": ("float", 0.75), "minor_radius": ("float", 0.25),
                      "major_segments": ("int", 48, 3, 4096), "minor_segments": ("int", 24, 3, 4096)}),
    "triangles": (triangles, {"positions": ("points", None), "faces": ("indices", None), "uvs": ("uvs", None)}),
}


def validate_params(mesh: str, table) -> tuple:
    """Checked ``(name, value)`` pairs for a primitive's ``params`` table (a scene ``_Table``)."""
    _, spec = PRIMITIVES[mesh]
    out = []
    for name, (kind, default, *bounds) in spec.items():
        if kind == "int":
            value = table.integer(name, default, *bounds)
        elif kind == "float":
            value = table.number(name, default, low=0.0, open_interval=True)
        elif kind in ("vec2", "vec3"):
            value = table.vec(name, int(kind[-1]), default)
            if any(x <= 0 for x in value):
                table.fail(name, "positive sizes", list(value))
        elif kind == "points":
            value = table.vec_array(name, 3, default)
            if value is None or len(value) < 3:
                table.fail(name, "at least 3 vertex positions [[x, y, z], ...]", value if value is not None else "nothing (the key is required)")
            value = tuple(tuple(p) for p in value)
        elif kind == "uvs":
            value = table.vec_array(name, 2, default)
            value = None if value is None else tuple(tuple(p) for p in value)
        else:
            value = table.int_array(name, default, inner=3)
            value = None if value is None else tuple(tuple(f) for f in value)
        out.append((name, value))
    params = dict(out)
    if mesh == "triangles":
        count = len(params["positions"])
        if params["faces"] is not None and any(not 0 <= i < count for f in params["faces"] for i in f):
            table.fail("faces", f"vertex indices in [0, {count - 1}]", [list(f) for f in params["faces"]])
        if params["faces"] is None and count % 3:
            table.fail("positions", "a multiple of 3 positions when faces is not given", f"{count} positions (count)")
        if params["uvs"] is not None and len(params["uvs"]) != count:
            table.fail("uvs", f"one [u, v] per position ({count})", f"{len(params['uvs'])} entries (count)")
    return tuple(out)


# meshes another process parsed already, by load_mesh's arguments: a batch's worker process is
# handed the mesh files its parent loaded with the scenes (hand_over), so that it does not import
# trimesh and parse them again; the newest HANDED_OVER_MAX are kept (as many as load_mesh caches:
# a long-lived Dask worker is handed the meshes of batch after batch), an older one is read anew
_HANDED_OVER: dict[tuple, "Mesh"] = {}
HANDED_OVER_MAX = 64


def hand_over(meshes: dict[tuple, "Mesh"]) -> None:
    """Take meshes parsed by another process: {(name, params, path, winding): Mesh}, as
    load_mesh's arguments; load_mesh returns them instead of reading their files."""
    for key, mesh in meshes.items():
        _HANDED_OVER.pop(key, None)  # newest last
        _HANDED_OVER[key] = mesh
    while len(_HANDED_OVER) > HANDED_OVER_MAX:
        del _HANDED_OVER[next(iter(_HANDED_OVER))]


@functools.lru_cache(maxsize=64)
def load_mesh(name: str, params: tuple = (), path: Path | None = None, winding: str = "auto") -> Mesh:
    """The mesh for a primitive name and its params, or for a mesh file; cached by arguments."""
    handed = _HANDED_OVER.get((name, params, path, winding))
    if handed is not None:
        return handed
    if path is None:
        builder, _ = PRIMITIVES[name]
        mesh = builder(**dict(params))
        if winding == "reverse":  # a primitive is never inside out, unless asked to be
            return _make(mesh.positions, -mesh.normals, mesh.uvs, mesh.faces[:, ::-1], orient=False)
        return mesh
    return load_mesh_file(path, winding)


def mesh_from_object(value, where: str, winding: str = "auto") -> Mesh:
    """A glpipe Mesh from Python data: a trimesh.Trimesh or trimesh.Scene (merged in world space;
    its UVs, vertex colours and material kept), or a dict of arrays: positions (n, 3), faces
    (m, 3) and optionally uvs (n, 2) and normals (n, 3). SceneError naming ``where`` for
    anything else."""
    if isinstance(value, Mesh):
        return value
    if isinstance(value, dict):
        unknown = set(value) - {"positions", "faces", "uvs", "normals"}
        if "positions" not in value or unknown:
            raise SceneError(f"{where}: expected a dict of arrays positions (n, 3), faces (m, 3) and optionally uvs, "
                             f"normals; got keys {sorted(value)}")
        try:
            positions = np.asarray(value["positions"], dtype=np.float64).reshape(-1, 3)
            faces = None if value.get("faces") is None else np.asarray(value["faces"], dtype=np.int64).reshape(-1, 3)
            mesh = triangles(positions, faces, value.get("uvs"))
        except (ValueError, TypeError, IndexError) as exc:
            raise SceneError(f"{where}: expected positions (n, 3) and faces (m, 3) of indices into them: {exc}") from None
        if value.get("normals") is not None:
            mesh = _make(mesh.positions, np.asarray(value["normals"], np.float64).reshape(-1, 3), mesh.uvs, mesh.faces,
                         orient=False)
        if not np.isfinite(mesh.positions).all() or not len(mesh.faces):
            raise SceneError(f"{where}: expected finite positions and at least one triangle")
        return mesh
    module = type(value).__module__
    if module.startswith("trimesh"):
        import trimesh

        if isinstance(value, trimesh.Scene):
            value = value.to_geometry() if hasattr(value, "to_geometry") else value.dump(concatenate=True)
        if isinstance(value, trimesh.Trimesh) and len(value.faces):
            return _from_trimesh(value, where.split(": ")[-1], winding)
    raise SceneError(f"{where}: expected a primitive's name, a mesh file, a trimesh.Trimesh or Scene, or a dict of "
                     f"arrays, got {type(value).__name__}")


def load_mesh_file(path: Path, winding: str = "auto") -> Mesh:
    """OBJ, PLY, STL, OFF, glTF or GLB through trimesh; a glTF scene's meshes are merged in world
    space. Vertex colours, the glTF material (baseColorFactor, baseColorTexture, alphaMode,
    alphaCutoff) and the OBJ's MTL (Kd, map_Kd) are kept."""
    import trimesh  # heavy: imported only when a scene names a mesh file

    try:
        loaded = trimesh.load(str(path), force="mesh", process=True)
    except Exception as exc:  # trimesh raises many types for malformed files
        raise SceneError(f"{path}: cannot read mesh: {exc}".splitlines()[0]) from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise SceneError(f"{path}: cannot read mesh: no triangles found")
    mtl = _mtl_says(path) if path.suffix.lower() == ".obj" else None
    return _from_trimesh(loaded, str(path), winding, mtl)


def _from_trimesh(loaded, name: str, winding: str, mtl: "tuple[bool, bool] | None" = None) -> Mesh:
    """A glpipe Mesh of a trimesh.Trimesh with its visuals. ``mtl``: for an OBJ file, (it names
    an MTL, that MTL gives Kd); trimesh gives any OBJ a material, made up where the file has none."""
    uv = getattr(loaded.visual, "uv", None)
    has_uv = uv is not None and len(uv) == len(loaded.vertices)
    uvs = uv if has_uv else np.zeros((len(loaded.vertices), 2))
    colors, material = _trimesh_visuals(loaded.visual, len(loaded.vertices), has_uv, name, mtl)
    positions, normals, faces = loaded.vertices, loaded.vertex_normals, loaded.faces
    if winding == "reverse":
        faces = np.ascontiguousarray(np.asarray(faces)[:, ::-1])
        if _normals_agreement(positions, normals, faces) < 0:
            normals = -np.asarray(normals)  # the normals follow the faces they belong to
    elif winding == "auto":
        problem = winding_problem(positions, normals, faces)
        if problem is not None:
            import warnings

            from .errors import GlpipeWarning

            warnings.warn(GlpipeWarning(f"{name}: {problem}: it may render inside out (objects.winding = "
                                        '"reverse" turns every face round, "keep" draws it as it is)'), stacklevel=2)
    return _make(positions, normals, uvs, faces, orient=False, colors=colors, file_material=material)


def _trimesh_visuals(visual, count: int, has_uv: bool, name: str, mtl):
    """((n, 4) float32 vertex colours or None, FileMaterial or None) of a trimesh visual."""
    colors = None
    raw = visual.vertex_colors if getattr(visual, "kind", None) == "vertex" else None
    if raw is None and hasattr(visual, "vertex_attributes"):
        raw = dict(visual.vertex_attributes).get("color")  # COLOR_0 beside a texture
    if raw is not None and len(raw) == count:
        raw = np.asarray(raw)
        colors = raw.astype(np.float32) / np.float32(255) if raw.dtype == np.uint8 else np.clip(raw, 0, 1)
        if colors.shape[1] == 3:
            colors = np.concatenate([colors, np.ones((count, 1), np.float32)], axis=1)
        colors = colors.astype(np.float32)
    material = getattr(visual, "material", None)
    kind = type(material).__name__
    if kind == "PBRMaterial":
        factor = material.baseColorFactor
        color = (1.0, 1.0, 1.0, 1.0) if factor is None else _unit_color(factor)
        mode = str(material.alphaMode).lower() if material.alphaMode is not None else None
        return colors, FileMaterial(color, _file_texture(material.baseColorTexture, has_uv, name),
                                    mode if mode in ("opaque", "mask", "blend") else None,
                                    None if material.alphaCutoff is None else float(material.alphaCutoff))
    if kind == "SimpleMaterial":
        if mtl is not None and not mtl[0]:
            return colors, None  # an OBJ without an MTL: trimesh's placeholder material
        if mtl is None and _placeholder(material):
            return colors, None
        gives_kd = mtl is None or mtl[1]
        color = _unit_color(material.diffuse) if gives_kd and material.diffuse is not None else None
        texture = _file_texture(material.image, has_uv, name)
        if color is None and texture is None:
            return colors, None
        return colors, FileMaterial(color, texture)
    return colors, None


def _unit_color(value) -> tuple:
    """RGBA in [0, 1] of trimesh's colour (uint8 0..255, or floats already in [0, 1])."""
    v = np.asarray(value, dtype=np.float64).reshape(-1)
    if np.asarray(value).dtype.kind in "ui" or v.max(initial=0) > 1.0:
        v = v / 255.0
    v = np.concatenate([v[:4], np.ones(max(0, 4 - len(v)))])
    return tuple(float(x) for x in np.clip(v, 0.0, 1.0))


def _placeholder(material) -> bool:
    """trimesh's made-up material of a mesh without one: a 2x2 image of one colour."""
    image = getattr(material, "image", None)
    if image is None or tuple(image.size) != (2, 2):
        return False
    pixels = np.asarray(image.convert("RGBA")).reshape(-1, 4)
    return bool((pixels == pixels[0]).all())


def _file_texture(image, has_uv: bool, name: str):
    """A glpipe Texture of a PIL image a mesh file holds (None without one or without UVs)."""
    if image is None or not has_uv:
        return None
    from .textures import MAX_IMAGE_SIDE, texture_from_rgba

    if max(image.size) > MAX_IMAGE_SIDE:
        raise SceneError(f"{name}: its texture is {image.size[0]}x{image.size[1]}, expected at most {MAX_IMAGE_SIDE} "
                         "pixels per side (the GL texture limit)")
    return texture_from_rgba(np.asarray(image.convert("RGBA")), f"{Path(name).name}:texture")


def _mtl_says(path: Path) -> tuple[bool, bool]:
    """(the OBJ names an MTL file, one of its MTLs gives a Kd line)."""
    import re

    try:
        text = path.read_bytes()
    except OSError:
        return False, False
    libraries = re.findall(rb"^[ \t]*mtllib[ \t]+(.+?)[ \t\r]*$", text, re.M)
    kd = False
    for library in libraries:
        try:
            mtl = (path.parent / library.decode("utf-8", "replace")).read_bytes()
        except OSError:
            continue
        kd = kd or re.search(rb"^[ \t]*Kd[ \t]", mtl, re.M) is not None
    return bool(libraries), kd


def _normals_agreement(positions, normals, faces) -> float:
    """Sum over faces of (twice the area times) the winding's normal dotted with the corners' normals."""
    p = np.asarray(positions, dtype=np.float64)[np.asarray(faces)]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return float(np.einsum("ij,ij->i", cross, np.asarray(normals, np.float64)[np.asarray(faces)].sum(axis=1)).sum())


def signed_volume(positions, faces) -> tuple[float, float, bool]:
    """(V, A, closed) of a mesh: V the sum of the signed volumes of the tetrahedra from the vertex
    centroid to each face (a closed mesh's volume, positive when its faces are counter-clockwise
    seen from outside), A the sum of their absolute volumes, and whether the mesh is closed: with
    vertices at equal positions merged, every directed edge a -> b has exactly one twin b -> a."""
    p = np.asarray(positions, dtype=np.float64)
    faces = np.asarray(faces)
    q = p[faces] - p.mean(axis=0)
    tetra = np.einsum("ij,ij->i", q[:, 0], np.cross(q[:, 1], q[:, 2])) / 6.0
    _, ids = np.unique(p, axis=0, return_inverse=True)
    f = ids.reshape(-1)[faces]
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])]
    n = int(ids.max()) + 1 if len(ids) else 0
    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    forward = np.sort(edges[:, 0] * n + edges[:, 1])
    backward = np.sort(edges[:, 1] * n + edges[:, 0])
    closed = bool(len(f)) and not (np.diff(forward) == 0).any() and np.array_equal(forward, backward)
    return float(tetra.sum()), float(np.abs(tetra).sum()), closed


# an open mesh is called inside out when its negatively wound volume outweighs the positive by
# this share of the whole: a bunny with holes in its base, not a terrain or a flat quad (V ~ 0)
OPEN_MESH_INSIDE_OUT = 0.5


def winding_problem(positions, normals, faces) -> str | None:
    """Why a mesh looks wound against itself, or None.

    1. The faces' winding against the vertex normals, summed over the mesh and weighted by area
       (trimesh objects with normals of their own; a file's normals are recomputed from its faces).
    2. The signed volume about the centroid (``signed_volume``): negative for a closed mesh, or
       below -OPEN_MESH_INSIDE_OUT times the absolute volume for an open one, means faces
       clockwise seen from outside. Normals computed from such a winding agree with it, so this
       is the test that finds a clockwise file without normals.
    """
    if _normals_agreement(positions, normals, faces) < 0:
        return "its faces are wound against its vertex normals"
    volume, absolute, closed = signed_volume(positions, faces)
    if volume < 0 and (closed or volume < -OPEN_MESH_INSIDE_OUT * absolute):
        return (f"{'its' if closed else 'most of its'} faces are wound clockwise seen from outside (signed "
                f"volume {volume:.3g}{'' if closed else f' of {absolute:.3g}'})")
    return None
