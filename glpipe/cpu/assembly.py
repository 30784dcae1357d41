"""Primitive assembly (spec 10.1): independent triangles from indexed vertices."""
from __future__ import annotations

import numpy as np


def triangle_indices(indices: np.ndarray | None, count: int) -> np.ndarray:
    """(m, 3) int64 vertex indices of glDrawElements(GL_TRIANGLES) with ``indices``, or of
    glDrawArrays(GL_TRIANGLES, 0, count) (consecutive vertices) when there are none.

    The pipeline keeps triangles in this indexed form up to triangle setup, so that what is
    computed per vertex (clip codes, the viewport transform, snapping, 1/w) is computed once
    per vertex, however many triangles share it."""
    if indices is None:
        return np.arange(count, dtype=np.int64).reshape(-1, 3)
    return np.asarray(indices, dtype=np.int64)


def assemble_triangles(faces: np.ndarray, *per_vertex: np.ndarray):
    """Gather (n, c) per-vertex arrays into (m, 3, c) per-triangle arrays through (m, 3) indices."""
    faces = np.asarray(faces, dtype=np.int64)
    return tuple(np.take(a, faces, axis=0) for a in per_vertex)  # take: a faster gather than a[faces]
