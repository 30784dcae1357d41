"""Texture images for both backends: files, built-ins, and the one mipmap chain both sample.

A :class:`Texture` holds every mipmap level as (h, w, 4) uint8 RGBA with row 0 at t = 0, the
BOTTOM of the picture (OpenGL's and OBJ's texture-coordinate convention). The levels are made
here, once, and uploaded to the GPU as they are, so both backends read the same texels: only the
sampling (filtering, LOD selection) is left to each.
"""
from __future__ import annotations

import contextlib
import functools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import SceneError

BUILTIN_TEXTURES = ("checker", "uv_grid")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tga", ".tif", ".tiff", ".webp")

# the largest image side accepted: GL's usual MAX_TEXTURE_SIZE (a GPU may allow less; it says so)
MAX_IMAGE_SIDE = 16384
# a 16384^2 image of 16-bit RGBA, uncompressed, plus headers: anything larger is not an image we take
MAX_IMAGE_BYTES = MAX_IMAGE_SIDE * MAX_IMAGE_SIDE * 8 + (1 << 20)


@dataclass(frozen=True, eq=False)
class Texture:
    """levels : list of (h_k, w_k, 4) uint8, level 0 first, each half the size of the one before."""

    levels: tuple = field(repr=False)
    name: str = ""

    @property
    def size(self) -> tuple[int, int]:
        h, w = self.levels[0].shape[:2]
        return (w, h)

    # equal when the texels are (a scene read again from its TOML equals the scene), hashed by
    # what is cheap; the same object short-cuts both
    def __eq__(self, other) -> bool:
        if self is other:
            return True
        if not isinstance(other, Texture):
            return NotImplemented
        return self.name == other.name and len(self.levels) == len(other.levels) and all(
            np.array_equal(a, b) for a, b in zip(self.levels, other.levels))

    def __hash__(self) -> int:
        return hash((self.name, self.levels[0].shape))


