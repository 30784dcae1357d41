"""The reference rasterizer against the real GL, pixel for pixel, and against the seed's loops."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from glpipe.cpu import interpolation, raster, textbook
from glpipe.cpu.fragment_ops import VisibilityBuffer
from glpipe.cpu.state import DEPTH_MAX, DepthState, RasterState, Viewport, depth_to_fixed
from gl_harness import cpu_coverage, gpu_coverage

SIZE = (64, 48)


def random_triangles(rng, m, spread=1.0, w_range=None):
    clip = np.zeros((m, 3, 4), dtype=np.float32)
    clip[..., :2] = rng.uniform(-spread, spread, (m, 3, 2))
    clip[..., 2] = rng.uniform(-0.9, 0.9, (m, 3))
    clip[..., 3] = 1.0
    if w_range:
        clip *= rng.uniform(*w_range, (m, 3, 1)).astype(np.float32)
    return clip


def on_grid(rng, m, steps):
    """Vertices exactly on pixel centres and pixel edges (half-pixel steps)."""
    w, h = SIZE
    clip = random_triangles(rng, m)
    clip[..., 0] = (np.round(rng.uniform(0, w, (m, 3)) * steps) / steps) / w * 2 - 1
    clip[..., 1] = (np.round(rng.uniform(0, h, (m, 3)) * steps) / steps) / h * 2 - 1
    return clip


def slivers(rng, m):
    clip = random_triangles(rng, m, spread=0.9)
    # the third vertex a hair away from the line through the first two
    t = rng.uniform(0.1, 0.9, (m, 1))
    clip[:, 2, :2] = clip[:, 0, :2] + t * (clip[:, 1, :2] - clip[:, 0, :2]) + rng.normal(0, 2e-3, (m, 2))
    return clip


@pytest.mark.parametrize("kind", ["random", "perspective_w", "centres_and_edges", "quarter_pixels", "slivers"])
def test_coverage_inside_viewport_matches_gpu_exactly(gl, kind):
    rng = np.random.default_rng(["random", "perspective_w", "centres_and_edges", "quarter_pixels", "slivers"].index(kind))
    clip = {
        "random": lambda: random_triangles(rng, 250, spread=0.98),
        "perspective_w": lambda: random_triangles(rng, 250, spread=0.98, w_range=(0.3, 4.0)),
        "centres_and_edges": lambda: on_grid(rng, 250, 2),
        "quarter_pixels": lambda: on_grid(rng, 250, 4),
        "slivers": lambda: slivers(rng, 250),
    }[kind]()
    gpu = gpu_coverage(gl.ctx, clip, SIZE)
    cpu = cpu_coverage(clip, SIZE)
    assert gpu.sum() > (50 if kind == "slivers" else 1000)
    assert (gpu != cpu).sum() == 0


@pytest.mark.parametrize("cull", ["back", "front"])
def test_culling_matches_gpu(gl, cull):
    clip = random_triangles(np.random.default_rng(7), 150, spread=0.98)
    gpu, cpu = gpu_coverage(gl.ctx, clip, SIZE, cull), cpu_coverage(clip, SIZE, cull)
    assert (gpu != cpu).sum() == 0
    assert 0 < gpu.any(axis=(1, 2)).sum() < len(clip)


def test_triangles_crossing_the_viewport_border(gl, capsys):
    """Clipped against the view volume's x and y planes, as the GPU clips them: the same pixels."""
    rng = np.random.default_rng(11)
    clip = random_triangles(rng, 300, spread=3.0, w_range=(0.5, 2.0))
    gpu, cpu = gpu_coverage(gl.ctx, clip, SIZE), cpu_coverage(clip, SIZE)
    mismatched, covered = (gpu != cpu).sum(), gpu.sum()
    with capsys.disabled():
        print(f"\n  viewport-crossing triangles: {mismatched} mismatched of {covered} covered pixels")
    assert covered > 10000
    assert mismatched == 0


def test_near_plane_and_negative_w(gl):
    """Triangles partly behind the eye (w <= 0) and through the near plane: clipped, as the GPU does."""
    rng = np.random.default_rng(5)
    clip = random_triangles(rng, 300, spread=1.0)
    clip[..., 3] = rng.uniform(-1.0, 2.0, (300, 3))
    clip[..., 2] = rng.uniform(-2.5, 2.5, (300, 3)) * np.abs(clip[..., 3])
    gpu, cpu = gpu_coverage(gl.ctx, clip, SIZE), cpu_coverage(clip, SIZE)
    assert gpu.sum() > 2000
    assert (gpu != cpu).sum() == 0


