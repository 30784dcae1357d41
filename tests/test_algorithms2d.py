"""The seed's 2D algorithms in their textbook forms: lines, circles, clipping, convexity,
triangulation, scanline and flood fill, and the curve expression language."""
from __future__ import annotations

import ast
import inspect

import numpy as np
import pytest

from glpipe.cpu import clip2d, lines, polygons
from glpipe.expressions import ExpressionError, parse
from gl_harness import gpu_coverage


def test_bresenham_hand_computed():
    # ideal y = 0.4 x: 0, 0.4, 0.8, 1.2, 1.6, 2.0 -> nearest rows 0, 0, 1, 1, 2, 2
    assert bresenham_list(0, 0, 5, 2) == [(0, 0), (1, 0), (2, 1), (3, 1), (4, 2), (5, 2)]


def bresenham_list(*args):
    return [tuple(map(int, p)) for p in lines.bresenham(*args)]


@pytest.mark.parametrize("end", [(7, 3), (3, 7), (-3, 7), (-7, 3), (-7, -3), (-3, -7), (3, -7), (7, -3), (6, 0), (0, -6), (5, 5)])
def test_bresenham_all_octants_pick_the_nearest_pixel(end):
    x2, y2 = end
    points = lines.bresenham(0, 0, x2, y2)
    assert tuple(points[0]) == (0, 0) and tuple(points[-1]) == (x2, y2)
    assert len(points) == max(abs(x2), abs(y2)) + 1
    steps = np.abs(np.diff(points, axis=0))
    assert steps.max() == 1  # gapless, one pixel per step along the major axis
    major = 0 if abs(x2) >= abs(y2) else 1
    for p in points:
        t = p[major] / end[major]
        ideal = t * end[1 - major]
        assert abs(p[1 - major] - ideal) <= 0.5  # the nearest pixel to the ideal line
    # the floating DDA picks the same pixels away from exact ties
    dda = {tuple(p) for p in lines.dda(0, 0, x2, y2)}
    ties = {tuple(p) for p in points if abs(abs(p[1 - major] - p[major] / end[major] * end[1 - major]) - 0.5) < 1e-9}
    assert {tuple(p) for p in points} - ties <= dda


def test_bresenham_uses_only_integers():
    tree = ast.parse(inspect.getsource(lines.bresenham))
    for node in ast.walk(tree):
        assert not isinstance(node, ast.Div), "a division"
        if isinstance(node, ast.Constant):
            assert not isinstance(node.value, float), f"a float constant {node.value}"


def test_midpoint_circle():
    for r in (1, 5, 12):
        points = lines.midpoint_circle(0, 0, r)
        d = np.sqrt((points.astype(float) ** 2).sum(axis=1))
        assert np.abs(d - r).max() <= 0.5 + 1e-9
        assert {tuple(p) for p in points} == {(y, x) for x, y in points} == {(-x, y) for x, y in points}
        # gapless: every point has a neighbour (8-connected) on the ring
        for p in points:
            near = np.abs(points - p).max(axis=1)
            assert ((near == 1)).sum() >= 2


WINDOW = (1.0, 1.0, 5.0, 4.0)


def test_outcodes_are_the_seeds_bits():
    assert clip2d.outcode(3, 0, WINDOW) == 1 and clip2d.outcode(3, 5, WINDOW) == 2
    assert clip2d.outcode(6, 2, WINDOW) == 4 and clip2d.outcode(0, 2, WINDOW) == 8
    assert clip2d.outcode(0, 0, WINDOW) == 9 and clip2d.outcode(3, 2, WINDOW) == 0


def test_cohen_sutherland_lines():
    assert clip2d.cohen_sutherland((2, 2), (4, 3), WINDOW) == ((2.0, 2.0), (4.0, 3.0))
    assert clip2d.cohen_sutherland((0, 0), (0.5, 6), WINDOW) is None  # both left of the window
    # from (0, 2) to (6, 2): cut at x = 1 and x = 5
    assert clip2d.cohen_sutherland((0, 2), (6, 2), WINDOW) == ((1.0, 2.0), (5.0, 2.0))
    rng = np.random.default_rng(0)
    for _ in range(300):
        p, q = rng.uniform(-2, 8, 2), rng.uniform(-2, 8, 2)
        got = clip2d.cohen_sutherland(p, q, WINDOW)
        # the reference: the part of the segment whose parameter keeps it inside, sampled finely
        t = np.linspace(0, 1, 20001)
        pts = p + t[:, None] * (q - p)
        inside = (pts[:, 0] >= 1) & (pts[:, 0] <= 5) & (pts[:, 1] >= 1) & (pts[:, 1] <= 4)
        if not inside.any():
            assert got is None or np.allclose(got[0], got[1], atol=1e-3)
            continue
        assert got is not None
        a, b = pts[inside][0], pts[inside][-1]
        assert np.allclose(got[0], a, atol=1e-3) and np.allclose(got[1], b, atol=1e-3)


