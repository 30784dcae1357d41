"""Texture images for both backends: files, built-ins, and the one mipmap chain both sample.

A :class:`Texture` holds every mipmap level as (h, w, 4) uint8 RGBA with row 0 at t = 0, the
BOTTOM of the picture (OpenGL's and OBJ's texture-coordinate convention). The levels are made
here, once, and uploaded to the GPU as they are, so both backends read the same texels: only the
sampling (filtering, LOD selection) is left to each.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import SceneError

BUILTIN_TEXTURES = ("checker", "uv_grid")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tga", ".tif", ".tiff", ".webp")


@dataclass(frozen=True, eq=False)
class Texture:
    """levels : list of (h_k, w_k, 4) uint8, level 0 first, each half the size of the one before."""

    levels: tuple
    name: str = ""

    @property
    def size(self) -> tuple[int, int]:
        h, w = self.levels[0].shape[:2]
        return (w, h)


def mip_chain(base: np.ndarray) -> tuple:
    """All mipmap levels of a (h, w, 4) uint8 image, down to 1x1, by 2x2 box filtering.

    Level k+1 has size max(1, floor(w_k / 2)) x max(1, floor(h_k / 2)) (spec 8.14.4); an odd
    last row or column is dropped, a side of 1 is kept. Each texel is the rounded mean of its
    2x2 (or 2x1) parents.
    """
    levels = [np.ascontiguousarray(base, dtype=np.uint8)]
    while max(levels[-1].shape[:2]) > 1:
        prev = levels[-1].astype(np.uint32)
        h, w = prev.shape[:2]
        nh, nw = max(1, h // 2), max(1, w // 2)
        rows = prev[: nh * 2].reshape(nh, 2, w, 4) if h > 1 else prev.reshape(1, 1, w, 4)
        block = rows[:, :, : nw * 2].reshape(rows.shape[0], rows.shape[1], nw, 2, 4) if w > 1 else rows.reshape(rows.shape[0], rows.shape[1], 1, 1, 4)
        count = block.shape[1] * block.shape[3]
        levels.append(((block.sum(axis=(1, 3)) + count // 2) // count).astype(np.uint8))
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
    """The :class:`Texture` of a built-in name or an image path; SceneError naming a bad file."""
    if isinstance(source, str) and source in BUILTIN_IMAGES:
        return Texture(mip_chain(BUILTIN_IMAGES[source]()), source)  # drawn bottom row first already
    path = Path(source)
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as img:
            rgba = np.asarray(img.convert("RGBA"))
    except FileNotFoundError:
        raise SceneError(f"{path}: texture file not found") from None
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else "not an image"
        raise SceneError(f"{path}: cannot read texture: {reason}") from None
    if rgba.size == 0:
        raise SceneError(f"{path}: cannot read texture: the image is empty")
    # images are stored top row first; texture row 0 is t = 0, the bottom
    return Texture(mip_chain(np.ascontiguousarray(rgba[::-1])), path.name)
