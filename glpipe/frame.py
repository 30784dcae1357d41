"""The result of a render and the atomic writers for its files."""
from __future__ import annotations

import os  # noqa: F401  (tests reach os.fdopen through this module to simulate a full disk)
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import GlpipeError
from .outputs import Outputs, atomic_write  # noqa: F401  (atomic_write: this module's API before outputs.py)


@dataclass(frozen=True, eq=False)
class Frame:
    """One rendered image.

    color : (H, W, 4) uint8    RGBA, row 0 is the TOP row of the image
    depth : (H, W) float32     GL window z in [0, 1] as stored in the depth buffer; 1.0 = background
    backend : str              "gpu" or "cpu"
    ids : (H, W) uint32 or None  the opaque object each pixel shows, object index + 1 (0: none;
                               transparent objects and 2D shapes leave it); rendered on request
    projection : (4, 4) float64 or None  the camera's projection matrix (column vectors), which
                               turns window z into distances: :meth:`depth_as`
    offscreen : dict or None   offscreen target name -> Frame of what the render drew there first
                               (the faces of dynamic cube maps, ``objects[k].faceF``); None: none
    """

    color: np.ndarray
    depth: np.ndarray
    backend: str = ""
    ids: np.ndarray | None = None
    projection: np.ndarray | None = None
    offscreen: dict | None = None

    @property
    def size(self) -> tuple[int, int]:
        return (self.color.shape[1], self.color.shape[0])

    @property
    def coverage(self) -> np.ndarray:
        """(H, W) bool: pixels that some fragment reached (depth below the cleared 1.0)."""
        return self.depth < 1.0

    def depth_as(self, kind: str = "window") -> np.ndarray:
        """(H, W) float32 depth as ``kind``:

        - "window": GL window z in [0, 1] as the depth buffer holds it (``depth``), 1.0 = background;
        - "linear": eye-space z distance along the view axis (-z_eye, scene units), inf = background;
        - "distance": Euclidean distance from the eye to the surface (scene units), inf = background.
        """
        from .camera import DEPTH_KINDS, depth_of_kind

        if kind not in DEPTH_KINDS:
            raise GlpipeError(f"depth kind: expected one of {', '.join(DEPTH_KINDS)}, got {kind!r}")
        if kind != "window" and self.projection is None:
            raise GlpipeError(f"depth kind {kind!r}: this frame does not know its camera's projection "
                              "(made by hand, not rendered): only 'window' depth")
        return depth_of_kind(self.depth, self.projection, kind)

    @property
    def linear_depth(self) -> np.ndarray:
        """(H, W) float32 eye-space z distance along the view axis; inf = background."""
        return self.depth_as("linear")

    @property
    def distance(self) -> np.ndarray:
        """(H, W) float32 Euclidean distance from the eye; inf = background."""
        return self.depth_as("distance")

    def save(self, path, depth_path=None, outputs: Outputs | None = None, ids_path=None,
             depth_kind: str = "window") -> None:
        """Write the colour in the format its suffix names (PNG, JPEG, WebP, GIF, BMP, TIFF) and
        the depth as .npy (float32), .png (16-bit, window z times 65535) or .tif (float32):
        both whole, or neither.

        ``outputs``: a transaction of the caller's to add the files to (committed by it).
        ``ids_path``: the object ids (render with ids) as .npy (uint32) or a 16-bit .png.
        ``depth_kind``: "window", "linear" or "distance" (:meth:`depth_as`); the last two as
        .npy or .tif only (a 16-bit PNG holds [0, 1]).
        """
        check_suffixes(path, depth_path, ids_path, depth_kind)
        if outputs is None:
            with Outputs() as own:
                return self.save(path, depth_path, own, ids_path, depth_kind)
        outputs.check(path, depth_path, ids_path)
        if ids_path is not None:
            if self.ids is None:
                raise GlpipeError(f"{ids_path}: this frame was rendered without object ids (render(..., ids=True))")
            outputs.write_bytes(ids_path, encode_ids(self.ids, Path(ids_path).suffix or ".npy"))
        if path is not None:  # None: the colour goes elsewhere (render -o -), the depth and ids here
            outputs.write_bytes(path, encode_image(self.color, Path(path).suffix or ".png"))
        if depth_path is not None:
            outputs.write_bytes(depth_path, encode_depth(self.depth_as(depth_kind), Path(depth_path).suffix or ".npy"))

    def _repr_png_(self) -> bytes:
        """The colour as PNG bytes: a notebook shows a Frame as its picture."""
        return encode_png(self.color)


# colour outputs by suffix (Pillow's format names); PNG is glpipe's own writer
IMAGE_FORMATS = {".png": "PNG", ".apng": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG", ".webp": "WEBP", ".gif": "GIF",
                 ".bmp": "BMP", ".tif": "TIFF", ".tiff": "TIFF"}
DEPTH_FORMATS = (".npy", ".png", ".tif", ".tiff")


IDS_FORMATS = (".npy", ".png")


