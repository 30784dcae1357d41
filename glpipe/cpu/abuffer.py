"""The seed's A-buffer: every fragment of every transparent surface kept in per-pixel lists,
resolved at the end in depth order, so the result does not depend on the order of drawing.

Resolution weights each list element as the seed says: back to front, each fragment's colour
over what lies behind it with its alpha, C = a C_fragment + (1 - a) C_behind, starting from the
opaque colour (the z-buffered image) behind them all.
"""
from __future__ import annotations

import numpy as np


class ABuffer:
    """Fragment lists, all pixels at once: each fragment a (pixel, depth, rgba) row."""

    def __init__(self, size):
        self.size = size
        self._pixels, self._depths, self._colors = [], [], []

    def add(self, pixel: np.ndarray, depth: np.ndarray, rgba: np.ndarray) -> None:
        """Append fragments: pixel (k,) flat index, depth (k,) window z, rgba (k, 4) float in [0, 1]."""
        self._pixels.append(np.asarray(pixel, dtype=np.int64))
        self._depths.append(np.asarray(depth, dtype=np.float64))
        self._colors.append(np.asarray(rgba, dtype=np.float64))

    def lists(self):
        """(pixel, depth, rgba) of every fragment, each pixel's list sorted farthest first."""
        if not self._pixels:
            return np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 4))
        pixel, depth, rgba = np.concatenate(self._pixels), np.concatenate(self._depths), np.concatenate(self._colors)
        order = np.lexsort((-depth, pixel))
        return pixel[order], depth[order], rgba[order]

    def resolve(self, opaque_rgb: np.ndarray, opaque_depth: np.ndarray) -> np.ndarray:
        """(H * W, 3) float: the lists composited over ``opaque_rgb`` (H * W, 3), farthest first.

        Fragments behind the opaque surface (depth >= opaque_depth) are hidden and skipped.
        """
        out = np.array(opaque_rgb, dtype=np.float64)
        pixel, depth, rgba = self.lists()
        visible = depth < opaque_depth[pixel]
        pixel, rgba = pixel[visible], rgba[visible]
        first = np.r_[True, pixel[1:] != pixel[:-1]] if len(pixel) else np.zeros(0, bool)
        layer = np.arange(len(pixel)) - np.maximum.accumulate(np.where(first, np.arange(len(pixel)), 0))
        for k in range(int(layer.max()) + 1 if len(layer) else 0):
            sel = layer == k
            p, a = pixel[sel], rgba[sel, 3:4]
            out[p] = a * rgba[sel, :3] + (1 - a) * out[p]
        return out