def test_hand_computed_fill_rule():
    """A square with corners on pixel centres (1,1)-(5,5), split on its diagonal.

    Left and bottom edges own their centres, right and top edges do not: exactly the 16 pixels
    with 1 <= i, j <= 4 are drawn, each by exactly one of the two triangles.
    """
    w, h = 8, 8
    def ndc(i, j):
        return [(i + 0.5) / w * 2 - 1, (j + 0.5) / h * 2 - 1, 0.0, 1.0]
    a, b, c, d = ndc(1, 1), ndc(5, 1), ndc(5, 5), ndc(1, 5)
    clip = np.array([[a, b, c], [a, c, d]], dtype=np.float32)
    cover = cpu_coverage(clip, (w, h))
    counts = cover.sum(axis=0)
    expected = np.zeros((h, w), dtype=int)
    expected[1:5, 1:5] = 1
    assert np.array_equal(counts, expected)
    # the diagonal centres (k, k) belong to the lower-right triangle, whose diagonal edge runs c->a (dy < 0)
    assert all(cover[0, k, k] for k in range(1, 5))


def test_zero_area_draws_nothing():
    clip = np.array([[[-0.5, -0.5, 0, 1], [0.5, 0.5, 0, 1], [0.0, 0.0, 0, 1]]], dtype=np.float32)
    assert not cpu_coverage(clip, (16, 16)).any()


def test_closed_mesh_is_watertight():
    """Every pixel of a tessellated plane is covered by exactly one of its triangles."""
    from glpipe.meshes import plane

    mesh = plane(size=(1.9, 1.9), subdivisions=13)
    p = mesh.positions.astype(np.float64)
    # an irregular warp of the grid's interior, so shared edges run at every slope
    rng = np.random.default_rng(3)
    interior = (np.abs(p[:, 0]) < 0.94) & (np.abs(p[:, 2]) < 0.94)
    p[interior, 0] += rng.uniform(-0.05, 0.05, interior.sum())
    p[interior, 2] += rng.uniform(-0.05, 0.05, interior.sum())
    clip = np.concatenate([p[:, [0, 2]], np.zeros((len(p), 1)), np.ones((len(p), 1))], axis=1)[mesh.faces].astype(np.float32)
    counts = cpu_coverage(clip, (96, 80)).sum(axis=0)
    assert counts.max() == 1
    assert counts[5:-5, 5:-5].min() == 1


def _window_triangles(clip, size, cull="none"):
    window = raster.viewport_transform(clip.reshape(-1, 4), Viewport(0, 0, *size)).reshape(-1, 3, 3)
    return raster.setup_triangles(window, RasterState(cull_enabled=cull != "none", cull_face=cull))


def test_edge_walking_spans_equal_fast_path():
    clip = on_grid(np.random.default_rng(2), 120, 4)
    clip[:60] = random_triangles(np.random.default_rng(9), 60, spread=1.3)
    tris = _window_triangles(clip, SIZE)
    fast = np.zeros((len(tris), SIZE[1], SIZE[0]), dtype=bool)
    for f in raster.rasterize(tris, SIZE):
        fast[f.triangle, f.y, f.x] = True
    walked = np.zeros_like(fast)
    for t in range(len(tris)):
        for j, i0, i1 in textbook.spans(tris, t, SIZE):
            walked[t, j, i0:i1 + 1] = True
    assert fast.sum() > 1000 and np.array_equal(fast, walked)


def test_zbuffer_loop_equals_visibility_buffer():
    rng = np.random.default_rng(4)
    clip = random_triangles(rng, 60, spread=1.0)
    tris = _window_triangles(clip, (24, 20))
    plane = raster.planes(tris.window, tris.window[..., 2:3])

    def depth_of(t, i, j):
        z = raster.evaluate_planes(plane, np.array([t]), np.array([i]), np.array([j]))[0, 0]
        return int(depth_to_fixed(z))

    z_loop, shown = textbook.zbuffer(tris, depth_of, (24, 20))
    vis = VisibilityBuffer((24, 20), DEPTH_MAX)
    for f in raster.rasterize(tris, (24, 20)):
        z = raster.evaluate_planes(plane, f.triangle, f.x, f.y)[:, 0]
        vis.depth_test(DepthState(test=True), f.y * 24 + f.x, depth_to_fixed(z), f.triangle)
    pixels, primitives, depth = vis.winners()
    fast_shown = np.full(24 * 20, -1)
    fast_shown[pixels] = primitives
    assert (shown >= 0).sum() > 200
    assert np.array_equal(fast_shown.reshape(20, 24), shown)
    assert np.array_equal(depth, z_loop.reshape(-1)[pixels])