def check_suffixes(path, depth_path=None, ids_path=None, depth_kind: str = "window") -> None:
    """GlpipeError naming the file when its suffix is not a format glpipe writes (a name without
    a suffix is PNG, or .npy for depth and ids; distances are not a 16-bit PNG's [0, 1])."""
    if depth_path is not None and depth_kind != "window" and Path(depth_path).suffix.lower() == ".png":
        raise GlpipeError(f"{depth_path}: expected .npy or .tif for {depth_kind} depth (a 16-bit PNG holds window "
                          "z in [0, 1] only)")
    if ids_path is not None and Path(ids_path).suffix.lower() not in (*IDS_FORMATS, ""):
        raise GlpipeError(f"{ids_path}: expected an object-id file suffix ({', '.join(IDS_FORMATS)})")
    if path is not None and Path(path).suffix.lower() not in (*IMAGE_FORMATS, ""):
        raise GlpipeError(f"{path}: expected an image suffix ({', '.join(IMAGE_FORMATS)})")
    if depth_path is not None and Path(depth_path).suffix.lower() not in (*DEPTH_FORMATS, ""):
        raise GlpipeError(f"{depth_path}: expected a depth file suffix ({', '.join(DEPTH_FORMATS)})")


def encode_image(rgba: np.ndarray, suffix: str) -> bytes:
    """(H, W, 4) uint8 as the bytes of the format ``suffix`` names (JPEG and BMP drop alpha)."""
    import io

    kind = IMAGE_FORMATS[suffix.lower()]
    if kind == "PNG":
        return encode_png(rgba)
    from PIL import Image

    image = Image.fromarray(np.ascontiguousarray(rgba))
    if kind in ("JPEG", "BMP"):
        image = image.convert("RGB")
    buffer = io.BytesIO()
    image.save(buffer, kind, **({"quality": 95} if kind == "JPEG" else {"lossless": True} if kind == "WEBP" else {}))
    return buffer.getvalue()


def encode_depth(depth: np.ndarray, suffix: str) -> bytes:
    """(H, W) float32 depth as .npy, a 16-bit grey PNG (round(z * 65535)) or a float32 TIFF."""
    import io

    buffer = io.BytesIO()
    suffix = suffix.lower()
    if suffix == ".npy":
        np.save(buffer, np.ascontiguousarray(depth, dtype=np.float32))
        return buffer.getvalue()
    from PIL import Image

    if suffix == ".png":
        levels = np.rint(np.clip(depth, 0.0, 1.0).astype(np.float64) * 65535).astype(np.uint16)
        Image.fromarray(levels).save(buffer, "PNG")
    else:
        Image.fromarray(np.ascontiguousarray(depth, dtype=np.float32), mode="F").save(buffer, "TIFF")
    return buffer.getvalue()


def encode_ids(ids: np.ndarray, suffix: str) -> bytes:
    """(H, W) uint32 object ids as .npy, or as a 16-bit grey PNG (at most 65535 objects)."""
    import io

    buffer = io.BytesIO()
    if suffix.lower() == ".npy":
        np.save(buffer, np.ascontiguousarray(ids, dtype=np.uint32))
        return buffer.getvalue()
    if ids.max(initial=0) > 65535:
        raise GlpipeError(f"object ids up to {int(ids.max())} do not fit a 16-bit PNG: expected .npy")
    from PIL import Image

    Image.fromarray(ids.astype(np.uint16)).save(buffer, "PNG")
    return buffer.getvalue()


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
    """(H, W, 3|4) uint8 image (or grey) to a PNG file — or to the format another image suffix
    names (.jpg, .webp, ...) — via a temporary file and a rename (at ``outputs``' commit)."""
    suffix = Path(path).suffix.lower()
    data = encode_png(rgba) if IMAGE_FORMATS.get(suffix, "PNG") == "PNG" else encode_image(rgba, suffix)
    if outputs is not None:
        outputs.write_bytes(path, data)
    else:
        atomic_write(path, lambda handle: handle.write(data))


def write_png_if_changed(path, rgba: np.ndarray) -> bool:
    """Write (H, W, 3|4) uint8 ``rgba`` as the PNG ``path`` unless that file already holds these
    pixels (as RGBA: a missing alpha reads as opaque), which then keeps its bytes and time stamp.
    True when the file was written."""
    path = Path(path)
    if path.is_file():
        from .textures import read_image

        try:
            old = read_image(path, "image", GlpipeError)
        except GlpipeError:
            old = None  # not an image we can read: replace it
        new = np.asarray(rgba, dtype=np.uint8)
        if new.ndim == 3 and new.shape[2] == 3:
            new = np.concatenate([new, np.full(new.shape[:2] + (1,), 255, np.uint8)], axis=2)
        if old is not None and old.shape == new.shape and np.array_equal(old, new):
            return False
    write_png(path, rgba)
    return True


def write_npy(path, array: np.ndarray, outputs: Outputs | None = None) -> None:
    """An array to a .npy file, via a temporary file and a rename (at ``outputs``' commit)."""
    if outputs is not None:
        outputs.write(path, lambda handle: np.save(handle, array))
    else:
        atomic_write(path, lambda handle: np.save(handle, array))
