"""What the reference knows of each pixel while it draws the FRAME target, for compare --mode spec.

A :class:`Witness` fills a glpipe.spec.Evidence as the CPU executor runs: which kind of draw each
pixel came from, the edges of every surface, the lines, the texture lookups and blended layers,
and how to shade a pixel's fragment again (with another level of detail, or a triangle's fragment
at a pixel the reference did not cover), so the verdict can ask for the candidates the spec allows.
"""
from __future__ import annotations

import numpy as np

from ..spec import CURVE, FILTER_STEPS, LINE, MESH, POLYGON, lod_choices, transform_depth_error
from . import raster
from .state import depth_to_fixed, fixed_to_depth, float_to_unorm8


# where in [-amount, amount] a nudged fragment is shaded: the ends and between, since a texture
# lookup whose coordinates move by more than a texel (a large uv_scale) is not monotonic in them
NUDGES = np.linspace(-1.0, 1.0, 5)


def mipmapped(record) -> bool:
    """A draw record whose colour comes through a mipmapped texture lookup."""
    u = record.uniforms
    return any(s is not None and s.filter == "mipmap" for s in (u.texture, u.specular_map))


class Witness:
    """Fills a glpipe.spec.Evidence while the FRAME target is drawn: what each pixel came from,
    the edges of every surface, the lines, and how to shade a pixel's fragment again."""

    def __init__(self, evidence, shade, alpha=None):
        self.evidence = evidence
        self.shade = shade  # pipeline.shade(record, tri, x, y, lod)
        self.alpha = alpha  # pipeline.fragment_alpha(record, tri, x, y, lod): alpha before the alpha test
        n = len(evidence.kind)
        self.records: list = []
        self.owner = np.full(n, -1, np.int64)
        self.owner_tri = np.zeros(n, np.int64)
        # per entry of evidence.edges: (a mesh draw's record, or a 2D polygon's (4,) uint8 colour; its edge count)
        self.edge_records: list = []
        evidence.reshade = self.reshade
        evidence.surfaces = self.surfaces
        evidence.depth_error = self.depth_error
        evidence.depth_slope = self.depth_slope
        evidence.contenders = self.contenders
        evidence.nudged = self.nudged
        evidence.sky_corners = None  # set when a sky is drawn
        self._vertex_errors: dict = {}  # record index -> (n,) transform_depth_error of its vertices
        self.blends: list = []  # (records, which, tri, x, y, pixel, order) of each blend, in drawing order
        self.under = None       # (H * W, 4) uint8: the colour buffer before the first blended draw
        evidence.nudged_blend = self.nudged_blend
        evidence.mirror_corners = self.mirror_corners

    def drew(self, record) -> None:
        w = record.clipped[..., :2]
        self.evidence.edges.append(np.stack([w, np.roll(w, -1, axis=1)], axis=2).reshape(-1, 2, 2))
        self.edge_records.append((record, 3 * len(w)))

    def surfaces(self, pixels: np.ndarray, edges: np.ndarray):
        """((q, 4) uint8, (q,) depth, (q,) bool): at each pixel, the fragment of the triangle that
        edge ``edges[k]`` belongs to (False where it has none: culled). A 2D polygon's edge offers
        the polygon's colour, at depth NaN: the polygon writes none, the depth is what was under."""
        colours = np.zeros((len(pixels), 4), np.uint8)
        depths = np.ones(len(pixels))
        valid = np.zeros(len(pixels), bool)
        width = self.evidence.size[0]
        start = 0
        for record, count in self.edge_records:
            mine = np.flatnonzero((edges >= start) & (edges < start + count))
            base, start = start, start + count
            if not len(mine):
                continue
            if isinstance(record, np.ndarray):  # a polygon's colour
                colours[mine], depths[mine], valid[mine] = record, np.nan, True
                continue
            clipped = (edges[mine] - base) // 3
            tris = record.triangles
            if not len(tris):  # every triangle culled: no fragment to offer
                continue
            local = np.searchsorted(tris.index, clipped)
            drawn = (local < len(tris)) & (tris.index[np.minimum(local, len(tris) - 1)] == clipped)
            mine, local = mine[drawn], local[drawn]
            if not len(mine):
                continue
            x, y = pixels[mine] % width, pixels[mine] // width
            colours[mine] = float_to_unorm8(self.shade(record, local, x, y))
            plane = raster.planes(tris.window[local], tris.window[local][..., 2:3])
            depths[mine] = fixed_to_depth(depth_to_fixed(raster.evaluate_planes(plane, np.arange(len(local)), x, y)[:, 0]))
            valid[mine] = True
        return colours, depths, valid

    def alpha_tested(self, record, frags, alpha: np.ndarray, z: np.ndarray) -> None:
        """An alpha-tested draw's fragments, their (k,) alphas and depths: those whose alpha could
        reach the cutoff in another implementation (another level of detail in the spec's
        interval, the filter weights' precision) may be kept or discarded. Each such pixel is
        marked (Evidence.alpha_band) with the nearest such fragment's colour and depth, as kept."""
        cutoff = float(record.uniforms.uniforms["u_alpha_cutoff"])
        low = high = alpha.astype(np.float64)
        if mipmapped(record) and self.alpha is not None:
            for choice in lod_choices():
                other = self.alpha(record, frags.triangle, frags.x, frags.y, choice).astype(np.float64)
                low, high = np.minimum(low, other), np.maximum(high, other)
        margin = FILTER_STEPS / 255.0
        either = np.flatnonzero((low - margin <= cutoff) & (cutoff <= high + margin))
        if not len(either):
            return
        e = self.evidence
        pixels = frags.y[either] * e.size[0] + frags.x[either]
        depth = fixed_to_depth(depth_to_fixed(z[either]))
        nearer = depth < e.alpha_depth[pixels]
        # farthest first, so that where fragments share a pixel the nearest is written last
        order = np.flatnonzero(nearer)[np.argsort(-depth[nearer], kind="stable")]
        pixels, depth, either = pixels[order], depth[order], either[order]
        colour = float_to_unorm8(self.shade(record, frags.triangle[either], frags.x[either], frags.y[either]))
        e.alpha_band[pixels] = True
        e.alpha_depth[pixels], e.alpha_color[pixels] = depth, colour

    def shaded(self, record, pixels: np.ndarray, tri: np.ndarray, colour: np.ndarray | None = None) -> None:
        """``record``'s fragments of triangles ``tri`` won ``pixels``; ``colour``: (k, 4) float32, as shaded."""
        e = self.evidence
        if colour is not None:
            e.undefined[pixels] = ~np.isfinite(colour).all(axis=1)
        if not self.records or self.records[-1] is not record:
            self.records.append(record)
        self.owner[pixels], self.owner_tri[pixels] = len(self.records) - 1, tri
        e.kind[pixels], e.layers[pixels] = MESH, 0
        u = record.uniforms
        e.textured[pixels] = mipmapped(record)
        e.lookups[pixels] = any(s is not None for s in (u.texture, u.specular_map, u.bump_map, u.volume)) or (
            u.environment is not None and u.reflectivity > 0)

    def blended(self, pixels: np.ndarray, textured: bool, colour: np.ndarray | None = None) -> None:
        """Fragments blended at ``pixels``; ``colour``: (k, 4) float32, as shaded (a blend of a
        result that is not a number is undefined too)."""
        e = self.evidence
        np.add.at(e.layers, pixels, 1)
        if colour is not None:
            e.undefined[pixels[~np.isfinite(colour).all(axis=1)]] = True
        e.kind[pixels] = np.where(e.kind[pixels] == 0, MESH, e.kind[pixels])
        e.textured[pixels] |= textured

    def covered_by_shape(self, item, mask: np.ndarray, before: np.ndarray, after: np.ndarray) -> None:
        """A 2D shape drew ``mask``; ``before``/``after``: (H * W, 4) uint8 colour around the draw."""
        e = self.evidence
        kind = {"line": LINE, "polyline": LINE, "explicit": LINE, "parametric": LINE, "polygon": POLYGON}
        pixels = np.flatnonzero(mask.reshape(-1))
        e.behind[pixels] = before[pixels]
        first = pixels[(e.below_shapes[pixels] < 0).any(axis=1)]
        e.below_shapes[first] = before[first]
        drawn_as = kind.get(item.shape.type, CURVE)
        e.kind[pixels], e.layers[pixels], e.textured[pixels] = drawn_as, 0, False
        thin = pixels
        if item.shape.type == "partition":  # its boundary curve is thin, not the regions' fill
            colour = float_to_unorm8(np.asarray(item.shape.color, np.float32))
            thin = pixels[(after[pixels] == colour).all(axis=1)]
        if drawn_as == CURVE:
            covered = thin[(e.curve_color[thin] >= 0).all(axis=1)]
            if len(covered):  # an earlier curve's pixels under this one: kept beside the layer
                e.earlier_curves.append((covered, e.curve_color[covered].copy()))
            e.curve_color[thin] = after[thin]
            e.curve_behind[thin] = before[thin]
            if item.clip is not None and item.clip.window is not None and item.shape.type != "partition":
                # the curve's pixels the window cut away: a pixel over, the test's curve is inside
                from .shapes import shape_mask, window_mask

                inside = window_mask(item.clip.window, e.size)
                cut = np.flatnonzero((shape_mask(item.shape, e.size) & ~inside).reshape(-1))
                e.clipped_curve[cut] = float_to_unorm8(np.asarray(item.shape.color, np.float32))
                e.in_window = inside.reshape(-1)
        self.owner[pixels] = -1
        if item.geometry.mode in ("lines", "line_strip"):
            v = item.geometry.attributes["a_pixel"].astype(np.float64)
            segments = v.reshape(-1, 2, 2) if item.geometry.mode == "lines" else np.stack([v[:-1], v[1:]], axis=1)
            e.lines.append((segments, float_to_unorm8(np.asarray(item.shape.color, np.float32)).astype(np.int64)))
        elif item.shape.type == "polygon":
            p = np.asarray(item.shape.points, dtype=np.float64)
            e.edges.append(np.stack([p, np.roll(p, -1, axis=0)], axis=1))
            self.edge_records.append((float_to_unorm8(np.asarray(item.shape.color, np.float32)), len(p)))

    def contenders(self, pixels: np.ndarray, depth: np.ndarray, reach: np.ndarray, colour: np.ndarray,
                   test_depth: np.ndarray, slack: np.ndarray) -> np.ndarray:
        """(k,) bool: at each pixel, a triangle of an opaque draw covers the pixel's centre at a
        depth within ``reach`` of ``depth`` and of ``test_depth``, and its fragment, shaded, is
        within ``slack`` of ``colour`` ((k, 4))."""
        k = len(pixels)
        found = np.zeros(k, bool)
        width = self.evidence.size[0]
        px, py = pixels % width, pixels // width
        centre = np.stack([px + 0.5, py + 0.5], axis=1)
        for record, _ in self.edge_records:
            if isinstance(record, np.ndarray) or record.object_id is not None or not len(record.triangles):
                continue
            window = record.triangles.window.astype(np.float64)  # (m, 3, 3)
            low, high = window[..., :2].min(axis=1), window[..., :2].max(axis=1)
            for start in range(0, k, 256):
                rows = np.arange(start, min(k, start + 256))
                rows = rows[~found[rows]]
                if not len(rows):
                    continue
                c = centre[rows]
                p, t = np.nonzero(((c[:, None] >= low[None]) & (c[:, None] <= high[None])).all(axis=2))
                if not len(p):
                    continue
                v = window[t]
                d = v[:, :, :2] - c[p][:, None, :]
                # edge functions of the pixel centre (either winding), and its barycentrics
                e = d[:, [1, 2, 0], 0] * d[:, [2, 0, 1], 1] - d[:, [1, 2, 0], 1] * d[:, [2, 0, 1], 0]
                area = e.sum(axis=1)
                with np.errstate(divide="ignore", invalid="ignore"):
                    lam = e / area[:, None]
                z = (lam * v[:, :, 2]).sum(axis=1)
                r = rows[p]
                keep = (area != 0) & (lam >= 0).all(axis=1) & (np.abs(z - depth[r]) <= reach[r]) & (
                    np.abs(z - test_depth[r]) <= reach[r])
                if not keep.any():
                    continue
                r, t, v = r[keep], t[keep], v[keep]
                # the same vertices in the same order as the winner's (another draw of the same
                # triangle): invariance (appendix A) gives it the same depth, and the first wins
                again = np.zeros(len(r), bool)
                owner = self.owner[pixels[r]]
                for j in np.flatnonzero(owner >= 0):
                    mine = self.records[owner[j]].triangles.window[self.owner_tri[pixels[r[j]]]].astype(np.float64)
                    again[j] = any(np.array_equal(v[j], np.roll(mine, turn, axis=0)) for turn in range(3))
                r, t = r[~again], t[~again]
                if not len(r):
                    continue
                shaded = float_to_unorm8(self.shade(record, t, px[r], py[r])).astype(np.int64)
                close = (np.abs(shaded - colour[r]) <= slack[r, None]).all(axis=1)
                found[r[close]] = True
        return found

    def depth_error(self, pixels: np.ndarray) -> np.ndarray:
        """(k,) float64: the transform's rounding bound on the depth of the surface each pixel
        shows (the largest of its primitive's vertices); 0 where no mesh draw owns the pixel."""
        out = np.zeros(len(pixels))
        owner = self.owner[pixels]
        for k in np.unique(owner[owner >= 0]):
            record = self.records[k]
            if record.positions is None:
                continue
            if k not in self._vertex_errors:
                self._vertex_errors[k] = transform_depth_error(record.uniforms.mvp, record.positions)
            mine = owner == k
            out[mine] = self._vertex_errors[k][record.vertices[self.owner_tri[pixels[mine]]]].max(axis=1)
        return out

    def depth_slope(self, pixels: np.ndarray) -> np.ndarray:
        """(k,) float64: |dz/dx| + |dz/dy| of the window-space plane of the triangle each pixel
        shows; 0 where no mesh draw owns the pixel."""
        out = np.zeros(len(pixels))
        owner = self.owner[pixels]
        for k in np.unique(owner[owner >= 0]):
            mine = np.flatnonzero(owner == k)
            w = self.records[k].triangles.window[self.owner_tri[pixels[mine]]].astype(np.float64)
            normal = np.cross(w[:, 1] - w[:, 0], w[:, 2] - w[:, 0])
            # the plane z = z0 + a x + b y has normal (-a, -b, 1) * n_z; edge-on (n_z ~ 0) is unbounded
            with np.errstate(divide="ignore", invalid="ignore"):
                slope = (np.abs(normal[:, 0]) + np.abs(normal[:, 1])) / np.abs(normal[:, 2])
            out[mine] = np.nan_to_num(slope, nan=0.0, posinf=np.inf)
        return out

    def sky_drawn(self, inverse_view_projection, size, environment) -> None:
        """The sky drew every pixel: its lookups at cube corners may take any corner texel."""
        from .cubemap import sample_cube_corner_range
        from .programs import sky_rays

        def corners(pixels):
            low, high = sample_cube_corner_range(environment, sky_rays(inverse_view_projection, size, pixels))
            opaque = np.ones((len(pixels), 1), np.float32)
            return (float_to_unorm8(np.concatenate([low[:, :3], opaque], axis=1)).astype(np.int64),
                    float_to_unorm8(np.concatenate([high[:, :3], opaque], axis=1)).astype(np.int64))

        self.evidence.sky_corners = corners

    def nudged(self, pixels: np.ndarray, amount: float) -> tuple[np.ndarray, np.ndarray]:
        """((k, 4), (k, 4)) int64: the least and greatest colour of the winning fragments of
        ``pixels`` shaded with their smooth varyings nudged by -amount to +amount (relative)."""
        low = np.full((len(pixels), 4), 256, np.int64)
        high = np.full((len(pixels), 4), -1, np.int64)
        width = self.evidence.size[0]
        owner = self.owner[pixels]
        for k in np.unique(owner[owner >= 0]):
            mine = np.flatnonzero(owner == k)
            p = pixels[mine]
            for step in NUDGES * amount:
                c = float_to_unorm8(self.shade(self.records[k], self.owner_tri[p], p % width, p // width,
                                               nudge=step)).astype(np.int64)
                low[mine], high[mine] = np.minimum(low[mine], c), np.maximum(high[mine], c)
        return low, high

    def mirror_corners(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """((k, 4), (k, 4)) int64: the least and greatest colour of the winning fragments of
        ``pixels`` when their reflection's cube-map lookup takes its corner tap (three faces
        meeting) anywhere the spec permits; an empty range where the fragment reflects nothing."""
        import dataclasses

        low = np.full((len(pixels), 4), 256, np.int64)
        high = np.full((len(pixels), 4), -1, np.int64)
        width = self.evidence.size[0]
        owner = self.owner[pixels]
        for k in np.unique(owner[owner >= 0]):
            record = self.records[k]
            if record.uniforms.environment is None or record.uniforms.reflectivity <= 0:
                continue
            mine = np.flatnonzero(owner == k)
            p = pixels[mine]
            for corner in (0, 1):
                cornered = dataclasses.replace(record, uniforms=dataclasses.replace(record.uniforms, environment_corner=corner))
                c = float_to_unorm8(self.shade(cornered, self.owner_tri[p], p % width, p // width)).astype(np.int64)
                low[mine], high[mine] = np.minimum(low[mine], c), np.maximum(high[mine], c)
        return low, high

    def blending(self, records: list, tri, x, y, pixel, order, color_buffer: np.ndarray, which=None) -> None:
        """Fragments (k,) about to be blended in ``order`` (per pixel, the smaller first) over
        ``color_buffer``: of ``records[which]`` (a draw's: ``which`` None, all of records[0]; an
        A-buffer's: of several draws, interleaved by depth)."""
        if self.under is None:
            self.under = color_buffer.reshape(-1, 4).copy()
        which = np.zeros(len(tri), np.int64) if which is None else which
        self.blends.append((records, which, tri, x, y, pixel, order))

    def nudged_blend(self, pixels: np.ndarray, amount: float) -> tuple[np.ndarray, np.ndarray]:
        """((k, 4), (k, 4)) int64: the least and greatest colour blending can make at ``pixels``
        when every blended fragment there is shaded with its smooth varyings nudged by -amount or
        +amount: the blend of 8-bit colours is monotonic in source and destination, so the
        extremes of each layer blended over the extremes below bound the result."""
        from .fragment_ops import mul8

        if self.under is None:  # nothing blended
            return np.full((len(pixels), 4), 256, np.int64), np.full((len(pixels), 4), -1, np.int64)
        low = self.under[pixels].astype(np.int64)
        high = low.copy()
        for records, which, tri, x, y, pixel, order in self.blends:
            mine = np.flatnonzero(np.isin(pixel, pixels))
            if not len(mine):
                continue
            mine = mine[np.lexsort((order[mine], pixel[mine]))]  # per pixel, in blending order
            src_low = np.zeros((len(mine), 4), np.int64)
            src_high = np.zeros((len(mine), 4), np.int64)
            for r in np.unique(which[mine]):
                sel = np.flatnonzero(which[mine] == r)
                f = mine[sel]
                shaded = [float_to_unorm8(self.shade(records[r], tri[f], x[f], y[f], nudge=step)).astype(np.int64)
                          for step in NUDGES * amount]
                src_low[sel], src_high[sel] = np.minimum.reduce(shaded), np.maximum.reduce(shaded)
            where = np.searchsorted(pixels, pixel[mine])
            first = np.r_[True, where[1:] != where[:-1]]
            layer = np.arange(len(where)) - np.maximum.accumulate(np.where(first, np.arange(len(where)), 0))
            for k in range(int(layer.max()) + 1):
                sel = layer == k
                at = where[sel]
                outs = []
                for src in (src_low[sel], src_high[sel]):
                    a = src[:, 3:4]
                    for dst in (low[at], high[at]):
                        outs.append(np.minimum(np.concatenate([mul8(src[:, :3], a) + mul8(dst[:, :3], 255 - a),
                                                               a + mul8(dst[:, 3:4], 255 - a)], axis=1), 255))
                low[at], high[at] = np.minimum.reduce(outs), np.maximum.reduce(outs)
        return low, high

    def reshade(self, pixels: np.ndarray, lod) -> np.ndarray:
        """(k, 4) uint8: the winning fragments of ``pixels`` shaded again with ``lod``."""
        out = np.zeros((len(pixels), 4), np.uint8)
        width = self.evidence.size[0]
        owner = self.owner[pixels]
        for k in np.unique(owner[owner >= 0]):
            mine = owner == k
            p = pixels[mine]
            out[mine] = float_to_unorm8(self.shade(self.records[k], self.owner_tri[p], p % width, p // width, lod))
        return out
