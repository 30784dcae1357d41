"""The causes benchmarks/fuzz_scenes.py found (issue 13), one test each: expected values come from
the equations (the camera's own basis, the line and curve formulas), not from the code's output."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import glpipe
from glpipe import camera
from glpipe.compare import compare
from glpipe.errors import SceneError
from glpipe.scene import Camera, parse_scene
from glpipe.tolerances import DEFAULT
from conftest import ROOT, run_cli, scene_from


# --- the skybox with far / near >= 1e8 ---------------------------------------------------------------


def _basis(eye, target, up):
    f = np.subtract(target, eye) / np.linalg.norm(np.subtract(target, eye))
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    return s, np.cross(s, f), f


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
@pytest.mark.parametrize("ratio", [1e2, 1e8, 1e12, 1e20])
def test_sky_rays_do_not_depend_on_far_over_near(projection, ratio):
    eye, target, up, size = (1.0, 2.0, 3.0), (0.2, -0.1, 0.4), (0.0, 1.0, 0.0), (80, 60)
    near = 0.05
    cam = Camera(eye=eye, target=target, up=up, fov_y=50.0, near=near, far=near * ratio, projection=projection,
                 ortho_height=3.0)
    m = camera.sky_matrix(cam, size)
    assert m.dtype == np.float32 and np.isfinite(m).all()
    side, upward, forward = _basis(eye, target, up)
    for x, y in [(-1.0, -1.0), (0.3, 0.7), (1.0, -0.2), (0.0, 0.0)]:
        p = m.astype(np.float64) @ np.array([x, y, 1.0, 1.0])
        assert p[3] > 0
        got = p[:3] / p[3]
        if projection == "perspective":
            t = math.tan(math.radians(50.0) / 2)
            want = forward + x * t * (80 / 60) * side + y * t * upward  # the ray through (x, y)
        else:
            want = near * ratio * forward + x * 1.5 * (80 / 60) * side + y * 1.5 * upward  # the far-plane point
        cos = got @ want / np.linalg.norm(got) / np.linalg.norm(want)
        assert cos > 1 - 1e-6, (x, y, cos)


SKY = """
lights = []
[render]
size = [64, 48]
[camera]
eye = [0.0, 0.0, 3.0]
target = [0.6, 0.3, 0.0]
near = 0.01
far = {far}
[environment]
cubemap = "debug_faces"
"""


def test_skybox_with_a_far_out_far_plane(gpu):
    """The sky is the same picture whatever far / near is (the rays do not depend on it)."""
    normal = scene_from(SKY.format(far=1.0))
    far_out = scene_from(SKY.format(far=1e8))
    want = glpipe.render(normal, backend="cpu").color
    assert want[..., :3].std() > 10  # not flat
    for frame in (gpu.render(far_out), glpipe.render(far_out, backend="cpu")):
        assert compare(want, frame.color, DEFAULT).passed


# --- [clip] windows on lines ----------------------------------------------------------------------------


def _line_pixels(x1, y1, x2, y2):
    """The pixels of a line from its equation: one per step along the major axis, the other
    coordinate rounded (an odd major-axis length prime to the
    minor one has no rounding ties)."""
    steep = abs(y2 - y1) > abs(x2 - x1)
    if steep:
        return {(x, y) for y, x in _line_pixels(y1, x1, y2, x2)}
    out = set()
    for x in range(min(x1, x2), max(x1, x2) + 1):
        y = y1 + (y2 - y1) * (x - x1) / (x2 - x1)
        assert abs(y - math.floor(y) - 0.5) > 1e-9  # no tie
        out.add((x, math.floor(y + 0.5)))
    return out


CLIPPED_LINE = """
lights = []
[render]
size = [96, 72]
[[shapes]]
type = "line"
points = [{a}, {b}]
algorithm = "{algorithm}"
[clip]
window = {window}
[compare]
radius = 1
"""


@pytest.mark.parametrize("algorithm", ["bresenham", "dda"])
@pytest.mark.parametrize("a, b, window", [
    ((-61, -7), (150, 90), (10, 5, 70, 50)),     # both ends far outside: clipping moved this one ~25 px
    ((3, 70), (92, 2), (30, 20, 80, 60)),
    ((5, -40), (40, 111), (0, 10, 96, 60)),      # steep
])
def test_clipped_line_keeps_the_unclipped_lines_pixels(gpu, algorithm, a, b, window):
    scene = scene_from(CLIPPED_LINE.format(a=list(a), b=list(b), algorithm=algorithm, window=list(window)))
    cpu = glpipe.render(scene, backend="cpu").color
    drawn = {(int(i), 71 - int(j)) for j, i in zip(*np.nonzero(cpu[..., 0] > 0))}
    xmin, ymin, xmax, ymax = window
    want = {(x, y) for x, y in _line_pixels(*a, *b) if xmin <= x < xmax and ymin <= y < ymax}
    assert want and drawn == want
    g = gpu.render(scene).color
    assert compare(cpu, g, DEFAULT.replace(**dict(scene.compare))).passed


# --- explicit curves at a pole --------------------------------------------------------------------------

POLE = """
lights = []
[render]
size = [64, 48]
[[shapes]]
type = "explicit"
expression = "{expression}"
view = [-1.0, -1.1, 1.0, 1.1]
[compare]
radius = 1
"""


@pytest.mark.parametrize("expression, pole", [("1 / x", 0.0), ("1 / (x - 0.0123)", 0.0123), ("tan(3 * x)", math.pi / 6)])
def test_explicit_curve_breaks_at_a_pole(gpu, expression, pole):
    scene = scene_from(POLE.format(expression=expression))
    f = {"1 / x": lambda x: 1 / x, "1 / (x - 0.0123)": lambda x: 1 / (x - 0.0123), "tan(3 * x)": lambda x: math.tan(3 * x)}[expression]
    column = int((pole + 1) * 32)  # the column the pole lies in (or on the right edge of)
    cpu = glpipe.render(scene, backend="cpu").color[..., 0] > 0
    g = gpu.render(scene).color[..., 0] > 0
    # the curve near the pole is far above and below the image: nothing there on either backend
    near = slice(column - 1, column + 2)
    assert not cpu[:, near].any() and not g[:, near].any()
    # elsewhere each column holds the rows between the curve's heights at its edges (the image's
    # corner, y = -1 at x = -1 for 1 / x, is on row 0's lower edge: not drawn by either)
    for i in (2, 20, column - 4, column + 5, 60):
        y0, y1 = ((f(-1 + k / 32) + 1.1) / 2.2 * 48 for k in (i, i + 1))
        low, high = sorted((y0, y1))  # the rows [low, high) crosses
        rows = {r for r in range(48) if math.floor(low) <= r < high}
        assert {47 - j for j in np.flatnonzero(cpu[:, i])} == rows
    assert compare(glpipe.render(scene, backend="cpu").color, gpu.render(scene).color,
                   DEFAULT.replace(**dict(scene.compare))).passed


def test_explicit_columns_tell_a_pole_from_a_steep_curve():
    from glpipe.expressions import parse
    from glpipe.shapes import explicit_columns

    view, size = (-1.0, -1.0, 1.0, 1.0), (64, 48)
    for text, broken in [("1 / (x - 0.0123)", [32]), ("1 / x", [31, 32]), ("1 / x^2", [31, 32]),
                         ("200 * x", []), ("sin(40 * x) * 5", []), ("abs(x) * 30 - 2", [])]:
        _, got = explicit_columns(parse(text, allowed=("x",)), view, size)
        assert list(np.flatnonzero(got)) == broken, text


# --- extreme zoom ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("key, value", [("fov_y", 1e-7), ("ortho_height", 1e-9), ("ortho_height", 1e31)])
def test_views_float32_cannot_hold_are_refused(tmp_path, key, value):
    path = tmp_path / "zoom.toml"
    path.write_text(f'[camera]\nprojection = "orthographic"\n{key} = {value!r}\n')
    result = run_cli("render", str(path), "-o", str(tmp_path / "out.png"))
    assert result.returncode == 2
    line = result.stderr.strip()
    assert "\n" not in line and f"zoom.toml:3: camera.{key}: expected a number" in line


def test_the_narrowest_views_allowed_agree(gpu):
    """At the bounds both backends still draw the same edge: a box's, at the centre of the view."""
    for key, value, eye in (("fov_y", 0.011, 0.0), ("ortho_height", 1e-3, 0.5)):
        projection = "perspective" if key == "fov_y" else "orthographic"
        scene = scene_from(f"""
[render]
size = [64, 48]
[camera]
eye = [{eye}, 0.0, 3.0]
target = [0.5, 0.0, 0.5]
projection = "{projection}"
{key} = {value}
[[objects]]
mesh = "box"
[objects.material]
texture = "checker"
""")
        g, c = gpu.render(scene), glpipe.render(scene, backend="cpu")
        assert 0.3 < (g.depth < 1).mean() < 0.7
        assert compare(c, g, DEFAULT).passed