def convex_polygon(rng, n=8, spread=4.0):
    from scipy.spatial import ConvexHull

    points = rng.uniform(-spread, spread, (n, 2)) + np.array([3.0, 2.5])
    hull = ConvexHull(points)
    return [tuple(points[k]) for k in hull.vertices]  # counter-clockwise


def test_both_polygon_clippers_give_the_same_polygon():
    rng = np.random.default_rng(1)
    for _ in range(200):
        poly = convex_polygon(rng)
        a = clip2d.sutherland_hodgman(poly, WINDOW)
        b = clip2d.cohen_sutherland_polygon(poly, WINDOW)
        assert clip2d.same_polygon(a, b, tolerance=1e-9), (poly, a, b)


def test_convexity_by_the_seeds_definition():
    assert polygons.is_convex([(0, 0), (4, 0), (4, 3), (0, 3)])
    assert not polygons.is_convex([(0, 0), (4, 0), (2, 1), (4, 3), (0, 3)])   # a dent
    assert not polygons.is_convex([(0, 0), (4, 4), (4, 0), (0, 4)])           # a bow tie
    rng = np.random.default_rng(2)
    for _ in range(20):
        poly = np.array(convex_polygon(rng))
        assert polygons.is_convex(poly)
        # tP + (1 - t)Q stays inside for points P, Q of the polygon (the definition itself)
        centre = poly.mean(axis=0)
        for _ in range(20):
            p = centre + rng.uniform(0, 1) * (poly[rng.integers(len(poly))] - centre)
            q = centre + rng.uniform(0, 1) * (poly[rng.integers(len(poly))] - centre)
            m = 0.5 * (p + q)
            assert all(polygons._cross(poly[k - 1], poly[k], m) >= -1e-9 for k in range(len(poly)))


def spiral(turns=2.5, steps=40, width=0.35):
    t = np.linspace(0.3, turns * 2 * np.pi, steps)
    r = 1 + 0.6 * t
    outer = np.stack([r * np.cos(t), r * np.sin(t)], axis=1)
    inner = np.stack([(r - width * 2.2) * np.cos(t), (r - width * 2.2) * np.sin(t)], axis=1)
    return np.concatenate([outer, inner[::-1]]) * 4 + 48


def test_ear_clipping_a_spiral():
    poly = spiral()
    assert not polygons.is_convex(poly) and polygons.is_simple(poly)
    tris = polygons.triangulate_ear_clipping(poly)
    assert len(tris) == len(poly) - 2
    areas = [polygons.signed_area(poly[t]) for t in tris]
    assert min(areas) > 0  # every triangle counter-clockwise
    assert abs(sum(areas) - abs(polygons.signed_area(poly))) < 1e-6


def test_fan_of_a_convex_polygon():
    poly = np.array([(0, 0), (4, 0), (5, 2), (3, 4), (0, 3)], dtype=float)
    tris = polygons.triangulate_fan(poly)
    assert tris.tolist() == [[0, 1, 2], [0, 2, 3], [0, 3, 4]]


def test_self_intersecting_polygon_cannot_be_triangulated():
    with pytest.raises(Exception, match="intersects itself"):
        polygons.triangulate_ear_clipping([(0, 0), (4, 4), (4, 0), (0, 4)])


def test_even_odd_and_non_zero_differ_in_a_pentagram():
    angles = np.pi / 2 + np.arange(5) * 4 * np.pi / 5
    star = np.stack([16 + 14 * np.cos(angles), 16 + 14 * np.sin(angles)], axis=1)
    even_odd = polygons.scanline_fill(star, (32, 32), "even-odd")
    non_zero = polygons.scanline_fill(star, (32, 32), "non-zero")
    assert not even_odd[16, 16] and non_zero[16, 16]
    assert (even_odd & ~non_zero).sum() == 0 and non_zero.sum() > even_odd.sum()


def test_hand_computed_scanline_fill():
    """A rectangle from (1, 1) to (4, 3) covers the centres with 1 <= i < 4 and 1 <= j < 3."""
    mask = polygons.scanline_fill([(1, 1), (4, 1), (4, 3), (1, 3)], (6, 5))
    expected = np.zeros((5, 6), dtype=bool)
    expected[1:3, 1:4] = True
    assert np.array_equal(mask, expected)


