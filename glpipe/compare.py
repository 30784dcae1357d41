"""Where two renders agree: metrics, error masks, FLIP, side-by-side composites.

``compare(a, b)`` takes two :class:`glpipe.Frame` objects (or two (H, W, 3|4) uint8 images) and
returns a :class:`Comparison`: the metrics of DESIGN.md, the verdict against a
:class:`glpipe.tolerances.Tolerance`, the per-pixel pictures, and ``composite()`` for one PNG
with every panel captioned. ``a`` is the reference (the CPU), ``b`` the image under test.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .errors import GlpipeError
from .tolerances import DEFAULT, Tolerance

if TYPE_CHECKING:
    from .frame import Frame

# FLIP's default viewing condition: 67 pixels per degree (a 0.7 m distance to a 4K 32" monitor)
FLIP_PPD = 67.0


@dataclass
class Comparison:
    """Metrics, verdict and pictures of one comparison. Colour metrics are in 8-bit steps.

    images: "a", "b" (H, W, 4) uint8; at the k pixels that differ, "differs" (k,) flat pixel
    indices, "raw" (k, 4) uint8 |a - b|, "error" (k,) the compared error, "over" (k,) bool beyond
    tolerance; "flip" (H, W) float32 FLIP error; with depth, "depth_diff" (H, W) float32 and
    "only_one" (H, W) bool covered in one image only (else None).
    """

    max_abs: int
    mean_abs: float
    rmse: float
    psnr: float | None              # None when the images are identical (infinite PSNR)
    pixels_over_tol: int
    allowed_pixels: int
    coverage_mismatch: int | None   # None without depth (plain images)
    depth_max_abs: float | None
    flip_mean: float
    passed: bool
    failures: list[str]
    tolerance: Tolerance
    size: tuple[int, int]
    images: dict = field(repr=False, default_factory=dict)
    labels: tuple[str, str] = ("A", "B")
    spec: object = None             # a glpipe.spec.Verdict in spec mode: it decides ``passed``

    METRIC_KEYS = ("max_abs", "mean_abs", "rmse", "psnr", "pixels_over_tol", "allowed_pixels", "coverage_mismatch",
                   "depth_max_abs", "flip_mean", "passed")

    def metrics(self) -> dict:
        """The JSON-ready metrics (DESIGN.md's names) plus the reasons of a failure."""
        out = {k: getattr(self, k) for k in self.METRIC_KEYS}
        out.update(failures=list(self.failures), size=list(self.size), tolerance=self.tolerance.__dict__.copy())
        out["mode"] = "spec" if self.spec is not None else "tolerance"
        if self.spec is not None:
            out["spec"] = self.spec.metrics()
        return out

    def composite(self, title: str | None = None) -> np.ndarray:
        """(H', W', 3) uint8: the panels side by side, each with a caption, and a title bar."""
        from .report import composite_image

        return composite_image(self, title)

    def _repr_html_(self) -> str:
        """A notebook shows a Comparison as its verdict, its metrics and the composite."""
        import base64
        import html

        from .frame import encode_png

        verdict = "passed" if self.passed else "failed: " + "; ".join(self.failures)
        values = self.metrics()
        cells = "".join(f"<tr><th style='text-align:left'>{k}</th><td>{html.escape(_shown(values[k]))}</td></tr>"
                        for k in self.METRIC_KEYS if k != "passed")
        picture = base64.b64encode(encode_png(self.composite())).decode("ascii")
        return (f"<div><p><b>{html.escape(' vs '.join(self.labels))}</b>: {html.escape(verdict)}</p>"
                f"<table>{cells}</table><img src='data:image/png;base64,{picture}' alt='composite'></div>")


def _shown(value) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _rgba(image) -> np.ndarray:
    color = image.color if hasattr(image, "color") else np.asarray(image)
    if color.ndim != 3 or color.shape[2] not in (3, 4) or color.dtype != np.uint8:
        raise GlpipeError(f"expected an (H, W, 3|4) uint8 image, got {color.dtype} {color.shape}")
    if color.shape[2] == 3:
        color = np.concatenate([color, np.full(color.shape[:2] + (1,), 255, np.uint8)], axis=2)
    return color


def channel_error(a: np.ndarray, b: np.ndarray, radius: int = 0) -> np.ndarray:
    """(H, W) int: the largest channel difference per pixel, after a position-deviation search.

    With radius r > 0 a pixel of ``a`` is matched against the best pixel of ``b`` within r
    (and the other way round); the error is the worse of the two directions, so a shifted edge
    passes and a missing pixel does not.
    """
    a = a.astype(np.int16)
    b = b.astype(np.int16)
    if radius == 0:
        return np.abs(a - b).max(axis=2)

    def best_match(src, other):
        height, width = src.shape[:2]
        padded = np.pad(other, ((radius, radius), (radius, radius), (0, 0)), mode="edge")
        best = np.full((height, width), np.iinfo(np.int16).max, dtype=np.int16)
        for dy in range(2 * radius + 1):
            for dx in range(2 * radius + 1):
                shifted = padded[dy:dy + height, dx:dx + width]
                np.minimum(best, np.abs(src - shifted).max(axis=2), out=best)
        return best

    return np.maximum(best_match(a, b), best_match(b, a))


def deviation_at(a: np.ndarray, b: np.ndarray, ys: np.ndarray, xs: np.ndarray, radius: int) -> np.ndarray:
    """(k,) int: ``channel_error`` with a position-deviation radius, only at pixels (ys, xs).

    Where a and b are equal the error is 0 (the pixel matches itself), so only the differing
    pixels need the search; the image border repeats its edge pixels, as channel_error pads.
    """
    height, width = a.shape[:2]
    a = a.astype(np.int16)
    b = b.astype(np.int16)
    worst = np.zeros(len(ys), dtype=np.int16)
    for src, other in ((a, b), (b, a)):
        best = np.full(len(ys), np.iinfo(np.int16).max, dtype=np.int16)
        here = src[ys, xs]
        for dy in range(-radius, radius + 1):
            for dx in range(-radius, radius + 1):
                there = other[np.clip(ys + dy, 0, height - 1), np.clip(xs + dx, 0, width - 1)]
                np.minimum(best, np.abs(here - there).max(axis=1), out=best)
        np.maximum(worst, best, out=worst)
    return worst


def flip_support(ppd: float = FLIP_PPD) -> int:
    """Pixels from a difference within which FLIP's error can be non-zero.

    FLIP's widest filter (the colour pipeline's contrast sensitivity filter) has the radius
    ceil(3 sqrt(0.04 / (2 pi^2)) ppd): 10 pixels at 67 ppd. Measured: a one-pixel change moves
    the error exactly that far, and a window with that margin gives the exact error (tests).
    """
    return int(math.ceil(3.0 * math.sqrt(0.04 / (2.0 * math.pi ** 2)) * ppd))


def connected_cells(occupied: np.ndarray) -> np.ndarray:
    """(h, w) int labels 1..n of the 8-connected groups of True cells, 0 elsewhere.

    Each cell takes the smallest label among itself and its occupied neighbours until nothing
    changes. The grids here are small (a cell per 21 x 21 pixels), so this is a few numpy
    passes, where importing scipy.ndimage would cost 160 ms of every command's start.
    """
    h, w = occupied.shape
    big = h * w + 1
    labels = np.where(occupied, np.arange(1, big, dtype=np.int64).reshape(h, w), big)
    while True:
        padded = np.pad(labels, 1, constant_values=big)
        lowest = labels.copy()
        for dy in range(3):
            for dx in range(3):
                np.minimum(lowest, padded[dy:dy + h, dx:dx + w], out=lowest)
        lowest = np.where(occupied, lowest, big)
        if np.array_equal(lowest, labels):
            break
        labels = lowest
    # renumber the surviving labels 1..n (np.unique would import numpy.ma: 8 ms of a cold start)
    renumber = np.cumsum(np.bincount(labels[occupied], minlength=big) > 0)
    return np.where(occupied, renumber[np.minimum(labels, big - 1)], 0)


def flip_regions(ys: np.ndarray, xs: np.ndarray, shape, support: int) -> list[tuple[int, int, int, int]]:
    """(y0, y1, x0, x1) boxes, together holding every pixel within ``support`` of a point.

    Points are binned into cells one reach (2 support + 1) wide; occupied cells touching each
    other (8-neighbours) form a group, and a group's box is its points' box grown by the support.
    Points of different groups are more than a reach apart, so their FLIP windows never need
    each other; a group may hold points a little farther apart, which costs time, not accuracy.
    """
    height, width = shape
    cell = 2 * support + 1
    occupied = np.zeros((height // cell + 1, width // cell + 1), dtype=bool)
    cy, cx = ys // cell, xs // cell
    occupied[cy, cx] = True
    labels = connected_cells(occupied)
    group = labels[cy, cx]
    boxes = []
    for g in range(1, int(labels.max()) + 1):
        y, x = ys[group == g], xs[group == g]
        boxes.append((max(int(y.min()) - support, 0), min(int(y.max()) + support + 1, height),
                      max(int(x.min()) - support, 0), min(int(x.max()) + support + 1, width)))
    return boxes


def flip_error(a_rgb: np.ndarray, b_rgb: np.ndarray, ppd: float = FLIP_PPD, differs: np.ndarray | None = None):
    """(mean FLIP, (H, W) float32 error map) of two (H, W, 3) uint8 sRGB images, NVIDIA's FLIP.

    FLIP's error is zero farther than ``flip_support`` from every differing pixel (both images
    are identical there), so only windows around groups of differing pixels are evaluated:
    each group's error region (``flip_regions``), plus the support again for the filters'
    inputs. ``differs``: (H, W) bool of the pixels that differ, when the caller has it.
    Cost: about 0.8 us per window pixel on two cores, so 1.3 ms for an isolated pixel's 41 x 41.
    """
    height, width = a_rgb.shape[:2]
    error = np.zeros((height, width), dtype=np.float32)
    if differs is None:
        differs = (a_rgb != b_rgb).any(axis=2)
    ys, xs = np.nonzero(differs)
    if not len(ys):
        return 0.0, error
    import flip_evaluator

    support = flip_support(ppd)
    regions = flip_regions(ys, xs, (height, width), support)
    windows = [(max(y0 - support, 0), min(y1 + support, height), max(x0 - support, 0), min(x1 + support, width))
               for y0, y1, x0, x1 in regions]
    if sum((y1 - y0) * (x1 - x0) for y0, y1, x0, x1 in windows) >= height * width:
        regions = windows = [(0, height, 0, width)]
    for (y0, y1, x0, x1), (wy0, wy1, wx0, wx1) in zip(regions, windows):
        a = a_rgb[wy0:wy1, wx0:wx1].astype(np.float32) / np.float32(255.0)
        b = b_rgb[wy0:wy1, wx0:wx1].astype(np.float32) / np.float32(255.0)
        part, _, _ = flip_evaluator.evaluate(a, b, "LDR", applyMagma=False, computeMeanError=False, parameters={"ppd": ppd})
        error[y0:y1, x0:x1] = part[y0 - wy0:y1 - wy0, x0 - wx0:x1 - wx0, 0]
    return float(error.mean()), error


def compare(a: "Frame | np.ndarray", b: "Frame | np.ndarray", tolerance: Tolerance | None = None,
            labels: tuple[str, str] = ("CPU", "GPU"), spec: tuple | None = None) -> Comparison:
    """Compare ``a`` (reference) with ``b``: Frames (colour and depth) or plain uint8 images.

    Renders that are compared agree almost everywhere, so the work is done at the pixels that
    differ (found with one 32-bit comparison per pixel); every metric counts the equal pixels
    as exact zeros. ``spec``: (glpipe.spec.Evidence of ``a``'s render, ``b``'s GL_SUBPIXEL_BITS)
    for the spec mode's verdict, which then decides ``passed`` instead of ``tolerance``.
    """
    tol = tolerance or DEFAULT
    ca, cb = np.ascontiguousarray(_rgba(a)), np.ascontiguousarray(_rgba(b))
    if ca.shape != cb.shape:
        raise GlpipeError(f"cannot compare a {ca.shape[1]}x{ca.shape[0]} image with a {cb.shape[1]}x{cb.shape[0]} one: "
                          "expected the same size")
    height, width = ca.shape[:2]
    n = height * width
    differs = ca.view(np.uint32)[..., 0] != cb.view(np.uint32)[..., 0]
    where = np.flatnonzero(differs)
    ys, xs = np.divmod(where, width)
    pa, pb = ca.reshape(-1, 4)[where], cb.reshape(-1, 4)[where]
    raw = np.maximum(pa, pb) - np.minimum(pa, pb)  # (k, 4) uint8 |a - b| at the differing pixels
    error = deviation_at(ca, cb, ys, xs, tol.radius) if tol.radius else raw.max(axis=1)
    over = error > tol.channel
    pixels_over = int(np.count_nonzero(over))
    counts = np.bincount(raw.ravel(), minlength=256).astype(np.float64)
    counts[0] += 4 * (n - len(where))
    steps = np.arange(256, dtype=np.float64)
    mse = float(counts @ steps ** 2) / (4 * n)
    rmse = math.sqrt(mse)
    psnr = None if mse == 0 else 20 * math.log10(255.0 / rmse)
    flip_mean, flip_map = flip_error(ca[..., :3], cb[..., :3], differs=differs)
    worst = int(error.max()) if len(where) else 0

    coverage_mismatch = depth_max = None
    depth_diff = only_one = None
    if hasattr(a, "depth") and hasattr(b, "depth"):
        cov_a, cov_b = a.depth < 1.0, b.depth < 1.0
        only_one = cov_a != cov_b
        coverage_mismatch = int(np.count_nonzero(only_one))
        both = cov_a & cov_b
        depth_diff = np.where(both, np.abs(a.depth - b.depth), np.float32(0.0))
        depth_max = float(depth_diff.max()) if both.any() else 0.0

    allowed = tol.allowed(n)
    failures = []
    if pixels_over > allowed:
        failures.append(f"{pixels_over} pixels differ by more than {tol.channel} (allowed {allowed})")
    if worst > tol.max_abs:
        failures.append(f"a pixel differs by {worst} (at most {tol.max_abs} allowed)")
    if coverage_mismatch is not None and coverage_mismatch > tol.coverage:
        failures.append(f"{coverage_mismatch} pixels covered in one image only (allowed {tol.coverage})")
    if depth_max is not None and depth_max > tol.depth:
        failures.append(f"depth differs by {depth_max:.3g} (at most {tol.depth:g} allowed)")
    if tol.flip_mean is not None and flip_mean > tol.flip_mean:
        failures.append(f"mean FLIP {flip_mean:.4g} (at most {tol.flip_mean:g} allowed)")

    verdict = None
    if spec is not None:
        from .spec import verdict as spec_verdict

        verdict = spec_verdict(a, b, *spec)
        failures = verdict.failures()
    images = {"a": ca, "b": cb, "differs": where, "raw": raw, "error": error, "over": over, "flip": flip_map,
              "depth_diff": depth_diff, "only_one": only_one, "spec_stage": None if verdict is None else verdict.stage}
    return Comparison(
        max_abs=int(raw.max()) if len(where) else 0, mean_abs=float(counts @ steps) / (4 * n), rmse=rmse, psnr=psnr,
        pixels_over_tol=pixels_over, allowed_pixels=allowed, coverage_mismatch=coverage_mismatch,
        depth_max_abs=depth_max, flip_mean=flip_mean, passed=not failures, failures=failures, tolerance=tol,
        size=(width, height), images=images, labels=tuple(labels), spec=verdict)


def load_image(path) -> np.ndarray:
    """(H, W, 4) uint8 RGBA from an image file; a clear GlpipeError when it is not one."""
    from .textures import read_image

    return read_image(path, "image", GlpipeError)