# --- gl attenuation with kc = 0 -------------------------------------------------------------------------


@pytest.mark.parametrize("coefficients", [[0.0, 0.0, 0.0], [0.0, 1.0, 0.5], [1.0, -0.5, 0.0]])
def test_gl_attenuation_must_stay_positive(coefficients):
    text = f'[lighting]\nattenuation = "gl"\nattenuation_coefficients = {coefficients}\n'
    with pytest.raises(SceneError) as info:
        parse_scene(text, "att.toml")
    assert str(info.value).startswith("att.toml:3: lighting.attenuation_coefficients: expected")


def test_gl_attenuation_at_the_light_itself(gpu):
    """A point light on the surface (d = 0): 1 / kc there, finite, the same on both backends."""
    scene = scene_from("""
[render]
size = [48, 40]
[lighting]
attenuation = "gl"
attenuation_coefficients = [1e-6, 0.0, 1.0]
[[lights]]
position = [0.0, 0.0, 1.0]
[[objects]]
mesh = "plane"
params = { size = [3.0, 3.0] }
""")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = glpipe.render(scene, backend="cpu")
    assert compare(c, gpu.render(scene), DEFAULT).passed


def test_a_dynamic_cube_maps_face_camera_keeps_its_near_plane_at_a_thousandth(gpu):
    """Found by the fuzzer: near = 1e-9 and a plane through a mirror's centre. The face cameras
    see it edge-on; with w ~ 1e-9 at the clipped vertices, float32 left the CPU drawing 7,730
    pixels of it in one face and the GPU none. The faces now see from 1e-3 on (the frame keeps
    its own near plane), and both backends agree within the spec."""
    from glpipe.compare import compare
    from glpipe.environment import FACE_NEAR_MIN, face_scenes
    from glpipe.validate import spec_reference, subpixel_bits

    scene = glpipe.load_scene(ROOT / "tests" / "fuzz_found" / "edge_on_near.toml")
    assert scene.camera.near == 1e-9
    assert all(face.camera.near == FACE_NEAR_MIN for face in face_scenes(scene, 1))
    tested = gpu.render(scene)
    reference, spec = spec_reference(scene, tested, subpixel_bits())
    assert compare(reference, tested, spec=spec).passed


def test_helper_pixels_beyond_a_triangles_horizon_print_no_warning():
    """Found by the fuzzer: a quad's helper pixels beyond the horizon of a triangle seen towards
    it have 1/w <= 0, so their texture-coordinate derivatives are infinite; the reference said so
    in RuntimeWarnings during compare (the numpy path; the kernels never warned)."""
    from glpipe.cpu import kernels

    scene = glpipe.load_scene(ROOT / "tests" / "fuzz_found" / "horizon_helpers.toml")
    before = kernels.use(False)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            frame = glpipe.render(scene, backend="cpu")
    finally:
        kernels.use(before)
    assert (frame.depth < 1).any()