def test_equal_depth_earlier_primitive_wins():
    clip = np.array([[[-1, -1, 0.2, 1], [1, -1, 0.2, 1], [0, 1, 0.2, 1]]] * 3, dtype=np.float32)
    tris = _window_triangles(clip, (16, 16))
    vis = VisibilityBuffer((16, 16), DEPTH_MAX)
    plane = raster.planes(tris.window, tris.window[..., 2:3])
    for f in raster.rasterize(tris, (16, 16)):
        z = raster.evaluate_planes(plane, f.triangle, f.x, f.y)[:, 0]
        vis.depth_test(DepthState(test=True), f.y * 16 + f.x, depth_to_fixed(z), f.triangle)
    _, primitives, _ = vis.winners()
    assert len(primitives) > 50 and (primitives == 0).all()


def test_scanline_barycentrics_equal_edge_function_ones():
    rng = np.random.default_rng(8)
    clip = random_triangles(rng, 40)
    tris = _window_triangles(clip, SIZE)
    for f in raster.rasterize(tris, SIZE):
        sel = slice(0, len(f.triangle), 7)
        bary = raster.barycentrics(tris, f.triangle[sel], f.x[sel], f.y[sel])
        for t, x, y, expected in zip(f.triangle[sel], f.x[sel], f.y[sel], bary):
            corners = np.stack([tris.X[t], tris.Y[t]], axis=1) / 256.0
            got = textbook.scanline_barycentrics(*corners, (x, y))
            assert np.allclose(got, expected, atol=1e-9)


def test_plane_interpolation_equals_barycentric_formula():
    rng = np.random.default_rng(6)
    clip = random_triangles(rng, 50, spread=0.95, w_range=(0.4, 3.0))
    tris = _window_triangles(clip, SIZE)
    values = rng.uniform(-2, 2, (len(tris), 3, 4)).astype(np.float32)
    w = clip[tris.index, :, 3]
    for perspective in (True, False):
        planes = interpolation.setup(tris.window, values, w, perspective)
        for f in raster.rasterize(tris, SIZE):
            fast = planes.at(f.triangle, f.x, f.y)
            # the textbook formula, with the seed's area-ratio barycentrics of the same (unsnapped) vertices
            p = tris.window[f.triangle, :, :2].astype(np.float64)
            P = np.stack([f.x + 0.5, f.y + 0.5], axis=1)

            def area(a, b, c):
                return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])

            total = area(p[:, 0], p[:, 1], p[:, 2])
            bary = np.stack([area(P, p[:, 1], p[:, 2]), area(p[:, 0], P, p[:, 2]), area(p[:, 0], p[:, 1], P)], 1) / total[:, None]
            slow = interpolation.interpolate(bary, values[f.triangle], w[f.triangle], perspective)
            assert np.abs(fast - slow).max() < 1e-4


def test_object_space_backface_test_agrees_with_window_winding():
    from glpipe import camera
    from glpipe.meshes import icosphere, torus
    from glpipe.scene import Camera

    for mesh in (icosphere(3), torus()):
        cam = Camera(eye=(1.5, 2.0, 3.0))
        view, proj = camera.camera_matrices(cam, (64, 64))
        clip = (np.concatenate([mesh.positions, np.ones((len(mesh.positions), 1))], 1) @ (proj @ view).T)
        window = raster.viewport_transform(clip.astype(np.float32), Viewport(0, 0, 64, 64))[mesh.faces]
        area = ((window[:, 1, 0] - window[:, 0, 0]) * (window[:, 2, 1] - window[:, 0, 1])
                - (window[:, 2, 0] - window[:, 0, 0]) * (window[:, 1, 1] - window[:, 0, 1]))
        object_space = textbook.back_facing_object_space(mesh.positions, mesh.faces, cam.eye)
        decided = np.abs(area) > 1e-3  # faces seen edge-on are a coin toss for either test
        assert np.array_equal(object_space[decided], (area <= 0)[decided])
        assert 0.3 < object_space.mean() < 0.7


coordinate = st.one_of(st.floats(-3, 3, width=32), st.sampled_from([0.0, 1.0, -1.0, 1e30, -1e30, float("nan"),
                                                                     float("inf"), -float("inf"), 1e-30]))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.lists(st.tuples(coordinate, coordinate, coordinate, st.one_of(st.floats(-2, 3, width=32), coordinate)),
                         min_size=3, max_size=3), min_size=1, max_size=12))
def test_any_triangle_soup_is_safe_and_deterministic(soup):
    clip = np.array(soup, dtype=np.float32)
    with np.errstate(all="ignore"):
        first = cpu_coverage(clip, (16, 12))
        second = cpu_coverage(clip, (16, 12))
    assert np.array_equal(first, second)
    bad = ~np.isfinite(clip).all(axis=(1, 2))
    assert not first[bad].any()


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_random_soup_equals_gpu(gl, seed):
    rng = np.random.default_rng(seed)
    clip = random_triangles(rng, 8, spread=float(rng.choice([0.9, 1.5])), w_range=(0.5, 2.0))
    degenerate = rng.random(8) < 0.25
    clip[degenerate, 2] = clip[degenerate, 0] + rng.random() * (clip[degenerate, 1] - clip[degenerate, 0])
    gpu, cpu = gpu_coverage(gl.ctx, clip, (32, 24)), cpu_coverage(clip, (32, 24))
    assert (gpu != cpu).sum() == 0


