"""The order both backends draw a scene's objects in."""
from __future__ import annotations

import numpy as np

from .camera import object_centre


def draw_order(scene) -> list[int]:
    """Object indices: the opaque ones in scene order, then the transparent ones back to front.

    Transparent objects are blended over what is already drawn, so the farthest goes first:
    sorted by the distance from the eye to the centre of the object's world-space bounding box
    (scene order breaks ties). Within one object, triangles keep their submitted order.
    """
    opaque = [i for i, obj in enumerate(scene.objects) if not obj.material.transparent]
    eye = np.asarray(scene.camera.eye, dtype=np.float64)

    def distance(i):
        return -float(np.linalg.norm(object_centre(scene.objects[i]) - eye)), i

    transparent = sorted((i for i, obj in enumerate(scene.objects) if obj.material.transparent), key=distance)
    return opaque + transparent
