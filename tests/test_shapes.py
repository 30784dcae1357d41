"""[[shapes]] in scene files: the seed's 2D algorithms on the CPU, their GL counterparts on the GPU."""
from __future__ import annotations

import numpy as np
import pytest

import glpipe
from glpipe.compare import compare
from glpipe.tolerances import EXACT
from conftest import SCENES, scene_from

POLYGONS = """
lights = []
[render]
size = [96, 80]
[[shapes]]
type = "polygon"
points = [[4.25, 3.5], [60, 6], [50.5, 30], [90, 40], [45, 77.75], [20, 40.5], [6, 60]]
color = [0.2, 0.6, 0.9, 1.0]
[[shapes]]
type = "polygon"
points = [[70, 50], [92, 52], [88, 76], [72, 70]]
color = [0.9, 0.5, 0.1, 1.0]
"""


def test_polygon_triangles_cover_exactly_the_scanline_fill(gpu):
    scene = scene_from(POLYGONS)
    g, c = gpu.render(scene), glpipe.render(scene, backend="cpu")
    result = compare(c.color, g.color, EXACT.replace(max_abs=1, channel=1))
    assert result.pixels_over_tol == 0, result.failures
    assert (c.color[..., 0] != 0).sum() > 2000


def test_lines_within_one_pixel_of_gl_lines(gpu):
    scene = glpipe.load_scene(SCENES / "lines_and_circles.toml")
    g, c = gpu.render(scene), glpipe.render(scene, backend="cpu")
    strict = compare(c.color, g.color, EXACT)
    deviating = compare(c.color, g.color, EXACT.replace(radius=1, max_abs=1, channel=1))
    assert strict.pixels_over_tol > 0            # the two line rules do differ ...
    assert deviating.pixels_over_tol == 0       # ... but never by more than a pixel


def test_bresenham_pixels_in_the_scene():
    scene = scene_from('lights = []\n[render]\nsize = [8, 4]\n[[shapes]]\ntype = "line"\npoints = [[0, 0], [5, 2]]\n')
    frame = glpipe.render(scene, backend="cpu")
    lit = {(int(x), int(3 - y)) for y, x in zip(*np.nonzero(frame.color[..., 0]))}  # back to y-up rows
    assert lit == {(0, 0), (1, 0), (2, 1), (3, 1), (4, 2), (5, 2)}


@pytest.mark.parametrize("text,fragment", [
    ('type = "polygon"\npoints = [[0, 0], [4, 0]]', "at least 3 points"),
    ('type = "polygon"\npoints = [[0, 0], [2, 2], [4, 4]]', "a polygon with an area"),
    ('type = "line"\npoints = [[0, 0], [4, 4], [5, 5]]', "exactly 2 points"),
    ('type = "line"\npoints = [[0, 0.5], [4, 4]]', "whole pixel coordinates"),
    ('type = "curve"\nexpression = "x^2 + z"', "unknown name 'z'"),
    ('type = "curve"\nexpression = "x^2 +"', "does not parse"),
    ('type = "curve"\nexpression = "__import__(1)"', "unknown function"),
    ('type = "spline"', '"line" | "polyline"'),
    ('points = [[0, 0], [1, 1]]', "shape type"),
    ('type = "explicit"\nexpression = "y + 1"', "unknown name 'y'"),
    ('type = "parametric"\nexpression_x = "cos(t)"\nexpression_y = "sin(x)"', "shapes[1].expression_y"),
    ('type = "parametric"\nexpression_x = "t"\nexpression_y = "t"\nt_range = [1.0, 0.0]', "t1 > t0"),
])
def test_malformed_shapes_name_the_shape(tmp_path, text, fragment):
    (tmp_path / "s.toml").write_text(f"[[shapes]]\ntype = \"circle\"\n[[shapes]]\n{text}\n")
    with pytest.raises(glpipe.SceneError) as info:
        glpipe.load_scene(tmp_path / "s.toml")
    message = str(info.value)
    assert "shapes[1]" in message and fragment in message, message


CLIPPED = """
lights = []
[render]
size = [64, 48]
[clip]
window = [10, 8, 50, 40]
algorithm = "{algorithm}"
[[shapes]]
type = "polygon"
points = [[0, 20], [30, 0], [60, 22], [40, 47.5], [5, 45]]
color = [0.9, 0.7, 0.2, 1.0]
[[shapes]]
type = "line"
points = [[0, 0], [63, 47]]
color = [0.2, 1.0, 0.4, 1.0]
"""


def test_clipping_to_the_window(gpu):
    sh = scene_from(CLIPPED.format(algorithm="sutherland-hodgman"))
    cs = scene_from(CLIPPED.format(algorithm="cohen-sutherland"))
    a, b = glpipe.render(sh, backend="cpu"), glpipe.render(cs, backend="cpu")
    assert np.array_equal(a.color, b.color)  # both polygon clippers give the same polygon
    drawn = a.color[..., :3].max(axis=2) > 0
    rows, cols = np.nonzero(drawn)
    # inside the window only: columns 10..49, window rows 8..39 (image rows are top first)
    assert cols.min() >= 10 and cols.max() <= 49 and (48 - 1 - rows).min() >= 8 and (48 - 1 - rows).max() <= 39
    g = gpu.render(sh)
    assert compare(a.color, g.color, EXACT.replace(radius=1, channel=1, max_abs=1)).passed
    # the polygon alone: clipped by Sutherland-Hodgman here, by the scissor there, the same pixels
    polygon = scene_from(CLIPPED.format(algorithm="sutherland-hodgman").split("[[shapes]]\ntype = \"line\"")[0])
    assert len(polygon.shapes) == 1
    covered = lambda f: f.color[..., :3].max(axis=2) > 0  # (0.7 * 255 is a rounding tie: compare coverage)
    assert np.array_equal(covered(glpipe.render(polygon, backend="cpu")), covered(gpu.render(polygon)))


