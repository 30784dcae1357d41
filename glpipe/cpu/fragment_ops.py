"""Per-fragment operations (spec 17.3) in GL's order; here, the depth test and the writes.

The depth test keeps, per pixel, the fragment with the smallest depth; on equal depth GL_LESS
rejects the later fragment, so the earliest primitive wins. Both are one integer minimum over a
key ``depth << 40 | primitive``. The buffer of those keys is a visibility buffer: after all
draws it says which primitive each pixel shows, and only those fragments are shaded (see
pipeline.py). Depth writes are on (glDepthMask(GL_TRUE)), as in every glpipe scene.
"""
from __future__ import annotations

import numpy as np

from .state import DEPTH_MAX, DepthState

PRIMITIVE_BITS = 40
PRIMITIVE_MASK = np.uint64((1 << PRIMITIVE_BITS) - 1)
EMPTY = np.uint64((DEPTH_MAX << PRIMITIVE_BITS) | ((1 << PRIMITIVE_BITS) - 1))


class VisibilityBuffer:
    """Per pixel (GL row order, flattened): the key of the fragment kept so far.

    key : (H * W,) uint64   ``depth << 40 | primitive``; EMPTY where nothing passed
    """

    def __init__(self, size, clear_depth_fixed: int):
        width, height = size
        self.size = size
        self.clear_depth = np.uint64(clear_depth_fixed)
        self.key = np.full(width * height, EMPTY, dtype=np.uint64)

    def depth_test(self, state: DepthState, pixel: np.ndarray, depth_fixed: np.ndarray, primitive: np.ndarray) -> None:
        """Test fragments ``(pixel, depth, primitive)`` against the buffer, all at once.

        pixel : (k,) int64 flat pixel index; depth_fixed : (k,) uint32; primitive : (k,) int64
        """
        if not state.test_enabled or state.func != "less" or not state.write:
            raise NotImplementedError("the reference implements GL_DEPTH_TEST on, GL_LESS, depth writes on")
        # the cleared value is the first comparison: z must be below it to pass GL_LESS
        passes = depth_fixed.astype(np.uint64) < self.clear_depth
        key = (depth_fixed[passes].astype(np.uint64) << np.uint64(PRIMITIVE_BITS)) | primitive[passes].astype(np.uint64)
        np.minimum.at(self.key, pixel[passes], key)

    def winners(self):
        """(pixel (p,) int64, primitive (p,) int64, depth_fixed (p,) uint32) of every pixel drawn."""
        drawn = np.flatnonzero(self.key != EMPTY)
        key = self.key[drawn]
        return drawn, (key & PRIMITIVE_MASK).astype(np.int64), (key >> np.uint64(PRIMITIVE_BITS)).astype(np.uint32)


class PainterBuffer:
    """With the depth test off (the painter's algorithm), the last fragment drawn wins a pixel
    and depth is not written (spec 17.3.4: no depth write without the depth test)."""

    def __init__(self, size):
        width, height = size
        self.size = size
        self.last = np.full(width * height, -1, dtype=np.int64)

    def depth_test(self, state, pixel: np.ndarray, depth_fixed: np.ndarray, primitive: np.ndarray) -> None:
        np.maximum.at(self.last, pixel, primitive)

    def winners(self):
        drawn = np.flatnonzero(self.last >= 0)
        return drawn, self.last[drawn], np.full(len(drawn), DEPTH_MAX, dtype=np.uint32)