def mip_chain(base: np.ndarray) -> tuple:
    """All mipmap levels of a (h, w, 4) uint8 image, down to 1x1, by 2x2 box filtering.

    Level k+1 has size max(1, floor(w_k / 2)) x max(1, floor(h_k / 2)) (spec 8.14.4); an odd
    last row or column is dropped, a side of 1 is kept. Each texel is the rounded mean of its
    2x2 (or 2x1) parents. The parents are summed as strided views into a uint16 level a quarter
    of the size, so a 16384^2 base needs 0.5 GiB more, not a 4 GiB widened copy.
    """
    levels = [np.ascontiguousarray(base, dtype=np.uint8)]
    while max(levels[-1].shape[:2]) > 1:
        prev = levels[-1]
        h, w = prev.shape[:2]
        nh, nw = max(1, h // 2), max(1, w // 2)
        rows = [prev[0:2 * nh:2], prev[1:2 * nh:2]] if h > 1 else [prev]
        parents = [r[:, c:2 * nw:2] for r in rows for c in (0, 1)] if w > 1 else rows
        total = parents[0].astype(np.uint16)
        for more in parents[1:]:
            total += more
        count = len(parents)
        levels.append(((total + count // 2) // count).astype(np.uint8))
    return tuple(levels)


def checker(size: int = 256, squares: int = 8) -> np.ndarray:
    """A black-and-white checkerboard, ``squares`` per side."""
    i = np.arange(size) * squares // size
    board = (i[:, None] + i[None, :]) % 2
    img = np.where(board[..., None] == 0, np.array([235, 235, 235, 255]), np.array([30, 30, 30, 255]))
    return img.astype(np.uint8)


def uv_grid(size: int = 256, cells: int = 8) -> np.ndarray:
    """u in red, v in green, grid lines every 1/cells, and a marker cell at (0, 0) (bottom-left)."""
    t = (np.arange(size) + 0.5) / size
    u, v = np.meshgrid(t, t)  # row index is v: row 0 is v = 0, the bottom
    img = np.zeros((size, size, 4), dtype=np.float64)
    img[..., 0] = 0.15 + 0.8 * u
    img[..., 1] = 0.15 + 0.8 * v
    img[..., 2] = 0.35
    img[..., 3] = 1.0
    line = (np.minimum((u * cells) % 1, (v * cells) % 1) < 0.06)
    img[line, :3] = 0.95
    corner = (u < 1 / cells) & (v < 1 / cells) & ~line
    img[corner, :3] = (0.1, 0.1, 0.9)
    return np.rint(img * 255).astype(np.uint8)


BUILTIN_IMAGES = {"checker": checker, "uv_grid": uv_grid}


def texture_source(value: str, base_dir: Path) -> str | Path:
    """A built-in texture name as it is, or the absolute path of an image file."""
    if value in BUILTIN_TEXTURES:
        return value
    return (base_dir / value).resolve()


@functools.lru_cache(maxsize=32)
def load_texture(source) -> Texture:
    """The :class:`Texture` of a built-in name or an image path (or a Texture, as it is: a mesh
    file's own); SceneError naming a bad file."""
    if isinstance(source, Texture):
        return source
    if isinstance(source, str) and source in BUILTIN_IMAGES:
        return Texture(mip_chain(BUILTIN_IMAGES[source]()), source)  # drawn bottom row first already
    path = Path(source)
    return texture_from_rgba(read_image(path, "texture", SceneError), path.name)


def texture_from_rgba(rgba: np.ndarray, name: str = "") -> Texture:
    """The Texture of an (H, W, 4) uint8 image stored top row first (as files store them)."""
    # texture row 0 is t = 0, the bottom
    return Texture(mip_chain(np.ascontiguousarray(rgba[::-1])), name)


@contextlib.contextmanager
def open_image(path, what: str = "image", error=SceneError):
    """A checked, not yet decoded Pillow image of a file (``with open_image(...) as img``).

    The file must be a regular file (``outputs.open_input``); each side at most MAX_IMAGE_SIDE,
    checked from the header before any pixel is decoded. Pillow's "decompression bomb" limit
    (89 megapixels) is raised to MAX_IMAGE_SIDE^2, which a GPU takes as one texture.
    """
    import warnings

    from PIL import Image

    from .outputs import open_input

    with open_input(path, what, MAX_IMAGE_BYTES, error) as handle:
        if Image.MAX_IMAGE_PIXELS is not None and Image.MAX_IMAGE_PIXELS < MAX_IMAGE_SIDE ** 2:
            Image.MAX_IMAGE_PIXELS = MAX_IMAGE_SIDE ** 2
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", Image.DecompressionBombWarning)  # the sides are checked below
                img = Image.open(handle)
        except Image.DecompressionBombError:
            raise error(f"{path}: {what} has more pixels than {MAX_IMAGE_SIDE}x{MAX_IMAGE_SIDE}, "
                        "the largest image taken (the GL texture limit)") from None
        except Exception as exc:  # any decoder failure on a user's file is a bad file, not a glpipe bug
            raise error(f"{path}: cannot read {what}: {_first_line(exc, 'not an image')}") from None
        with img:
            w, h = img.size
            if w > MAX_IMAGE_SIDE or h > MAX_IMAGE_SIDE:
                raise error(f"{path}: {what} is {w}x{h}, expected at most {MAX_IMAGE_SIDE} pixels per side "
                            "(the GL texture limit)")
            if w == 0 or h == 0:
                raise error(f"{path}: cannot read {what}: the image is empty")
            yield img


def read_image(path, what: str = "image", error=SceneError) -> np.ndarray:
    """(H, W, 4) uint8 RGBA of an image file, top row first; ``error`` (one line) when it is not
    one (see ``open_image`` for the checks).

    16-bit and 32-bit grey are scaled to 8 bits (65535 -> 255, mid-grey stays mid-grey), not
    clipped as Pillow's conversion does.
    """
    with open_image(path, what, error) as img:
        try:
            if img.mode.startswith("I"):  # "I;16", "I;16B", ... and "I": 16-bit grey as Pillow reads it
                grey = np.asarray(img)
                grey = grey.astype(np.uint32) if grey.dtype.kind == "u" else np.clip(grey, 0, 65535).astype(np.uint32)
                grey = ((grey * 2 + 257) // 514).astype(np.uint8)  # round(v / 257), v <= 65535
                rgba = np.empty(grey.shape[:2] + (4,), dtype=np.uint8)
                rgba[..., :3] = grey[..., None]
                rgba[..., 3] = 255
                return rgba
            return np.asarray(img.convert("RGBA"))
        except Exception as exc:  # truncated or corrupt pixel data
            raise error(f"{path}: cannot read {what}: {_first_line(exc, 'broken image data')}") from None


def _first_line(exc: BaseException, default: str) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else default
