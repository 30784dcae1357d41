"""Attribute interpolation across a triangle (spec 14.6.3, equations 14.9 and 14.10).

Perspective-correct (GLSL ``smooth``), with screen-space barycentrics (a, b, c)::

    f = (a f_a / w_a + b f_b / w_b + c f_c / w_c) / (a / w_a + b / w_b + c / w_c)

and screen-space affine (GLSL ``noperspective``): ``f = a f_a + b f_b + c f_c``. Both sums are
linear in the pixel position, so the fast path sets them up once per triangle as plane
equations (``raster.planes``) and evaluates the planes at the shaded pixels; ``interpolate``
is the same formula written with barycentrics, for reading and for the tests.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernels, raster


@dataclass
class Interpolants:
    """Plane equations of one draw's varyings: (3, m, c), plus 1/w's (3, m, 1) when perspective."""

    values: np.ndarray
    inv_w: np.ndarray | None

    def at(self, triangle: np.ndarray, x: np.ndarray, y: np.ndarray, columns: slice = slice(None)) -> np.ndarray:
        """(k, c) float32 varyings (or some ``columns`` of them) at the centres of pixels (x, y)."""
        if kernels.enabled() and self.inv_w is not None and raster.integers(x, y):
            return kernels.get().evaluate_perspective(self.values[:, :, columns], self.inv_w,
                                                      *raster.fragment_arrays(triangle, x, y))
        v = raster.evaluate_planes(self.values[:, :, columns], triangle, x, y)
        if self.inv_w is None:
            return v
        return v / raster.evaluate_planes(self.inv_w, triangle, x, y)

    def quad_derivatives(self, triangle: np.ndarray, x: np.ndarray, y: np.ndarray, columns: slice):
        """d/dx and d/dy, each (k, c), of some varyings over each fragment's 2x2 pixel quad.

        As a GPU forms them (GLSL dFdx / dFdy, coarse): the quad's first pixel subtracted from
        its neighbours in x and in y, each evaluated on this triangle's planes, as the helper
        invocations of pixels the triangle does not cover are.
        """
        if kernels.enabled() and raster.integers(x, y):
            values = self.values[:, :, columns]
            perspective = self.inv_w is not None
            return kernels.get().quad_derivatives(values, self.inv_w if perspective else values[:, :, :1], perspective,
                                                  *raster.fragment_arrays(triangle, x, y))
        x0, y0 = x & ~1, y & ~1
        rows = raster.gather_planes(self.values[:, :, columns], triangle)
        inv_w = None if self.inv_w is None else raster.gather_planes(self.inv_w, triangle)

        def value(px, py):
            v = raster.evaluate_gathered(rows, px, py)
            return v if inv_w is None else v / raster.evaluate_gathered(inv_w, px, py)

        # a helper pixel beyond the horizon of a triangle seen towards it has 1/w <= 0: its
        # derivatives are infinite or not a number, as a GPU's are, and quietly so
        with np.errstate(divide="ignore", invalid="ignore"):
            base = value(x0, y0)
            return value(x0 + 1, y0) - base, value(x0, y0 + 1) - base


def setup(window: np.ndarray, values: np.ndarray, w: np.ndarray, perspective: bool = True) -> Interpolants:
    """Planes for (m, 3, c) float32 vertex values of triangles at (m, 3, 3) window positions.

    w : (m, 3) float32 clip w. Perspective-correct interpolation divides by w at the vertices
    and by the interpolated 1/w at the fragment.
    """
    if not perspective:
        return Interpolants(raster.planes(window, values), None)
    inv_w = (np.float32(1.0) / w.astype(np.float32))[..., None]
    return Interpolants(raster.planes(window, values * inv_w), raster.planes(window, inv_w))


def setup_indexed(window: np.ndarray, faces: np.ndarray, values: np.ndarray, w: np.ndarray,
                  perspective: bool = True) -> Interpolants:
    """:func:`setup` of triangles given as (m, 3) indices of (n, c) vertex values and (n,) clip
    w, at (m, 3, 3) window positions: the division by w is made once per vertex."""
    if not perspective:
        return Interpolants(raster.planes(window, np.take(values, faces, axis=0)), None)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # a vertex no triangle uses may have w = 0
        inv_w = (np.float32(1.0) / w.astype(np.float32))[:, None]
        divided = values * inv_w
    return Interpolants(raster.planes(window, np.take(divided, faces, axis=0)),
                        raster.planes(window, np.take(inv_w, faces, axis=0)))


def interpolate(bary: np.ndarray, values: np.ndarray, w: np.ndarray, perspective: bool = True) -> np.ndarray:
    """Varyings at fragments from barycentrics, the spec's equations written out.

    bary   : (k, 3) float64 screen-space barycentrics (a, b, c) of each fragment
    values : (k, 3, c) the varyings at the triangle's vertices
    w      : (k, 3) clip w of the vertices
    Returns (k, c) float64.
    """
    weights = bary
    if perspective:
        weights = bary / w.astype(np.float64)
        weights = weights / weights.sum(axis=1, keepdims=True)
    return np.einsum("kv,kvc->kc", weights, values.astype(np.float64))