def test_partition_colours_follow_the_sign_of_F(gpu):
    scene = scene_from("""
lights = []
[render]
size = [40, 40]
[[shapes]]
type = "partition"
expression = "x^2 + y^2 - 1"
view = [-2.0, -2.0, 2.0, 2.0]
color = [1.0, 1.0, 1.0, 1.0]
positive_color = [1.0, 0.0, 0.0, 1.0]
negative_color = [0.0, 0.0, 1.0, 1.0]
""")
    for frame in (gpu.render(scene), glpipe.render(scene, backend="cpu")):
        img = frame.color
        assert tuple(img[20, 20, :3]) == (0, 0, 255)     # F(0, 0) < 0
        assert tuple(img[1, 1, :3]) == (255, 0, 0)        # a corner: F > 0
        white = (img[..., :3] == 255).all(axis=2)
        j, i = np.nonzero(white)
        r = np.hypot((i + 0.5) / 10 - 2, (39 - j + 0.5) / 10 - 2)
        assert white.sum() > 40 and np.abs(r - 1).max() < 0.15


@pytest.mark.parametrize("text,fragment", [
    ("window = [0.5, 0, 10, 10]", "whole pixels"),
    ("window = [10, 0, 5, 10]", "xmax > xmin"),
    ('window = [0, 0, 10, 10]\nalgorithm = "liang-barsky"', '"sutherland-hodgman" | "cohen-sutherland"'),
])
def test_bad_clip_window(tmp_path, text, fragment):
    (tmp_path / "s.toml").write_text(f"[clip]\n{text}\n")
    with pytest.raises(glpipe.SceneError) as info:
        glpipe.load_scene(tmp_path / "s.toml")
    assert "clip." in str(info.value) and fragment in str(info.value)


def test_explicit_and_parametric_shapes_follow_their_formulas():
    scene = scene_from("""
lights = []
[render]
size = [64, 64]
[[shapes]]
type = "explicit"
expression = "0.5 * x"
view = [-2.0, -2.0, 2.0, 2.0]
[[shapes]]
type = "parametric"
expression_x = "1.5 * cos(t)"
expression_y = "1.5 * sin(t)"
t_range = [0.0, 6.2832]
view = [-2.0, -2.0, 2.0, 2.0]
color = [1.0, 0.0, 0.0, 1.0]
""")
    img = glpipe.render(scene, backend="cpu").color
    white = (img[..., :3] == 255).all(axis=2)
    red = (img[..., 0] == 255) & (img[..., 1] == 0)
    j, i = np.nonzero(white)
    x, y = (i + 0.5) / 16 - 2, (63 - j + 0.5) / 16 - 2
    # a pixel per column on y = x / 2 (where the circle, drawn after, crosses it, the circle's)
    assert (white | red).any(axis=0).sum() == 64 and np.abs(y - 0.5 * x).max() < 2 / 16
    j, i = np.nonzero(red)
    r = np.hypot((i + 0.5) / 16 - 2, (63 - j + 0.5) / 16 - 2)
    assert red.sum() > 60 and np.abs(r - 1.5).max() < 1.5 / 16


def test_implicit_curve_by_distance(gpu):
    """method = "distance": |F| / |grad F| below half a pixel, on both backends."""
    scene = scene_from("""
lights = []
[render]
size = [64, 64]
[[shapes]]
type = "curve"
method = "distance"
expression = "x^2 + y^2 - 1"
view = [-2.0, -2.0, 2.0, 2.0]
""")
    g, c = gpu.render(scene), glpipe.render(scene, backend="cpu")
    for frame in (g, c):
        on = frame.color[..., 0] == 255
        j, i = np.nonzero(on)
        r = np.hypot((i + 0.5) / 16 - 2, (63 - j + 0.5) / 16 - 2)
        # |F| / |grad F| = |r^2 - 1| / 2r is the distance to first order: within half a pixel of r = 1
        assert on.sum() > 60 and np.abs(r - 1).max() < 0.6 / 16
    assert compare(c.color, g.color, EXACT.replace(radius=1, channel=1, max_abs=1)).pixels_over_tol == 0


@pytest.mark.parametrize("fill", ["even-odd", "non-zero"])
def test_self_intersecting_polygon_fill_rules(gpu, fill):
    """A pentagram: the reference's scanline fill and the GPU's winding numbers (a triangle fan
    counted into a float texture) give the same pixels, and the rules differ in the middle."""
    angles = np.pi / 2 + np.arange(5) * 4 * np.pi / 5
    star = np.stack([40 + 34 * np.cos(angles), 40 + 34 * np.sin(angles)], axis=1)
    points = ", ".join(f"[{x:.4f}, {y:.4f}]" for x, y in star)
    scene = scene_from(f'lights = []\n[render]\nsize = [80, 80]\n[[shapes]]\ntype = "polygon"\nfill = "{fill}"\n'
                       f'points = [{points}]\ncolor = [1.0, 1.0, 1.0, 1.0]\n')
    g, c = gpu.render(scene), glpipe.render(scene, backend="cpu")
    assert np.array_equal(g.color, c.color)
    centre_filled = c.color[40, 40, 0] == 255
    assert centre_filled == (fill == "non-zero")
    assert (c.color[..., 0] == 255).sum() > 800
