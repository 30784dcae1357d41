"""The result of a render and the atomic writers for its files."""
from __future__ import annotations

import os  # noqa: F401  (tests reach os.fdopen through this module to simulate a full disk)
from dataclasses import dataclass

import numpy as np

from .errors import GlpipeError
from .outputs import Outputs, atomic_write  # noqa: F401  (atomic_write: this module's API before outputs.py)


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

    def save(self, path, depth_path=None, outputs: Outputs | None = None) -> None:
        """Write the colour as PNG (and the depth as .npy): both whole, or neither.

        ``outputs``: a transaction of the caller's to add both files to (committed by it).
        """
        if outputs is None:
            with Outputs() as own:
                return self.save(path, depth_path, own)
        outputs.check(path, depth_path)
        outputs.write_bytes(path, encode_png(self.color))
        if depth_path is not None:
            outputs.write(depth_path, lambda handle: np.save(handle, self.depth))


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


def write_png(path, rgba: np.ndarray, outputs: Outputs | None = None) -> None:
    """(H, W, 3|4) uint8 image (or grey) to a PNG file, via a temporary file and a rename
    (at ``outputs``' commit, when given)."""
    data = encode_png(rgba)
    if outputs is not None:
        outputs.write_bytes(path, data)
    else:
        atomic_write(path, lambda handle: handle.write(data))


def write_npy(path, array: np.ndarray, outputs: Outputs | None = None) -> None:
    """An array to a .npy file, via a temporary file and a rename (at ``outputs``' commit)."""
    if outputs is not None:
        outputs.write(path, lambda handle: np.save(handle, array))
    else:
        atomic_write(path, lambda handle: np.save(handle, array))