def test_large_triangles_row_spans_equal_every_pixel_tested():
    """Triangles too large for the grids are rasterized as solved row spans: the same pixels as
    testing the three edge functions at every pixel of the viewport (horizontal edges too)."""
    size = (160, 120)
    rng = np.random.default_rng(5)
    clip = random_triangles(rng, 40, spread=1.2)
    clip[:10, 1, 1] = clip[:10, 0, 1]      # a horizontal edge, above or below the triangle
    clip[10:20, 2, 0] = clip[10:20, 1, 0]  # a vertical edge
    tris = _window_triangles(clip, size)
    x0, x1, y0, y1 = raster.bounding_boxes(tris, size)
    assert (np.maximum(x1 - x0, y1 - y0) + 1 > max(raster.GRID_SIDES)).sum() > 30
    spans = np.zeros((len(tris), size[1], size[0]), dtype=bool)
    for f in raster.rasterize(tris, size):
        assert not spans[f.triangle, f.y, f.x].any()  # each pixel once
        spans[f.triangle, f.y, f.x] = True
    A, B, C = raster.edge_coefficients(tris)
    j, i = np.mgrid[0:size[1], 0:size[0]]
    tested = np.ones_like(spans)
    for k in range(3):
        tested &= A[:, k, None, None] * i + B[:, k, None, None] * j + C[:, k, None, None] >= 0
    assert spans.sum() > 50_000 and np.array_equal(spans, tested)


@pytest.mark.parametrize("perspective", [True, False])
@pytest.mark.parametrize("cull", [False, True])
def test_indexed_triangles_equal_their_corners_unrolled(perspective, cull):
    """The pipeline keeps triangles as indices of shared vertices up to triangle setup (clip
    codes, the viewport transform, snapping and 1/w once per vertex); every stage gives what it
    gives the same triangles with each corner a vertex of its own: kept triangles and their
    order, new vertices of clipped ones, snapped positions, planes."""
    from glpipe.cpu import clipping

    rng = np.random.default_rng(31)
    n, m = 300, 900
    clip = np.zeros((n, 4), np.float32)
    clip[:, :3] = rng.uniform(-1.6, 1.6, (n, 3))  # a third of them outside a plane or two
    clip *= rng.uniform(0.3, 3.0, (n, 1)).astype(np.float32)
    clip[:, 3] = np.abs(clip[:, 3]) + 0.2
    clip[:5, 3] = -1.0     # behind the eye
    clip[5:7, 0] = np.nan  # a triangle with a NaN vertex is dropped
    varyings = rng.normal(0, 3, (n, 5)).astype(np.float32)
    faces = rng.integers(0, n, (m, 3))
    faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])]
    with np.errstate(invalid="ignore"):
        c_corner, v_corner, s_corner = clipping.clip_triangles(clip[faces], varyings[faces], perspective)
    f_index, c_index, v_index, s_index = clipping.clip_indexed(faces, clip, varyings, perspective)
    assert 0 < np.count_nonzero(np.diff(s_index) == 0) and len(s_index) < len(faces), "clipped and dropped ones"
    assert np.array_equal(s_corner, s_index)
    assert c_index[f_index].tobytes() == c_corner.tobytes() and v_index[f_index].tobytes() == v_corner.tobytes()
    state = RasterState(cull_enabled=cull)
    viewport = Viewport(0, 0, *SIZE)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        w_index = raster.viewport_transform(c_index, viewport)
    w_corner = raster.viewport_transform(c_corner.reshape(-1, 4), viewport).reshape(-1, 3, 3)
    by_corner, by_index = raster.setup_triangles(w_corner, state), raster.setup_indexed(w_index, f_index, state)
    assert len(by_index) > 100
    for name in ("X", "Y", "window", "corner", "index", "area2", "front"):
        assert getattr(by_index, name).tobytes() == getattr(by_corner, name).tobytes(), name
    kept = f_index[by_index.index]
    planes_corner = interpolation.setup(by_corner.window, v_corner[by_corner.index], c_corner[by_corner.index, :, 3],
                                        perspective)
    planes_index = interpolation.setup_indexed(by_index.window, kept, v_index, c_index[:, 3], perspective)
    assert planes_index.values.tobytes() == planes_corner.values.tobytes()
    assert (planes_index.inv_w is None) == (not perspective)
    assert planes_index.inv_w is None or planes_index.inv_w.tobytes() == planes_corner.inv_w.tobytes()
