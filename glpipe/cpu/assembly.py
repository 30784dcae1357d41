"""Primitive assembly (spec 10.1): independent triangles from indexed vertices."""
from __future__ import annotations

import numpy as np


def assemble_triangles(faces: np.ndarray, *per_vertex: np.ndarray):
    """Gather (n, c) per-vertex arrays into (m, 3, c) per-triangle arrays through (m, 3) indices."""
    faces = np.asarray(faces, dtype=np.int64)
    return tuple(np.take(a, faces, axis=0) for a in per_vertex)  # take: a faster gather than a[faces]
