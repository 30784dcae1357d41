"""The result of a render and the atomic writers for its files."""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import GlpipeError


@dataclass(frozen=True, eq=False)
class Frame:
    """One rendered image.

    color : (H, W, 4) uint8    RGBA, row 0 is the TOP row of the image
    depth : (H, W) float32     GL window z in [0, 1] as stored in the depth buffer; 1.0 = background
    backend : str              "gpu" or "cpu"
    """

    color: np.ndarray
    depth: np.ndarray
    backend: str = ""

    @property
    def size(self) -> tuple[int, int]:
        return (self.color.shape[1], self.color.shape[0])

    @property
    def coverage(self) -> np.ndarray:
        """(H, W) bool: pixels that some fragment reached (depth below the cleared 1.0)."""
        return self.depth < 1.0

    def save(self, path, depth_path=None) -> None:
        """Write the colour as PNG (and the depth as .npy), each whole or not at all."""
        write_png(path, self.color)
        if depth_path is not None:
            write_npy(depth_path, self.depth)


def atomic_write(path, write) -> None:
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise GlpipeError(f"{path}: cannot write: folder {directory} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=directory)
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; a written file gets the usual mode
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError):
            raise GlpipeError(f"{path}: cannot write: {exc.strerror or exc}") from None
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_png(path, rgba: np.ndarray) -> None:
    """(H, W, 3|4) uint8 image to a PNG file, via a temporary file and a rename."""
    from PIL import Image

    image = Image.fromarray(np.ascontiguousarray(rgba))
    atomic_write(path, lambda handle: image.save(handle, format="PNG", compress_level=1))


def write_npy(path, array: np.ndarray) -> None:
    """An array to a .npy file, via a temporary file and a rename."""
    atomic_write(path, lambda handle: np.save(handle, array))
