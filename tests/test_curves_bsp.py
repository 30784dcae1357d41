"""Curves from expressions (explicit, parametric, implicit, the plane's partition) and the BSP
tree's back-to-front order against the z-buffer."""
from __future__ import annotations

import numpy as np

from glpipe import camera
from glpipe.cpu import bsp, curves, raster
from glpipe.cpu.fragment_ops import VisibilityBuffer
from glpipe.cpu.state import DEPTH_MAX, DepthState, RasterState, Viewport, depth_to_fixed
from glpipe.expressions import parse
from glpipe.scene import Camera

VIEW = (-2.0, -2.0, 2.0, 2.0)
SIZE = (64, 64)


def test_explicit_curve_has_no_gaps():
    mask = curves.explicit(parse("x^3 - x"), VIEW, SIZE)
    # every column is drawn, and within a column the drawn pixels are one run
    cols = mask.any(axis=0)
    assert cols.sum() >= 40  # the steep ends leave the view above and below
    for i in np.flatnonzero(cols):
        rows = np.flatnonzero(mask[:, i])
        assert (np.diff(rows) == 1).all()
    # 8-connected from column to column, where the curve stays in view
    drawn = np.flatnonzero(cols)
    for a, b in zip(drawn[:-1], drawn[1:]):
        if b == a + 1:
            ra, rb = np.flatnonzero(mask[:, a]), np.flatnonzero(mask[:, b])
            assert min(abs(ra[:, None] - rb[None, :]).ravel()) <= 1


def test_parametric_circle_is_gapless_and_round():
    mask = curves.parametric(parse("1.5 * cos(t)"), parse("1.5 * sin(t)"), (0.0, 2 * np.pi), VIEW, SIZE)
    j, i = np.nonzero(mask)
    r = np.hypot((i + 0.5) / 16 - 2, (j + 0.5) / 16 - 2)
    assert np.abs(r - 1.5).max() < 1.5 / 16 * 1.5
    from scipy import ndimage

    assert ndimage.label(mask, structure=np.ones((3, 3)))[1] == 1  # one 8-connected loop


def test_implicit_circle_and_partition():
    F = parse("x^2 + y^2 - 1")
    part = curves.partition(F, VIEW, SIZE)
    assert part[32, 32] == -1 and part[2, 2] == 1 and part[62, 62] == 1
    curve = part == 0
    j, i = np.nonzero(curve)
    r = np.hypot((i + 0.5) / 16 - 2, (j + 0.5) / 16 - 2)
    assert np.abs(r - 1).max() < 2 / 16
    # inside and outside never touch without the curve between them (4-neighbours)
    assert not ((part[:, :-1] * part[:, 1:]) < 0).any() and not ((part[:-1] * part[1:]) < 0).any()


def _triangle_fans(order):
    """(m, 3, 3) triangles and (m,) source polygon of each, from polygons in drawing order."""
    tris, source = [], []
    for p in order:
        v = p.vertices
        for k in range(1, len(v) - 1):
            tris.append([v[0], v[k], v[k + 1]])
            source.append(p.source)
    return np.array(tris), np.array(source)


def _project(tris, eye):
    cam = Camera(eye=tuple(eye), target=(0.0, 0.0, 0.0), fov_y=50.0)
    view, proj = camera.camera_matrices(cam, SIZE)
    p = np.concatenate([tris.reshape(-1, 3), np.ones((tris.size // 3, 1))], axis=1) @ (proj @ view).T
    window = raster.viewport_transform(p.astype(np.float32), Viewport(0, 0, *SIZE)).reshape(-1, 3, 3)
    return raster.setup_triangles(window, RasterState())


def painter(order, eye):
    tris, source = _triangle_fans(order)
    setup = _project(tris, eye)
    shown = np.full(SIZE[0] * SIZE[1], -1)
    batches = list(raster.rasterize(setup, SIZE))
    t = np.concatenate([f.triangle for f in batches])
    pix = np.concatenate([f.y * SIZE[0] + f.x for f in batches])
    # later triangles overwrite: the depth test is off, the order is everything
    last = np.lexsort((t, pix))
    final = np.r_[pix[last][1:] != pix[last][:-1], True]
    shown[pix[last][final]] = source[setup.index[t[last][final]]]
    return shown


def zbuffer(polygons, eye):
    tris, source = _triangle_fans(polygons)
    setup = _project(tris, eye)
    vis = VisibilityBuffer(SIZE, DEPTH_MAX)
    plane = raster.planes(setup.window, setup.window[..., 2:3])
    for frags in raster.rasterize(setup, SIZE):
        z = raster.evaluate_planes(plane, frags.triangle, frags.x, frags.y)[:, 0]
        vis.depth_test(DepthState(test=True), frags.y * SIZE[0] + frags.x, depth_to_fixed(z), frags.triangle)
    pixels, primitives, _ = vis.winners()
    shown = np.full(SIZE[0] * SIZE[1], -1)
    shown[pixels] = source[setup.index[primitives]]
    return shown


def random_polygons(rng, n=14):
    out = []
    for k in range(n):
        centre = rng.uniform(-0.8, 0.8, 3)
        a, b = rng.normal(size=3), rng.normal(size=3)
        a /= np.linalg.norm(a)
        b -= a * (a @ b)
        b /= np.linalg.norm(b)
        angles = np.sort(rng.uniform(0, 2 * np.pi, 5))
        radius = rng.uniform(0.4, 0.9)
        out.append(bsp.Polygon(centre + radius * (np.cos(angles)[:, None] * a + np.sin(angles)[:, None] * b), k))
    return out


def test_bsp_painter_equals_zbuffer_from_any_eye():
    rng = np.random.default_rng(3)
    polygons = random_polygons(rng)  # they interpenetrate: the tree must split some
    tree = bsp.build(polygons)
    assert bsp.count(tree) > len(polygons)
    for eye in ([0.0, 0.5, 4.0], [3.0, -2.0, 1.0], [-2.5, 2.5, -2.5], [0.1, -4.0, 0.2]):
        by_depth = zbuffer(polygons, eye)
        by_bsp = painter(bsp.back_to_front(tree, eye), eye)
        covered = by_depth >= 0
        assert covered.sum() > 400
        # the same polygon wins everywhere but a few pixels on the lines where polygons cut each other
        assert (by_bsp != by_depth)[covered].mean() < 0.01, eye
        # drawing in the input order instead is badly wrong: the tree is what makes it work
        assert (painter(polygons, eye) != by_depth)[covered].mean() > 0.05
