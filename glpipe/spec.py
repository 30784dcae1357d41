"""What the OpenGL spec permits, pixel by pixel: the verdict of ``compare --mode spec``.

The reference (the CPU) renders one of the answers the spec allows; an implementation may give
another wherever the spec leaves latitude. The reference records, while it renders, what each
pixel came from (:class:`Evidence`); ``verdict`` then accepts a differing pixel of the image
under test exactly when one of these permits it, as the Khronos CTS verifiers do:

- coverage (14.6.1): a pixel whose centre lies within the band of sub-pixel precision of a
  surface edge may be covered or not; it must then show a candidate surface: the colour and
  depth of the reference at the pixel or at one of its eight neighbours (the surface across the
  edge, or what lies behind). The band is sqrt(2) (2^-b + 2^-8), b the implementation's
  GL_SUBPIXEL_BITS and 8 the reference's.
- depth (13.8, 14.6.3): the buffer's two least significant bits plus the depth slope times the
  sample position error of the snapped vertices.
- colour: every 8-bit conversion may round to either neighbour (2.3.5), once per write and once
  per blended layer (17.3.6); attributes are evaluated at snapped vertices, so a value may move by
  its slope across the image times the snapping error.
- textures (8.14): any level of detail in the interval the spec allows for rho (between the
  larger derivative and their sum): the reference shades the pixel again at both ends of the
  interval and at every whole level between, and the answer must lie in that envelope, widened
  by the filter weight precision (FILTER_STEPS).
- lines (14.5.1): the diamond-exit rule, with the latitude the spec gives other algorithms: a
  fragment may lie one unit in x or y from the rule's (so a drawn pixel's diamond is within one
  unit and the precision of the segment), and a fragment the rule makes that is left out has
  a neighbour drawn instead; the ends go either way.
- implicit curves: a pixel next to the reference's curve pixel may carry the curve (the sign
  change between pixel centres is decided in each implementation's float arithmetic).
- the alpha test (a mask material's discard): where a fragment's alpha, over the level-of-detail
  interval and widened by the filter weight precision, reaches the cutoff, it may be kept or
  discarded; the pixel then shows that fragment, or a neighbour's surface (what lies behind the
  cut-out), its depth that neighbour's or extrapolated from it and the pixel beyond.

Failing pixels are counted by the bound they break.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# what each pixel of the reference came from
BACKGROUND, MESH, SKY, LINE, POLYGON, CURVE = range(6)
STAGES = ("coverage", "depth", "color", "texture", "line", "curve")
FILTER_STEPS = 2          # filter weight precision of an RGBA8 linear lookup, in 8-bit steps
DEPTH_STEPS = 4           # least significant bits of the 24-bit depth buffer a depth may be off by
REFERENCE_SUBPIXEL_BITS = 8
TILE = 8                  # pixels per side of the tiles that edges are binned into
VARYING_PRECISION = 2.0 ** -17  # relative: a few float32 roundings of an interpolated varying
CONTENDED_PIXELS = 4096   # failing pixels searched for a tied fragment (beyond: a bug is caught anyway)


@dataclass
class Evidence:
    """What the reference knows of each pixel of its picture (GL row order, flattened).

    kind    : (H * W,) uint8     BACKGROUND, MESH, SKY, LINE, POLYGON or CURVE
    layers  : (H * W,) int16     blended writes at the pixel
    textured: (H * W,) bool      its colour came from a mipmapped texture lookup
    edges   : list of (k, 2, 2)  surface edges in window coordinates (triangles, polygons)
    lines   : list of ((k, 2, 2), (4,) uint8)  line segments drawn by GL's line rule, and their colour
    lookups : (H * W,) bool      its colour came from a texture lookup of any kind (2D, 3D, cube)
    behind  : (H * W, 4) uint8   at pixels of 2D shapes: the colour before the shape was drawn
    nudged  : pixels (k,), amount -> ((k, 4), (k, 4)) int64: the colour range of the winning fragment
              shaded with its smooth varyings moved by their interpolation precision either way
    nudged_blend: the same where fragments were blended (every layer nudged, blended in order)
    sky_corners: pixels (k,) -> ((k, 4), (k, 4)) int64: the sky's colour range where its lookup's
              corner texel (three faces meeting) is the implementation's choice (None: no sky)
    mirror_corners: pixels (k,) -> the same range of a reflecting fragment, its lookup's corner free
    undefined: (H * W,) bool     the fragment shader's result there is not a number (normalize of a
              zero vector, ...): GLSL leaves it undefined, so any colour is permitted
    contenders: pixels, depth, reach, colour, test depth, slack -> (k,) bool: a fragment of any
              opaque triangle at the pixel within reach of both depths matches the colour
    depth_error: pixels (k,) -> (k,) float64: how far two implementations' window z of the
              pixel's surface may differ by the float32 rounding of its vertices' transform
    depth_slope: pixels (k,) -> (k,) float64: |dz/dx| + |dz/dy| of the plane of the triangle the
              pixel shows (0 where none): a sliver seen edge-on has no neighbour on it to measure
    curve_color: (H * W, 4) int16  the colour an implicit curve drew at the pixel, kept when a later
              shape covers it (-1: no curve there): where a curve sits a pixel over, a test may
              show it beside where the reference does, even under a line it leaves out
    earlier_curves: list of ((q,) pixels, (q, 4) int16): an earlier curve's colour where a later curve
              drew over it (curve_color keeps the last)
    curve_behind: (H * W, 4) int16  the colour before that curve drew there (-1: none): where the curve
              may be left out, under a line left out too
    below_shapes: (H * W, 4) int16  the colour before the first 2D shape drew there (-1: none): where
              lines cross, each may be left out
    clipped_curve: (H * W, 4) int16  an implicit curve's colour at its pixels the [clip] window cut
              away (-1: none): the curve a pixel over may show just inside the window
    in_window: (H * W,) bool or None  the pixels inside that window
    alpha_band: (H * W,) bool    an alpha-tested fragment there may be kept or discarded
    alpha_color, alpha_depth: (H * W, 4) uint8, (H * W,) float64  that fragment's colour and depth, kept
    reshade : pixels (k,), lod(texture, dx, dy) -> (k, 4) uint8: the winning fragment shaded
              again with another level of detail
    surfaces: pixels (q,), edges (q,) indices into the concatenated ``edges`` -> ((q, 4) uint8,
              (q,) depth, (q,) bool valid): the fragment of the triangle each edge belongs to,
              shaded at the pixel even where the reference did not cover it
    """

    size: tuple
    kind: np.ndarray = None
    layers: np.ndarray = None
    textured: np.ndarray = None
    edges: list = field(default_factory=list)
    lines: list = field(default_factory=list)
    reshade: object = None
    surfaces: object = None
    lookups: np.ndarray = None
    behind: np.ndarray = None
    curve_color: np.ndarray = None
    earlier_curves: list = field(default_factory=list)
    curve_behind: np.ndarray = None
    below_shapes: np.ndarray = None
    clipped_curve: np.ndarray = None
    in_window: np.ndarray = None
    depth_error: object = None
    depth_slope: object = None
    contenders: object = None
    undefined: np.ndarray = None
    nudged: object = None
    nudged_blend: object = None
    sky_corners: object = None
    mirror_corners: object = None
    alpha_band: np.ndarray = None
    alpha_color: np.ndarray = None
    alpha_depth: np.ndarray = None

    def __post_init__(self):
        n = self.size[0] * self.size[1]
        if self.alpha_band is None:
            self.alpha_band = np.zeros(n, bool)
            self.alpha_color = np.zeros((n, 4), np.uint8)
            self.alpha_depth = np.ones(n)
        if self.kind is None:
            self.kind = np.zeros(n, np.uint8)
            self.layers = np.zeros(n, np.int16)
            self.textured = np.zeros(n, bool)
            self.lookups = np.zeros(n, bool)
            self.behind = np.zeros((n, 4), np.uint8)
            self.curve_color = np.full((n, 4), -1, np.int16)
            self.curve_behind = np.full((n, 4), -1, np.int16)
            self.below_shapes = np.full((n, 4), -1, np.int16)
            self.clipped_curve = np.full((n, 4), -1, np.int16)
            self.undefined = np.zeros(n, bool)


@dataclass
class Verdict:
    """failing: stage -> failing pixels; band: differing pixels the edge band explains;
    stage: (H, W) uint8, 0 where a pixel passes, else 1 + the index in STAGES it fails;
    inputs: offscreen target name -> the Verdict of that target (a dynamic cube map's face), which
    the picture was judged as sampling."""

    failing: dict
    band: int
    subpixel_bits: int
    stage: np.ndarray
    inputs: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return not any(self.failing.values()) and all(v.passed for v in self.inputs.values())

    def failures(self) -> list[str]:
        own = [f"{n} pixels beyond the spec's {name} bound" for name, n in self.failing.items() if n]
        return own + [f"{target}: {text}" for target, v in self.inputs.items() for text in v.failures()]

    def metrics(self) -> dict:
        out = {"failing": dict(self.failing), "band_pixels": self.band, "subpixel_bits": self.subpixel_bits}
        if self.inputs:
            out["inputs"] = {target: v.metrics() for target, v in self.inputs.items()}
        return out


def transform_depth_error(mvp: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """(n,) float64: how far two implementations' window z of each vertex may differ.

    gl_Position = mvp * (p, 1) in float32, then z_w = (z_c / w_c) / 2 + 1 / 2. GLSL rounds +, -
    and * correctly and divides within 2.5 ULP; a four-term dot product is then off by at most
    g = 4 * 2^-24 / (1 - 4 * 2^-24) of the sum of its terms' magnitudes, whatever the order of its
    additions or fused multiply-adds. So z_c and w_c each move by g times their terms' magnitudes,
    the division adds 2.5 ULP and the viewport one rounding. Each implementation rounds on its own:
    the difference is twice the bound. Where the terms cancel (a far depth range, an eye far from
    the origin) this is many units of the depth buffer.
    """
    eps = 2.0 ** -24
    g = 4 * eps / (1 - 4 * eps)
    matrix = np.asarray(mvp, np.float64)
    v = np.concatenate([np.asarray(positions, np.float64), np.ones((len(positions), 1))], axis=1)
    z, w = v @ matrix[2], v @ matrix[3]
    terms_z, terms_w = np.abs(v) @ np.abs(matrix[2]), np.abs(v) @ np.abs(matrix[3])
    with np.errstate(divide="ignore", invalid="ignore"):
        ndc = np.abs(z / w)
        error_ndc = (g * terms_z + ndc * g * terms_w) / np.abs(w) + 2.5 * eps * np.maximum(ndc, 1.0)
    return np.nan_to_num(2.0 * (0.5 * error_ndc + eps), nan=np.inf)


def band_width(subpixel_bits: int) -> float:
    """Pixels either side of an edge where coverage may go either way."""
    return math.sqrt(2.0) * (2.0 ** -subpixel_bits + 2.0 ** -REFERENCE_SUBPIXEL_BITS) + 1e-4


def segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray, norm: str = "l2") -> np.ndarray:
    """(k,) distance from (k, 2) points to (k, 2)-(k, 2) segments (``norm`` "l2" or "l1")."""
    if norm == "l1":
        return _l1_to_segment(points, a, b)
    d = b - a
    length2 = np.einsum("ij,ij->i", d, d)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.clip(np.einsum("ij,ij->i", points - a, d) / length2, 0.0, 1.0)
    t = np.where(length2 > 0, t, 0.0)
    offset = points - (a + t[:, None] * d)
    return np.sqrt(np.einsum("ij,ij->i", offset, offset))


def _l1_to_segment(points, a, b):
    """The L1 distance from points to segments: the smallest diamond around the point that the
    segment touches (a convex function along the segment: its minimum is at an end or where the
    segment crosses the point's row or column)."""
    d = b - a
    candidates = [np.zeros(len(points)), np.ones(len(points))]
    with np.errstate(invalid="ignore", divide="ignore"):
        for axis in (0, 1):
            t = (points[:, axis] - a[:, axis]) / d[:, axis]
            candidates.append(np.where(np.isfinite(t), np.clip(t, 0, 1), 0.0))
    best = np.full(len(points), np.inf)
    for t in candidates:
        q = a + t[:, None] * d
        best = np.minimum(best, np.abs(points - q).sum(axis=1))
    return best


def nearest_segment(pixels: np.ndarray, width: int, segments: list, reach: float, norm: str = "l2",
                    pairs: bool = False):
    """(k,) float64: the distance from each pixel's centre to the nearest segment (inf beyond
    ``reach``). Segments are binned into TILE-pixel tiles (only tiles holding a pixel asked about).
    ``pairs``: instead, (pixel positions (q,), segment indices (q,), distances (q,)) of every
    pixel and segment within ``reach`` of each other."""
    out = np.full(len(pixels), np.inf)
    none = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    if not len(pixels) or not segments:
        return none if pairs else out
    seg = np.concatenate([s.reshape(-1, 2, 2) for s in segments]).astype(np.float64)
    finite = np.flatnonzero(np.isfinite(seg).all(axis=(1, 2)))
    seg = seg[finite]
    if not len(seg):
        return none if pairs else out
    ys, xs = np.divmod(pixels, width)
    centres = np.stack([xs + 0.5, ys + 0.5], axis=1)
    tiles_x = int(max(xs.max(), 0)) // TILE + 1
    pixel_tile = (ys // TILE) * tiles_x + xs // TILE
    wanted = np.zeros((int(ys.max()) // TILE + 1) * tiles_x, bool)
    wanted[pixel_tile] = True
    lo = np.floor((seg.min(axis=1) - reach) / TILE).astype(np.int64)
    hi = np.floor((seg.max(axis=1) + reach) / TILE).astype(np.int64)
    tiles_y = len(wanted) // tiles_x
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, [tiles_x - 1, tiles_y - 1])
    keep = (hi >= lo).all(axis=1)
    # only segments whose box meets a tile holding an asked pixel: a summed-area table of the
    # wanted tiles answers that for every box at once, before any box is expanded into tiles
    area = np.zeros((tiles_y + 1, tiles_x + 1), np.int64)
    area[1:, 1:] = wanted.reshape(tiles_y, tiles_x).cumsum(axis=0).cumsum(axis=1)
    lx, ly = np.where(keep, lo[:, 0], 0), np.where(keep, lo[:, 1], 0)
    hx, hy = np.where(keep, hi[:, 0], 0), np.where(keep, hi[:, 1], 0)
    keep &= (area[hy + 1, hx + 1] - area[ly, hx + 1] - area[hy + 1, lx] + area[ly, lx]) > 0
    seg, lo, hi, finite = seg[keep], lo[keep], hi[keep], finite[keep]
    span = hi - lo + 1
    count = span[:, 0] * span[:, 1]
    owner = np.repeat(np.arange(len(seg)), count)
    local = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    tx = lo[owner, 0] + local % span[owner, 0]
    ty = lo[owner, 1] + local // span[owner, 0]
    tile = ty * tiles_x + tx
    hit = wanted[tile]
    owner, tile = owner[hit], tile[hit]
    order = np.argsort(tile, kind="stable")
    owner, tile = owner[order], tile[order]
    starts = np.searchsorted(tile, pixel_tile, "left")
    ends = np.searchsorted(tile, pixel_tile, "right")
    counts = ends - starts
    if not counts.sum():
        return none if pairs else out
    which = np.repeat(np.arange(len(pixels)), counts)
    index = owner[np.repeat(starts, counts) + (np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts))]
    distance = segment_distance(centres[which], seg[index, 0], seg[index, 1], norm)
    if pairs:
        near = distance <= reach
        return which[near], finite[index[near]], distance[near]
    np.minimum.at(out, which, distance)
    out[out > reach] = np.inf
    return out


def _neighbourhood(image: np.ndarray, ys: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """(k, 9, c) values of the 3x3 neighbourhood of each pixel, edges clamped."""
    h, w = image.shape[:2]
    out = []
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            out.append(image[np.clip(ys + dy, 0, h - 1), np.clip(xs + dx, 0, w - 1)])
    return np.stack(out, axis=1)


def _between(colour: np.ndarray, low: np.ndarray, high: np.ndarray, slack: np.ndarray) -> np.ndarray:
    """(k,) bool: every channel of (k, 4) ``colour`` within [low - slack, high + slack]."""
    widen = slack[:, None]
    return ((colour >= low - widen) & (colour <= high + widen)).all(axis=1)


def _shows(layer: np.ndarray, colour: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """(k,) bool: (k, 4) ``colour`` within ``steps`` of the (k, 4) ``layer`` colour (-1: none)."""
    layer = layer.astype(np.int64)
    return (layer >= 0).all(axis=1) & (np.abs(layer - colour).max(axis=1) <= steps)


def _shows_beside(layer: np.ndarray, h: int, w: int, ys, xs, colour: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """(k,) bool: ``colour`` within ``steps`` of the (H * W, 4) ``layer`` at a pixel of the 3x3
    neighbourhood (-1: none there)."""
    near = _neighbourhood(layer.reshape(h, w, 4), ys, xs).astype(np.int64)
    return ((near >= 0).all(axis=2) & (np.abs(near - colour[:, None, :]).max(axis=2) <= steps[:, None])).any(axis=1)


def _slope(image: np.ndarray, ys: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """(k, c) |d/dx| + |d/dy| of an image at pixels, one-sided (the smaller difference to either
    neighbour), so a step next to a pixel does not count as its slope."""
    h, w = image.shape[:2]
    v = image.astype(np.float64)
    here = v[ys, xs]

    def side(dy, dx):
        return np.abs(v[np.clip(ys + dy, 0, h - 1), np.clip(xs + dx, 0, w - 1)] - here)

    # fmin: a missing neighbour (NaN, e.g. background beside a silhouette) leaves the other side
    return np.fmin(side(0, -1), side(0, 1)) + np.fmin(side(-1, 0), side(1, 0))


def verdict(reference, test, evidence: Evidence, subpixel_bits: int, inputs: dict | None = None) -> Verdict:
    """Accept each pixel where ``test`` differs from ``reference`` (Frames, top row first) only
    when a latitude of the spec explains it. ``inputs``: the Verdicts of the offscreen targets
    the reference sampled as ``test`` drew them (glpipe.validate.spec_reference)."""
    a_color, b_color = reference.color[::-1], test.color[::-1]  # GL rows, as the evidence
    a_depth, b_depth = reference.depth[::-1], test.depth[::-1]
    h, w = a_color.shape[:2]
    # depth alone within the buffer's four least significant bits is always within the depth
    # bound: only other pixels are examined
    differs = (a_color.view(np.uint32)[..., 0] != b_color.view(np.uint32)[..., 0]) | (
        np.abs(a_depth.astype(np.float64) - b_depth) > DEPTH_STEPS * 2.0 ** -24)
    pixels = np.flatnonzero(differs)
    stage = np.zeros(h * w, np.uint8)
    failing = dict.fromkeys(STAGES, 0)
    if not len(pixels):
        return Verdict(failing, 0, subpixel_bits, stage.reshape(h, w)[::-1], dict(inputs or {}))
    ys, xs = np.divmod(pixels, w)
    delta = 2.0 ** -subpixel_bits + 2.0 ** -REFERENCE_SUBPIXEL_BITS  # sample position error, pixels
    kind = evidence.kind[pixels]
    a = a_color[ys, xs].astype(np.int64)
    b = b_color[ys, xs].astype(np.int64)
    za, zb = a_depth[ys, xs].astype(np.float64), b_depth[ys, xs].astype(np.float64)
    cov_a, cov_b = za < 1.0, zb < 1.0
    # colour: each write and each blended layer may round either way; a value may move by its
    # slope times the sample position error
    steps = 1 + evidence.layers[pixels].astype(np.int64) + np.ceil(_slope(a_color, ys, xs).max(axis=1) * delta).astype(np.int64)
    lookups = (kind == SKY) | (evidence.lookups[pixels] & (kind == MESH))
    slack = steps + np.where(lookups, FILTER_STEPS, 0)
    around = _neighbourhood(a_color, ys, xs).astype(np.int64)
    candidate = np.abs(around - b[:, None, :]).max(axis=2).min(axis=1)  # nearest colour around
    in_range = ((b >= around.min(axis=1) - slack[:, None]) & (b <= around.max(axis=1) + slack[:, None])).all(axis=1)
    # depth: two bits of the 24-bit buffer, plus the slope times the sample position error
    depth_slope = np.nan_to_num(_slope(np.where(a_depth < 1.0, a_depth, np.nan)[..., None], ys, xs)[:, 0], nan=0.0)
    if evidence.depth_slope is not None:
        depth_slope = np.maximum(depth_slope, evidence.depth_slope(pixels))
    depth_bound = DEPTH_STEPS * 2.0 ** -24 + depth_slope * delta
    if evidence.depth_error is not None:
        depth_bound = depth_bound + evidence.depth_error(pixels)
    around_depth = _neighbourhood(a_depth[..., None], ys, xs)[..., 0].astype(np.float64)
    depth_candidate = np.abs(around_depth - zb[:, None]).min(axis=1) <= depth_bound + DEPTH_STEPS * 2.0 ** -24
    ok = np.zeros(len(pixels), bool)
    blame = {}  # stage -> the pixels whose failure it would explain, in the order of STAGES

    def fail(where, name):
        blame[name] = blame.get(name, np.zeros(len(pixels), bool)) | where

    # what a left-out line pixel may show besides the reference's colours: the implicit curve a
    # pixel over (its colour drawn within a pixel of here, even if a later shape covers it), what
    # lay behind that curve, or what lay below every shape (where lines cross, each left out)
    curve_shifted = _shows_beside(evidence.curve_color, h, w, ys, xs, b, steps)
    curves_cross = np.zeros(len(pixels), bool)  # a curve drew here over an earlier one
    for covered, colours in evidence.earlier_curves:
        layer = np.full_like(evidence.curve_color, -1)
        layer[covered] = colours
        curve_shifted |= _shows_beside(layer, h, w, ys, xs, b, steps)
        curves_cross |= np.isin(pixels, covered)
    under_shapes = _shows(evidence.curve_behind[pixels], b, steps) | _shows(evidence.below_shapes[pixels], b, steps)
    behind = np.abs(evidence.behind[pixels].astype(np.int64) - b).max(axis=1)  # from what the last shape drew over
    # 2D lines (see above): a drawn pixel within one unit of a diamond the segment passes through,
    # a left-out one with a line pixel of the test beside it (or not one the rule makes), showing
    # what the reference had there before the line or around it
    line_pixels = np.zeros(len(pixels), bool)
    near_line = np.zeros(len(pixels), bool)  # within reach of a line that may leave the pixel out
    for segments, color in evidence.lines:
        reach = nearest_segment(pixels, w, [segments], 2.0 + delta, "l1")
        ends = nearest_segment(pixels, w, [np.stack([segments[:, 0], segments[:, 0]], axis=1),
                                           np.stack([segments[:, 1], segments[:, 1]], axis=1)], 0.5 + delta, "l1")
        mine = reach <= 2.0 + delta
        near_line |= mine
        b_line, a_line = (b == color).all(axis=1), (a == color).all(axis=1)
        drawn, left_out = mine & b_line & ~a_line, mine & a_line & ~b_line
        beside = (_neighbourhood(b_color, ys, xs).astype(np.int64) == color).all(axis=2).any(axis=1)
        beside |= (xs == 0) | (xs == w - 1) | (ys == 0) | (ys == h - 1)  # its neighbour may be off the image
        # (what lay behind may be undefined: a surface whose shader gave NaN, any colour)
        fine = (drawn & (reach <= 1.5 + delta)) | (left_out & (beside | (reach >= 0.5 - delta) | (ends <= 0.5 + delta))
                                                    & ((candidate <= steps) | (behind <= steps) | curve_shifted | under_shapes
                                                       | evidence.undefined[pixels]))
        # the test's line pixel where the reference shows another shape: drawn over it, or not
        fine |= mine & b_line & (reach <= 1.5 + delta)
        ok |= fine
        fail(drawn | left_out, "line")
        line_pixels |= drawn | left_out

    # implicit curves: the curve may sit one pixel over
    curve = (kind == CURVE) | (_neighbourhood(evidence.kind.reshape(h, w), ys, xs) == CURVE).any(axis=1)
    ok |= curve & ((candidate <= steps) | ((kind == CURVE) & (behind <= steps)))  # or left out, showing what lies behind
    # left out over a line or a curve that may leave the pixel out too: what lay below both
    ok |= (kind == CURVE) & (near_line | curves_cross) & _shows(evidence.below_shapes[pixels], b, steps)
    # or another curve a pixel over (each curve may sit a pixel over), also one a later curve covers
    ok |= (kind == CURVE) & curve_shifted
    # the curve a pixel over, beside where the reference drew it under a later shape: no shape
    # covers this pixel in the reference, so the test's curve pixel here stays in sight
    beside_covered = ~line_pixels & np.isin(kind, (BACKGROUND, MESH, SKY)) & curve_shifted
    ok |= beside_covered
    curve |= beside_covered
    # the curve a pixel over, just inside the window, beside a pixel of it the window cut away
    if evidence.in_window is not None:
        ok |= evidence.in_window[pixels] & ~line_pixels & _shows_beside(evidence.clipped_curve, h, w, ys, xs, b, steps)
    fail(curve, "curve")

    # coverage: within the band of an edge either answer, showing a candidate surface: the
    # colour of the reference around the pixel (or between, where attributes are extrapolated
    # past the edge) and a depth there
    width_px = band_width(subpixel_bits)
    near, edge_index, _ = nearest_segment(pixels, w, evidence.edges, width_px, pairs=True)
    band = np.zeros(len(pixels), bool)
    band[near] = True
    band_of_line = band & line_pixels  # a line's pixel a 2D polygon's edge passes by
    band &= ~line_pixels & ~curve
    ok |= band & ((candidate <= slack) | in_range) & (~cov_b | depth_candidate)
    # a 2D polygon's pixel in the band left out shows what was under the polygon, even where all
    # around is inside (the edge of a triangle of its winding-number fan, inside the outline)
    ok |= band & (kind == POLYGON) & (behind <= slack)
    # else the triangle whose edge it is, shaded at the pixel (its attributes extrapolated); under
    # blended layers, a colour between that surface's and the reference's. A line's pixel in the
    # band of a 2D polygon's edge may show the polygon drawn over it (not a surface under it)
    ask = (band | band_of_line) & ~ok
    if ask.any() and evidence.surfaces is not None:
        pick = ask[near]
        q = near[pick]
        colours, depths, valid = evidence.surfaces(pixels[q], edge_index[pick])
        polygon = np.isnan(depths)
        valid &= polygon | ~line_pixels[q]
        colours = colours.astype(np.int64)
        layered = (evidence.layers[pixels[q]] > 0)[:, None]
        low = np.where(layered, np.minimum(colours, a[q]), colours) - slack[q, None]
        high = np.where(layered, np.maximum(colours, a[q]), colours) + slack[q, None]
        depths = np.where(polygon, za[q], depths)  # a polygon writes no depth: the depth under it
        match = valid & ((b[q] >= low) & (b[q] <= high)).all(axis=1) & (
            ~cov_b[q] | (np.abs(depths - zb[q]) <= depth_bound[q] + DEPTH_STEPS * 2.0 ** -24))
        ok[q[match]] = True
    # the alpha test: kept, the pixel shows the alpha-tested fragment; discarded, the surface of
    # a neighbour (what lies behind the cut-out), at the neighbour's depth or that extrapolated
    # by one more pixel
    ask = ~ok & evidence.alpha_band[pixels] & ~line_pixels & ~curve
    if ask.any():
        which = np.flatnonzero(ask)
        yq, xq = ys[which], xs[which]
        bound = depth_bound[which] + DEPTH_STEPS * 2.0 ** -24
        kept = evidence.alpha_color[pixels[which]].astype(np.int64)
        fine = (np.abs(kept - b[which]).max(axis=1) <= slack[which] + FILTER_STEPS) & (
            np.abs(evidence.alpha_depth[pixels[which]] - zb[which]) <= bound)
        for dy, dx in ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)):
            y1, x1 = np.clip(yq + dy, 0, h - 1), np.clip(xq + dx, 0, w - 1)
            y2, x2 = np.clip(yq + 2 * dy, 0, h - 1), np.clip(xq + 2 * dx, 0, w - 1)
            z1, z2 = a_depth[y1, x1].astype(np.float64), a_depth[y2, x2].astype(np.float64)
            depth_fits = (np.abs(z1 - zb[which]) <= bound) | ((z2 < 1.0) & (np.abs(2 * z1 - z2 - zb[which]) <= bound))
            colour_fits = np.abs(a_color[y1, x1].astype(np.int64) - b[which]).max(axis=1) <= slack[which]
            fine |= colour_fits & (~cov_b[which] | ((z1 < 1.0) & depth_fits))
        ok[which[fine]] = True
        fail(ask, "coverage")
    fail((cov_a != cov_b) & ~line_pixels & ~curve, "coverage")

    # the same surface on both: depth, then colour (textures within their level-of-detail envelope)
    inside = (cov_a == cov_b) & ~ok & ~line_pixels & ~curve
    depth_ok = ~cov_a | (np.abs(za - zb) <= depth_bound) | (band & depth_candidate)
    fail(inside & ~depth_ok, "depth")
    inside &= depth_ok
    color_ok = np.abs(a - b).max(axis=1) <= slack
    # a lookup without mipmaps near a texel boundary may take the texel on either side (the
    # coordinate's precision): a colour within the range of the reference's around the pixel
    color_ok |= lookups & ~evidence.textured[pixels] & in_range
    textured = inside & ~color_ok & evidence.textured[pixels] & (kind == MESH) & (evidence.layers[pixels] == 0)
    if textured.any() and evidence.reshade is not None:
        which = np.flatnonzero(textured)
        color_ok[which] = _between(b[which], *texture_envelope(evidence, pixels[which]), slack[which])
        ok[which] = color_ok[which]
        fail(textured, "texture")
    ok |= inside & color_ok
    fail(inside & (kind == POLYGON), "coverage")  # a 2D polygon has no depth: its coverage shows in colour
    fail(inside, "color")

    # a shader result that is not a number is undefined (GLSL 4.60, 4.7.1): any colour, same depth
    ok |= inside & depth_ok & evidence.undefined[pixels]

    # varyings interpolated in float32 (14.6.3): a shader with a step in them (a solid checker at
    # a cell boundary) may take either side where the value lies within the precision of one
    nudge_me = ~ok & (kind == MESH) & (evidence.layers[pixels] == 0) & (cov_a == cov_b) & depth_ok
    if nudge_me.any() and evidence.nudged is not None:
        which = np.flatnonzero(nudge_me)[:CONTENDED_PIXELS]
        ok[which[_between(b[which], *evidence.nudged(pixels[which], VARYING_PRECISION), slack[which])]] = True

    # the same for blended fragments: each layer's varyings nudged, blended over the extremes below
    blend_me = ~ok & ((kind == MESH) | (kind == SKY)) & (evidence.layers[pixels] > 0) & depth_ok
    if blend_me.any() and evidence.nudged_blend is not None:
        which = np.flatnonzero(blend_me)[:CONTENDED_PIXELS]
        ok[which[_between(b[which], *evidence.nudged_blend(pixels[which], VARYING_PRECISION), slack[which])]] = True

    # seamless cube maps leave the corner texel, where three faces meet, to the implementation
    # (8.13): the sky's lookup with it anywhere between the other three taps
    sky_left = ~ok & (kind == SKY)
    if sky_left.any() and evidence.sky_corners is not None:
        which = np.flatnonzero(sky_left)[:CONTENDED_PIXELS]
        ok[which[_between(b[which], *evidence.sky_corners(pixels[which]), slack[which])]] = True

    # the same freedom in a mirror's lookup: the fragment shaded with its corner tap at either end
    mirror_left = ~ok & (kind == MESH) & (evidence.layers[pixels] == 0) & depth_ok & evidence.lookups[pixels]
    if mirror_left.any() and evidence.mirror_corners is not None:
        which = np.flatnonzero(mirror_left)[:CONTENDED_PIXELS]
        ok[which[_between(b[which], *evidence.mirror_corners(pixels[which]), slack[which])]] = True

    # equal depths: where another primitive's fragment lies within the depth bound of the one the
    # reference kept (coplanar faces, the same triangle wound both ways), rounding decides which
    # wins the depth test; the invariance rules (appendix A) cover only the same primitive
    tied = ~ok & (kind == MESH) & (evidence.layers[pixels] == 0) & cov_a & cov_b
    if tied.any() and evidence.contenders is not None:
        which = np.flatnonzero(tied)[:CONTENDED_PIXELS]
        reach = depth_bound[which] + DEPTH_STEPS * 2.0 ** -24
        ok[which[evidence.contenders(pixels[which], za[which], reach, b[which], zb[which], slack[which])]] = True

    # a pixel no rule accepts is blamed on the first stage that could have explained it
    code = np.zeros(len(pixels), np.uint8)
    for k, name in enumerate(("line", "curve", "coverage", "depth", "texture", "color")):
        code[blame.get(name, np.zeros(len(pixels), bool)) & ~ok & (code == 0)] = 1 + STAGES.index(name)
    code[~ok & (code == 0)] = 1 + STAGES.index("color")
    for k, name in enumerate(STAGES):
        failing[name] = int(np.count_nonzero(code == k + 1))
    stage[pixels] = code
    return Verdict(failing, int(np.count_nonzero(band & ok)), subpixel_bits, stage.reshape(h, w)[::-1], dict(inputs or {}))


def lod_bounds(texture, dst_dx: np.ndarray, dst_dy: np.ndarray):
    """((k,), (k,)) float64: the interval of lambda the spec permits (8.14.1) for (k, 2)
    derivatives of (s, t): rho may be any f with max(m_u, m_v) <= f <= m_u + m_v, where m_u is
    max(|du/dx|, |du/dy|) and m_v likewise (u, v in texels of level 0)."""
    w, h = texture.size
    m = np.maximum(np.abs(dst_dx.astype(np.float64)), np.abs(dst_dy.astype(np.float64))) * np.array([w, h], dtype=np.float64)
    with np.errstate(divide="ignore"):
        return np.log2(m.max(axis=1)), np.log2(m.sum(axis=1))


def texture_envelope(evidence: Evidence, pixels: np.ndarray):
    """((k, 4), (k, 4)) int64 per-channel bounds of the pixels' colours over every level of
    detail in the interval the spec permits: its ends and the whole level between (the interval
    is at most one level wide, as m_u + m_v <= 2 max(m_u, m_v))."""
    stack = np.stack([evidence.reshade(pixels, choice) for choice in lod_choices()]).astype(np.int64)
    return stack.min(axis=0), stack.max(axis=0)


def lod_choices() -> list:
    """``lod(texture, dx, dy) -> (k,) float32`` choices of lambda that span the interval the spec
    permits (``lod_bounds``): its two ends and the whole level between."""
    def at(fraction=None, level=None):
        def choose(texture, dx, dy):
            lo, hi = lod_bounds(texture, dx, dy)
            with np.errstate(invalid="ignore"):  # lambda -inf at both ends (no derivative) stays -inf
                if level is not None:
                    return np.clip(np.floor(lo) + level, lo, hi).astype(np.float32)
                return np.where(lo == hi, lo, lo + fraction * (hi - lo)).astype(np.float32)
        return choose

    return [at(0.0), at(1.0), at(level=1)]