def test_triangulation_drawn_by_gl_covers_the_scanline_fill(gl):
    """The ear-clipped spiral's triangles, drawn as GL triangles, cover exactly its scanline fill."""
    size = (96, 96)
    poly = spiral()
    tris = polygons.triangulate_ear_clipping(poly)
    clip = np.zeros((len(tris), 3, 4), dtype=np.float32)
    clip[..., 0] = poly[tris][..., 0] / size[0] * 2 - 1
    clip[..., 1] = poly[tris][..., 1] / size[1] * 2 - 1
    clip[..., 3] = 1
    drawn = gpu_coverage(gl.ctx, clip, size).any(axis=0)
    filled = polygons.scanline_fill(poly, size, "even-odd")
    assert filled.sum() > 500
    assert np.array_equal(drawn, filled)


def test_flood_fill_connectivity():
    region = np.ones((6, 6), dtype=bool)
    region[3, :3] = False
    region[:3, 3] = False  # walls round the 3x3 corner; only the diagonal step (2, 2) -> (3, 3) is open
    four = polygons.flood_fill(region, (0, 0), 4)
    eight = polygons.flood_fill(region, (0, 0), 8)
    assert four.sum() == 9 and eight.sum() == region.sum()


def test_flood_fill_a_huge_region_without_recursion():
    region = np.ones((4096, 4096), dtype=bool)
    region[2048, 1:] = False  # a wall with a door at the left edge
    filled = polygons.flood_fill(region, (4000, 10), 4)
    assert filled.sum() == region.sum()


def test_expression_language():
    e = parse("x^2 + sin(y) - max(t, 0.5) / 2")
    x, y = np.array([1.0, 2.0]), np.array([0.0, np.pi / 2])
    assert np.allclose(e.evaluate(x=x, y=y, t=1.0), x ** 2 + np.sin(y) - 0.5)
    assert e.variables == ("x", "y", "t")
    assert "(x * x)" in e.glsl and "sin(y)" in e.glsl
    for bad, fragment in [("x +", "does not parse"), ("z * 2", "unknown name 'z'"), ("__import__('os')", "unknown function"),
                          ("x.real", "attribute"), ("[x]", "list"), ("sin(x, y)", "takes 1"), ("x if y else t", "ifexp"),
                          ("lambda: 1", "lambda"), ("x ** 'a'", "only numbers"), ("x // 2", "operator not allowed"), ("", "nothing")]:
        with pytest.raises(ExpressionError) as info:
            parse(bad)
        assert fragment in str(info.value), (bad, str(info.value))


def test_expression_glsl_matches_numpy(gl, tmp_path):
    import glpipe

    e = parse("sin(3*x) * y^2 - abs(x - 0.25) + exp(-y) * min(x, y)")
    shader = tmp_path / "f.frag"
    shader.write_text("void mainImage(out vec4 o, in vec2 c) {\n    float x = c.x / iResolution.x;\n"
                      f"    float y = c.y / iResolution.y;\n    o = vec4(0.5 + 0.25 * ({e.glsl}), 0.0, 0.0, 1.0);\n}}\n")
    image = glpipe.Playground(shader, size=(16, 16)).render()
    xs = (np.arange(16) + 0.5) / 16
    ys = (16 - np.arange(16) - 0.5) / 16
    X, Y = np.meshgrid(xs, ys)
    expected = np.floor(np.clip(0.5 + 0.25 * e.evaluate(x=X, y=Y), 0, 1) * 255 + 0.5)
    assert np.abs(image[..., 0].astype(int) - expected).max() <= 1


def test_bresenham_against_gl_lines(gl, capsys):
    """GL's line rule (diamond exit) and the midpoint rule differ at ends and exact ties: compare
    with one pixel of position deviation, and report what is left."""
    from gl_harness import gpu_lines
    from glpipe.compare import channel_error

    size = (64, 48)
    rng = np.random.default_rng(4)
    segments = np.stack([rng.integers([0, 0], [64, 48], (300, 2)) for _ in range(2)], axis=1)
    gl_masks = gpu_lines(gl.ctx, segments, size)
    exact = residual = drawn = 0
    for (a, b), g in zip(segments, gl_masks):
        ours = lines.plot(lines.bresenham(a[0], a[1], b[0], b[1]), size)
        exact += (ours != g).sum()
        drawn += ours.sum()
        img = lambda m: np.repeat(m[..., None].astype(np.uint8) * 255, 4, axis=2)
        residual += (channel_error(img(ours), img(g), radius=1) > 0).sum()
    with capsys.disabled():
        print(f"\n  Bresenham vs GL_LINES, 300 lines: {exact} pixels differ exactly, {residual} after 1 px of deviation"
              f" ({drawn} drawn)")
    assert residual == 0  # every pixel of each has a neighbour within one pixel in the other
    assert exact < 0.2 * drawn
