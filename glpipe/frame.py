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


# PNG colour types by channel count: grey, grey + alpha, RGB, RGBA (PNG spec 11.2.2)
PNG_COLOR_TYPES = {1: 0, 2: 4, 3: 2, 4: 6}


def encode_png(image: np.ndarray) -> bytes:
    """A PNG file of an (H, W), (H, W, 1|2|3|4) uint8 image, quickly.

    Every row uses PNG's "Up" filter (the byte-wise difference from the row above, formed in
    numpy) and the rows are deflated by ISA-L (python-isal; zlib's deflate when it is absent):
    a 3000 x 560 composite encodes in about 2 ms where Pillow's encoder takes 40.
    """
    try:
        from isal import isal_zlib as deflate
    except ImportError:  # the same stream, slower
        import zlib as deflate
    import struct
    import zlib

    pixels = np.ascontiguousarray(image, dtype=np.uint8)
    if pixels.ndim == 2:
        pixels = pixels[..., None]
    height, width, channels = pixels.shape
    if channels not in PNG_COLOR_TYPES or height == 0 or width == 0:
        raise GlpipeError(f"cannot write a PNG of a {pixels.shape} array: expected (H, W, 1|2|3|4) uint8")
    rows = pixels.reshape(height, width * channels)
    filtered = np.empty((height, width * channels + 1), dtype=np.uint8)
    filtered[:, 0] = 2                      # filter type Up; the first row's "above" is zeros
    filtered[0, 1:] = rows[0]
    np.subtract(rows[1:], rows[:-1], out=filtered[1:, 1:])  # uint8 arithmetic wraps modulo 256

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", width, height, 8, PNG_COLOR_TYPES[channels], 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", deflate.compress(memoryview(filtered.reshape(-1)), 1))
            + chunk(b"IEND", b""))


def write_png(path, rgba: np.ndarray) -> None:
    """(H, W, 3|4) uint8 image (or grey) to a PNG file, via a temporary file and a rename."""
    data = encode_png(rgba)
    atomic_write(path, lambda handle: handle.write(data))


def write_npy(path, array: np.ndarray) -> None:
    """An array to a .npy file, via a temporary file and a rename."""
    atomic_write(path, lambda handle: np.save(handle, array))
