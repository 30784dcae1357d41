"""The order both backends draw a scene's objects in."""
from __future__ import annotations

import numpy as np

from .camera import model_matrix


def draw_order(scene) -> list[int]:
    """Object indices: the opaque ones in scene order, then the transparent ones back to front.

    Transparent objects are blended over what is already drawn, so the farthest goes first:
    sorted by the distance from the eye to the centre of the object's world-space bounding box
    (scene order breaks ties). Within one object, triangles keep their submitted order.
    """
    opaque = [i for i, obj in enumerate(scene.objects) if not obj.material.transparent]
    eye = np.asarray(scene.camera.eye, dtype=np.float64)

    def distance(i):
        obj = scene.objects[i]
        p = obj.load_mesh().positions.astype(np.float64)
        centre = (p.min(axis=0) + p.max(axis=0)) / 2
        world = model_matrix(obj.translate, obj.rotate, obj.scale) @ np.append(centre, 1.0)
        return -float(np.linalg.norm(world[:3] - eye)), i

    transparent = sorted((i for i, obj in enumerate(scene.objects) if obj.material.transparent), key=distance)
    return opaque + transparent
