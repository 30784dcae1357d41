"""Hidden surfaces by the painter's algorithm over a BSP tree (``[render] hidden_surface = "bsp"``).

Both backends draw the same runs, in the same order, with the depth test off: every triangle of
every object, in world space, goes into one BSP tree (glpipe/bsp.py; straddling triangles are cut,
their attributes interpolated along the cuts), and the tree is walked back to front from the eye.
Consecutive pieces of one object form a run, drawn with that object's program.
"""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from . import bsp
from .camera import model_matrix
from .errors import SceneError

MAX_TRIANGLES = 8192  # the tree is built in Python and splits grow it faster than the input: 6,912 triangles (36,723 pieces) build in 2 s
FACE_BITS = 24

# per-vertex attributes carried through the cuts: object-space position, normal, uv, and the
# original face's centroid and normal (flat shading keeps the face it came from), and the
# vertex colour (white where the mesh has none)
POSITION, NORMAL, UV, CENTROID, FACE_NORMAL = slice(0, 3), slice(3, 6), slice(6, 8), slice(8, 11), slice(11, 14)
COLOR = slice(14, 18)


@dataclass(frozen=True, eq=False)
class Run:
    """Triangles of one object in drawing order: attributes (m * 3, 18) float64, object index."""

    object_index: int
    attributes: np.ndarray


def scene_polygons(scene) -> list:
    """Every triangle of the scene as a world-space bsp.Polygon with its attributes."""
    _check(scene)
    return _polygons(scene.objects)


def _check(scene) -> None:
    """SceneError unless the painter can draw the scene: few enough triangles, all opaque."""
    total = sum(len(obj.load_mesh().faces) for obj in scene.objects)
    if total > MAX_TRIANGLES:
        raise SceneError(f"{scene.path}: render.hidden_surface = \"bsp\": expected at most {MAX_TRIANGLES} triangles "
                         f"(the tree is built in Python), got {total}")
    for index, obj in enumerate(scene.objects):
        if obj.material.transparent or obj.material.bump_map is not None:
            raise SceneError(f"{scene.path}: objects[{index}]: render.hidden_surface = \"bsp\" draws opaque objects "
                             "without bump maps (transparency and bump maps need the z-buffer mode)")


def _polygons(objects) -> list:
    polygons = []
    for index, obj in enumerate(objects):
        mesh = obj.load_mesh()
        model = model_matrix(obj.translate, obj.rotate, obj.scale)
        world = (np.concatenate([mesh.positions, np.ones((len(mesh.positions), 1))], axis=1) @ model.T)[:, :3]
        colors = mesh.colors if mesh.colors is not None else np.ones((len(mesh.positions), 4), np.float32)
        for face_index, face in enumerate(mesh.faces):
            attributes = np.concatenate([
                mesh.positions[face], mesh.normals[face], mesh.uvs[face],
                np.repeat(mesh.face_centroids[face_index][None], 3, axis=0),
                np.repeat(mesh.face_normals[face_index][None], 3, axis=0), colors[face]], axis=1).astype(np.float64)
            p = bsp.Polygon(world[face], (index << FACE_BITS) | face_index, attributes)
            if np.linalg.norm(np.cross(p.vertices[1] - p.vertices[0], p.vertices[2] - p.vertices[0])) > 0:
                polygons.append(p)
    return polygons


def scene_tree(scene):
    """The scene's BSP tree. It depends on neither the eye nor the materials, so the frame and
    the faces of its dynamic cube maps (the same objects, their mirrors' materials changed) share
    one tree."""
    _check(scene)
    return _geometry_tree(tuple(dataclasses.replace(obj, material=None) for obj in scene.objects))


@functools.lru_cache(maxsize=8)
def _geometry_tree(objects):
    return bsp.build(_polygons(objects))


def runs(scene) -> list[Run]:
    """The scene's triangles back to front from its eye, grouped into runs of one object."""
    order = bsp.back_to_front(scene_tree(scene), scene.camera.eye)
    out, current, pieces = [], None, []
    for polygon in order:
        obj = polygon.source >> FACE_BITS
        if obj != current and pieces:
            out.append(Run(current, np.concatenate(pieces)))
            pieces = []
        current = obj
        a = polygon.attributes
        fan = np.stack([np.zeros(len(a) - 2, dtype=int), np.arange(1, len(a) - 1), np.arange(2, len(a))], axis=1)
        pieces.append(a[fan].reshape(-1, a.shape[1]))
    if pieces:
        out.append(Run(current, np.concatenate(pieces)))
    return out


def run_attributes(run: Run, shading: str) -> dict:
    """The mesh program's vertex attributes for a run (unindexed corners)."""
    a = run.attributes.astype(np.float32)
    normal = a[:, FACE_NORMAL] if shading == "flat" else a[:, NORMAL]
    return {"a_position": np.ascontiguousarray(a[:, POSITION]), "a_normal": np.ascontiguousarray(normal),
            "a_uv": np.ascontiguousarray(a[:, UV]), "a_centroid": np.ascontiguousarray(a[:, CENTROID]),
            "a_color": np.ascontiguousarray(a[:, COLOR])}
