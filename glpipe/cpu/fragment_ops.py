"""Per-fragment operations (spec 17.3) in GL's order: the depth test, blending, the writes, and
the A-buffer that transparency = "abuffer" resolves.

With depth writes on, the depth test keeps per pixel the fragment with the smallest depth; on
equal depth GL_LESS rejects the later fragment (the earliest primitive wins) and GL_LEQUAL
accepts it (the latest wins). Both are one integer minimum over a key ``depth << 40 | rank``.
The buffer of those keys is a visibility buffer: after a batch of draws it says which primitive
each pixel shows, and only those fragments are shaded (see pipeline.py).
"""
from __future__ import annotations

import numpy as np

from . import kernels, raster
from .state import DEPTH_MAX, DepthState, Framebuffer, float_to_unorm8

PRIMITIVE_BITS = 40
PRIMITIVE_MASK = np.uint64((1 << PRIMITIVE_BITS) - 1)
EMPTY = np.uint64((DEPTH_MAX << PRIMITIVE_BITS) | ((1 << PRIMITIVE_BITS) - 1))


class VisibilityBuffer:
    """Per pixel (GL row order, flattened): the key of the fragment kept so far.

    key   : (H * W,) uint64   ``depth << 40 | rank``; EMPTY where nothing passed
    depth : the depth buffer before the batch: one fixed-point value, or (H * W,) uint32
    func  : "less" or "lequal"
    """

    def __init__(self, size, depth, func: str = "less"):
        if func not in ("less", "lequal"):
            raise NotImplementedError(f"the reference's visibility buffer implements GL_LESS and GL_LEQUAL, not {func}")
        width, height = size
        self.size = size
        self.func = func
        depth = np.asarray(depth, dtype=np.uint32)
        if depth.ndim and len(depth) and (kernels.get().uniform(depth) if kernels.enabled() and depth.ndim == 1
                                          else depth.min() == depth.max()):
            depth = depth[0]  # a cleared buffer: one value to compare with, no gather per fragment
        self.depth = depth
        self.key = np.full(width * height, EMPTY, dtype=np.uint64)

    def depth_test(self, state: DepthState, pixel: np.ndarray, depth_fixed: np.ndarray, primitive: np.ndarray) -> None:
        """Test fragments ``(pixel, depth, primitive)`` against the buffer, all at once.

        pixel : (k,) int64 flat pixel index; depth_fixed : (k,) uint32; primitive : (k,) int64
        """
        if not state.test or state.func != self.func or not state.write:
            raise NotImplementedError("a visibility buffer batches draws with the depth test on and depth writes on")
        before = self.depth if self.depth.ndim == 0 else self.depth[pixel]
        passes = depth_fixed < before if self.func == "less" else depth_fixed <= before
        rank = primitive[passes].astype(np.uint64)
        if self.func == "lequal":
            rank = PRIMITIVE_MASK - 1 - rank  # the latest primitive has the smallest key
        key = (depth_fixed[passes].astype(np.uint64) << np.uint64(PRIMITIVE_BITS)) | rank
        if kernels.enabled():
            kernels.get().keep_minimum(self.key, *raster.fragment_arrays(pixel[passes]), key)
        else:
            np.minimum.at(self.key, pixel[passes], key)

    def winners(self, span: slice = slice(None)):
        """(pixel (p,) int64, primitive (p,) int64, depth_fixed (p,) uint32) of every pixel drawn,
        ascending; ``span``: only those of a range of flat pixel indices (a slice, step 1)."""
        start, stop, _ = span.indices(len(self.key))
        if kernels.enabled():
            return kernels.get().winners(self.key, start, stop, EMPTY, self.func == "lequal", int(PRIMITIVE_MASK) - 1)
        drawn = np.flatnonzero(self.key[start:stop] != EMPTY) + start
        key = self.key[drawn]
        rank = key & PRIMITIVE_MASK
        if self.func == "lequal":
            rank = PRIMITIVE_MASK - 1 - rank
        return drawn, rank.astype(np.int64), (key >> np.uint64(PRIMITIVE_BITS)).astype(np.uint32)


class PainterBuffer:
    """With the depth test off (the painter's algorithm), the last fragment drawn wins a pixel
    and depth is not written (spec 17.3.4: no depth write without the depth test)."""

    writes_depth = False

    def __init__(self, size):
        width, height = size
        self.size = size
        self.last = np.full(width * height, -1, dtype=np.int64)

    def depth_test(self, state, pixel: np.ndarray, depth_fixed: np.ndarray, primitive: np.ndarray) -> None:
        np.maximum.at(self.last, pixel, primitive)

    def winners(self, span: slice = slice(None)):
        """As VisibilityBuffer.winners (the depth: the buffer's, as nothing writes it)."""
        start, stop, _ = span.indices(len(self.last))
        drawn = np.flatnonzero(self.last[start:stop] >= 0) + start
        return drawn, self.last[drawn], np.full(len(drawn), DEPTH_MAX, dtype=np.uint32)


VisibilityBuffer.writes_depth = True


def depth_test_no_write(state: DepthState, depth_buffer: np.ndarray, pixel: np.ndarray, depth_fixed: np.ndarray) -> np.ndarray:
    """(k,) bool: the fragments that pass the depth test against ``depth_buffer`` ((H * W,) uint32),
    which is left as it is (glDepthMask(GL_FALSE)); everything passes with the test off."""
    if not state.test:
        return np.ones(len(pixel), dtype=bool)
    before = depth_buffer[pixel]
    tests = {"less": np.less, "lequal": np.less_equal, "greater": np.greater, "gequal": np.greater_equal,
             "equal": np.equal, "notequal": np.not_equal}
    if state.func in tests:
        return tests[state.func](depth_fixed, before)
    return np.full(len(pixel), state.func == "always")


