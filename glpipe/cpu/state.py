"""GL state as plain structures, with OpenGL's defaults (the spec's state tables)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..plan import DepthState  # the depth test's state (spec 17.3.4), as the plan's draws carry it

SUBPIXEL_BITS = 8  # llvmpipe's (and most GPUs') sub-pixel precision of window coordinates
DEPTH_BITS = 24    # the depth buffer: unsigned normalized, as GL_DEPTH_COMPONENT24


@dataclass
class Viewport:
    """glViewport(x, y, width, height) and glDepthRange(near, far)."""

    x: int = 0
    y: int = 0
    width: int = 0
    height: int = 0
    depth_near: float = 0.0
    depth_far: float = 1.0


@dataclass
class RasterState:
    """Polygon facing and culling (spec 14.6.1): glFrontFace, glCullFace, GL_CULL_FACE."""

    front_face: str = "ccw"
    cull_enabled: bool = False
    cull_face: str = "back"
    # screen-space affine interpolation instead of perspective-correct (GLSL `noperspective`)
    perspective_correct: bool = True


@dataclass
class GLState:
    viewport: Viewport = field(default_factory=Viewport)
    raster: RasterState = field(default_factory=RasterState)
    depth: DepthState = field(default_factory=DepthState)


@dataclass
class Framebuffer:
    """Colour and depth attachments, rows in GL order (row 0 = window y 0 = the BOTTOM row).

    color : (H, W, 4) uint8
    depth : (H, W) uint32   fixed-point depth, DEPTH_BITS wide
    """

    color: np.ndarray
    depth: np.ndarray
    ids: np.ndarray | None = None  # (H, W) uint32 object ids, for a target of the "r32f" format

    @classmethod
    def cleared(cls, size, clear_color, clear_depth=1.0) -> "Framebuffer":
        width, height = size
        color = np.empty((height, width, 4), dtype=np.uint8)
        # the clear colour's 4 bytes as one word, filled: many times faster than broadcasting (4,) bytes
        word = np.ascontiguousarray(float_to_unorm8(np.asarray(clear_color, dtype=np.float32))).view(np.uint32)
        color.view(np.uint32).fill(word[0])
        depth = np.full((height, width), depth_to_fixed(np.float32(clear_depth)), dtype=np.uint32)
        return cls(color, depth)


def float_to_unorm8(c: np.ndarray) -> np.ndarray:
    """Spec 2.3.5.1: clamp to [0, 1], then round(c * 255), as a framebuffer write converts colour.

    The spec leaves exact halves open; the float32 product is rounded half to even, as llvmpipe
    does (measured: every (k + 1/2) / 255 goes to the even neighbour)."""
    from . import kernels

    if kernels.enabled() and isinstance(c, np.ndarray) and c.dtype == np.float32 and c.ndim and c.flags.c_contiguous:
        return kernels.get().float_to_unorm8(c)
    # a NaN colour (a zero normal's lighting, undefined in GLSL) is written as 0, without a warning
    c = np.nan_to_num(np.asarray(c, dtype=np.float32), nan=0.0)
    return np.rint(np.clip(c, 0.0, 1.0) * np.float32(255.0)).astype(np.uint8)


DEPTH_MAX = (1 << DEPTH_BITS) - 1


def depth_to_fixed(z: np.ndarray) -> np.ndarray:
    """Window z in [0, 1] to the depth buffer's fixed point: round(z * (2^24 - 1))."""
    return np.rint(np.clip(np.asarray(z, dtype=np.float64), 0.0, 1.0) * DEPTH_MAX).astype(np.uint32)


def fixed_to_depth(d: np.ndarray) -> np.ndarray:
    """The depth buffer's fixed point read back as float32 window z (what glReadPixels returns)."""
    from . import kernels

    if kernels.enabled() and isinstance(d, np.ndarray) and d.dtype == np.uint32 and d.flags.c_contiguous:
        return kernels.get().fixed_to_depth(d, DEPTH_MAX)
    return (d.astype(np.float64) / DEPTH_MAX).astype(np.float32)