def write_color(color: np.ndarray, pixel: np.ndarray, rgba: np.ndarray) -> None:
    """The colour write without blending (spec 17.4): (k, 4) float32 fragment colours converted
    to the 8-bit buffer (state.float_to_unorm8) at (k,) flat pixels of ``color``, (H * W, 4) uint8.
    No two fragments may share a pixel (a visibility buffer's winners)."""
    if kernels.enabled() and rgba.dtype == np.float32 and rgba.ndim == 2 and color.flags.c_contiguous:
        kernels.get().write_unorm8(color, *raster.fragment_arrays(pixel), rgba)
        return
    rgba8 = np.ascontiguousarray(float_to_unorm8(rgba))
    # a pixel's 4 bytes as one word: a faster scatter
    color.view(np.uint32)[:, 0][pixel] = rgba8.view(np.uint32)[:, 0]


def mul8(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """x y / 255 for 8-bit x and y, as 8-bit blending hardware rounds it: p = x y,
    (p + (p >> 8) + 128) >> 8 (measured on llvmpipe: every pixel of 12 blends of random colours
    and opacities over a random image)."""
    p = x * y
    return (p + (p >> 8) + 128) >> 8


def blend(framebuffer: Framebuffer, pixel: np.ndarray, order: np.ndarray, rgba: np.ndarray, blend_state=None) -> None:
    """Blend fragments into the colour buffer in primitive order (spec 17.3.6).

    glBlendFuncSeparate(SRC_ALPHA, ONE_MINUS_SRC_ALPHA, ONE, ONE_MINUS_SRC_ALPHA): colour
    C = a_s C_s + (1 - a_s) C_d, alpha A = a_s + (1 - a_s) A_d. On an 8-bit colour buffer the
    blend runs in 8-bit fixed point: the fragment's colour and alpha are converted to 8 bits
    first (as a write converts them), the products are ``mul8``, and each result is stored as 8
    bits. Fragments of the same pixel are applied one layer at a time, earliest primitive first.
    """
    if blend_state is not None:
        factors = (blend_state.src_rgb, blend_state.dst_rgb, blend_state.src_alpha, blend_state.dst_alpha)
        if factors != ("src_alpha", "one_minus_src_alpha", "one", "one_minus_src_alpha") or blend_state.equation != "add":
            raise NotImplementedError(f"the reference blends with SRC_ALPHA, ONE_MINUS_SRC_ALPHA, ONE, "
                                      f"ONE_MINUS_SRC_ALPHA and FUNC_ADD, not {factors} {blend_state.equation}")
    color = framebuffer.color.reshape(-1, 4)
    sort = np.lexsort((order, pixel))
    pixel, src = pixel[sort], float_to_unorm8(rgba[sort]).astype(np.int32)
    if kernels.enabled() and color.flags.c_contiguous:
        kernels.get().blend_sorted(color, *raster.fragment_arrays(pixel), src)
        return
    first = np.r_[True, pixel[1:] != pixel[:-1]] if len(pixel) else np.zeros(0, bool)
    layer = np.arange(len(pixel)) - np.maximum.accumulate(np.where(first, np.arange(len(pixel)), 0))
    for k in range(int(layer.max()) + 1 if len(layer) else 0):
        sel = layer == k
        p, s = pixel[sel], src[sel]
        dst = color[p].astype(np.int32)
        a = s[:, 3:4]
        out = np.concatenate([mul8(s[:, :3], a) + mul8(dst[:, :3], 255 - a), a + mul8(dst[:, 3:4], 255 - a)], axis=1)
        color[p] = np.minimum(out, 255).astype(np.uint8)


def resolve_abuffer(framebuffer: Framebuffer, pixel: np.ndarray, z: np.ndarray, order: np.ndarray, rgba: np.ndarray,
                    max_layers: int) -> None:
    """The seed's A-buffer: every transparent fragment kept in per-pixel lists and resolved in
    depth order, so the result does not depend on the order of drawing.

    pixel (k,) int64, z (k,) float32 window z, order (k,) submission order, rgba (k, 4) float32.
    Resolved as depth peeling resolves it: per pixel the fragments are taken nearest first; a
    fragment at exactly the depth of the one taken before it is skipped (peeling keeps one
    fragment per depth: the first drawn); at most ``max_layers`` are kept. Each is blended over
    the image farthest first, with the framebuffer's 8-bit results in between.

    Returns the indices (j,) of the fragments blended and their blend order (j,) (per pixel,
    the smaller first).
    """
    if len(pixel) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    z = z.astype(np.float32)
    sort = np.lexsort((order, z, pixel))
    pixel, z, rgba = pixel[sort], z[sort], rgba[sort]
    new_pixel = np.r_[True, pixel[1:] != pixel[:-1]]
    keep = new_pixel | np.r_[True, z[1:] != z[:-1]]
    pixel, rgba, sort = pixel[keep], rgba[keep], sort[keep]
    new_pixel = np.r_[True, pixel[1:] != pixel[:-1]]
    rank = np.arange(len(pixel)) - np.maximum.accumulate(np.where(new_pixel, np.arange(len(pixel)), 0))
    near = rank < max_layers
    # farthest first: a larger rank is applied earlier
    blend(framebuffer, pixel[near], -rank[near], rgba[near])
    return sort[near], -rank[near]
