"""The compiled kernels (glpipe/cpu/kernels.py) and the numpy stages they stand for give the
same bytes: whole scenes rendered both ways, and each kernel against its twin on inputs chosen
to reach the edge cases (NaN, infinities, zeros, every wrap mode, odd texture sizes)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import glpipe
from glpipe.cpu import kernels

pytest.importorskip("numba")
# the edge cases feed NaN and infinities to the numpy stages on purpose
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenes"


@pytest.fixture
def numpy_only():
    """A function that calls its argument with the kernels off (the numpy stages), then on again."""
    before = kernels.use(True)
    assert kernels.enabled(), "numba is installed, so the kernels must be on"

    def without_kernels(function, *args, **kwargs):
        kernels.use(False)
        try:
            return function(*args, **kwargs)
        finally:
            kernels.use(True)

    yield without_kernels
    kernels.use(before)


# every kind of fragment work: Phong, Gouraud and flat; point lights with each attenuation;
# Blinn; mipmaps, wrap modes, NPOT minification, bump and specular maps; affine interpolation;
# blending, the A-buffer, cube maps, solid and volume textures, clipping at the near plane
SHIPPED = ["phong_sphere", "attenuation", "eight_lights", "texture_perspective", "texture_affine", "texture_wrap",
           "bump_sphere", "transparency", "abuffer", "mirror_sky", "solid_textures", "volume_box", "checker_repeat"]
VALIDATION = sorted(p.stem for p in (SCENES / "validation").glob("*.toml"))


def _scenes():
    for name in SHIPPED:
        yield name, glpipe.load_scene(SCENES / f"{name}.toml").with_size((96, 72))
    for name in VALIDATION:
        yield "validation/" + name, glpipe.load_scene(SCENES / "validation" / f"{name}.toml")


@pytest.mark.parametrize("name,scene", list(_scenes()), ids=lambda v: v if isinstance(v, str) else "")
def test_scene_renders_the_same_bytes_with_and_without_kernels(name, scene, numpy_only):
    fast = glpipe.render(scene, backend="cpu", ids=True)
    slow = numpy_only(glpipe.render, scene, backend="cpu", ids=True)
    assert np.count_nonzero(fast.color != fast.color[0, 0]) > 0, "the scene draws something"
    assert fast.color.tobytes() == slow.color.tobytes()
    assert fast.depth.tobytes() == slow.depth.tobytes()
    assert (fast.ids is None and slow.ids is None) or fast.ids.tobytes() == slow.ids.tobytes()


def _awkward_floats(rng, n):
    """float32 values with NaN, infinities, signed zeros, tiny and huge magnitudes mixed in."""
    v = rng.normal(0, 1, n).astype(np.float32)
    specials = np.array([np.nan, np.inf, -np.inf, 0.0, -0.0, 1e-40, -1e-40, 1e30, -1e30, 0.5, 1.0], np.float32)
    v[rng.integers(0, n, n // 10)] = rng.choice(specials, n // 10)
    return v


def test_float_to_unorm8_kernel_equals_numpy(numpy_only):
    from glpipe.cpu.state import float_to_unorm8

    rng = np.random.default_rng(1)
    c = np.concatenate([_awkward_floats(rng, 4000), (np.arange(256, dtype=np.float32) + 0.5) / 255,
                        rng.random(4000, dtype=np.float32) * 1.2 - 0.1]).reshape(-1, 4)
    assert np.array_equal(float_to_unorm8(c), numpy_only(float_to_unorm8, c))


def test_normalize_kernel_equals_numpy(numpy_only):
    from glpipe.cpu.shading import normalize

    rng = np.random.default_rng(2)
    v = _awkward_floats(rng, 3000).reshape(-1, 3)
    v[:5] = 0.0  # a zero vector normalizes to NaN in both
    fast, slow = normalize(v), numpy_only(normalize, v)
    assert np.isnan(fast[:5]).all()
    assert fast.tobytes() == slow.tobytes()


@pytest.mark.parametrize("blinn", [False, True])
@pytest.mark.parametrize("attenuation", ["none", "inverse_square", "seed", "gl"])
def test_illuminate_kernel_equals_numpy(attenuation, blinn, numpy_only):
    from glpipe.cpu.shading import illuminate, normalize
    from glpipe.lighting import ATTENUATION_IDS, LightArrays, MaterialTerms

    rng = np.random.default_rng(3)
    n = 5000
    P = rng.normal(0, 2, (n, 3)).astype(np.float32)
    N = numpy_only(normalize, rng.normal(0, 1, (n, 3)).astype(np.float32))
    vectors = np.zeros((8, 4), np.float32)
    vectors[:3, :3] = rng.normal(0, 3, (3, 3))
    vectors[0, :3] /= np.linalg.norm(vectors[0, :3])
    vectors[1:3, 3] = 1.0  # one directional and two point lights
    vectors[2, :3] = P[7]  # a light exactly at a shaded point: d = 0
    lights = LightArrays(3, 0b110, vectors, None, None, ATTENUATION_IDS[attenuation],
                         np.array([1.0, 0.3, 0.05], np.float32), blinn)
    terms = MaterialTerms(rng.random(3, dtype=np.float32), rng.random((8, 3), dtype=np.float32),
                          rng.random((8, 3), dtype=np.float32))
    eye = np.array([0.5, 1.0, 4.0], np.float32)
    fast = illuminate(P, N, eye, lights, terms, 24.0)
    slow = numpy_only(illuminate, P, N, eye, lights, terms, 24.0)
    assert np.count_nonzero(fast[1] > 0) > n // 10, "some highlights"
    for a, b in zip(fast, slow):
        assert a.dtype == b.dtype == np.float32 and a.tobytes() == b.tobytes()


def _texture(rng, width, height, levels=True):
    from glpipe.textures import Texture

    image = rng.integers(0, 256, (height, width, 4), dtype=np.uint8)
    pyramid = [image]
    while levels and max(pyramid[-1].shape[:2]) > 1:
        h, w = pyramid[-1].shape[:2]
        pyramid.append(rng.integers(0, 256, (max(1, h // 2), max(1, w // 2), 4), dtype=np.uint8))
    return Texture(tuple(pyramid), "test")


@pytest.mark.parametrize("wrap", ["repeat", "clamp", "mirror"])
@pytest.mark.parametrize("size", [(8, 4), (7, 5)])
def test_texture_filters_kernel_equal_numpy(wrap, size, numpy_only):
    from glpipe.cpu.texture import Sampler, bilinear8, level_of_detail, sample

    rng = np.random.default_rng(4)
    texture = _texture(rng, *size)
    n = 6000
    st = (rng.random((n, 2)) * 3 - 1).astype(np.float32)
    st[:40] = np.array([np.nan, np.inf, -np.inf, 0.0, 1e20], np.float32)[rng.integers(0, 5, (40, 2))]
    assert np.array_equal(bilinear8(texture, 0, st, wrap), numpy_only(bilinear8, texture, 0, st, wrap))
    dx = (rng.normal(0, 1, (n, 2)) * np.exp2(rng.uniform(-8, 2, (n, 1)))).astype(np.float32)
    dy = (rng.normal(0, 1, (n, 2)) * np.exp2(rng.uniform(-8, 2, (n, 1)))).astype(np.float32)
    dx[:30] = np.array([np.nan, np.inf, 0.0], np.float32)[rng.integers(0, 3, (30, 2))]
    lod = level_of_detail(texture, dx, dy)
    assert lod.tobytes() == numpy_only(level_of_detail, texture, dx, dy).tobytes()
    assert np.isinf(lod).any() and (lod > 0).sum() > n // 4
    lod[:10] = np.nan  # a lambda of NaN samples level 0
    lod[10:20] = np.float32(1e30)
    sampler = Sampler(texture, "mipmap", wrap)
    assert sample(sampler, st, lod).tobytes() == numpy_only(sample, sampler, st, lod).tobytes()


def test_interpolation_kernels_equal_numpy(numpy_only):
    from glpipe.cpu import interpolation, raster
    from glpipe.cpu.state import RasterState

    rng = np.random.default_rng(5)
    m = 400
    window = np.concatenate([rng.uniform(-10, 80, (m, 3, 2)), rng.uniform(0, 1, (m, 3, 1))], axis=2).astype(np.float32)
    tris = raster.setup_triangles(window, RasterState())
    values = rng.normal(0, 5, (len(tris), 3, 4)).astype(np.float32)
    w = rng.uniform(0.1, 20, (len(tris), 3)).astype(np.float32)
    frags = list(raster.rasterize(tris, (64, 48)))
    tri, x, y = (np.concatenate([getattr(f, k) for f in frags]) for k in ("triangle", "x", "y"))
    assert len(tri) > 1000
    for perspective in (True, False):
        planes = interpolation.setup(tris.window, values, w, perspective)
        assert planes.at(tri, x, y).tobytes() == numpy_only(planes.at, tri, x, y).tobytes()
        cols = slice(1, 3)
        fast = planes.quad_derivatives(tri, x, y, cols)
        slow = numpy_only(planes.quad_derivatives, tri, x, y, cols)
        assert all(a.tobytes() == b.tobytes() for a, b in zip(fast, slow))
    depth = raster.planes(tris.window, tris.window[..., 2:3])
    assert raster.evaluate_planes(depth, tri, x, y).tobytes() == numpy_only(raster.evaluate_planes, depth, tri, x, y).tobytes()


@pytest.mark.parametrize("front_face", ["ccw", "cw"])
@pytest.mark.parametrize("cull", [None, "back", "front", "front_and_back"])
def test_triangle_setup_and_plane_kernels_equal_numpy(front_face, cull, numpy_only):
    """Triangle setup of shared vertices (snapped areas, facing, culling, the clockwise ones
    turned) and the plane equations, with degenerate and NaN-valued triangles among them."""
    from glpipe.cpu import raster
    from glpipe.cpu.state import RasterState

    rng = np.random.default_rng(18)
    n = 500
    window = np.concatenate([rng.uniform(-10, 80, (n, 2)), rng.uniform(0, 1, (n, 1))], axis=1).astype(np.float32)
    window[:10, :2] = np.round(window[:10, :2])
    faces = rng.integers(0, n, (3000, 3))
    faces[:50, 2] = faces[:50, 1]  # zero area
    faces[50:60] = [0, 1, 2]       # collinear after snapping? at least repeated
    window[[0, 1, 2], :2] = [[5, 5], [6, 6], [7, 7]]
    state = RasterState(front_face=front_face, cull_enabled=cull is not None, cull_face=cull or "back")
    fast, slow = raster.setup_indexed(window, faces, state), numpy_only(raster.setup_indexed, window, faces, state)
    assert 0 < len(fast) < len(faces) or cull == "front_and_back"
    for name in ("X", "Y", "window", "corner", "index", "area2", "front"):
        a, b = getattr(fast, name), getattr(slow, name)
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), name
    if not len(fast):
        return
    values = _awkward_floats(rng, len(fast) * 3 * 5).reshape(-1, 3, 5)
    for v in (values, fast.window[..., 2:3]):  # the depth plane reads a column of the window array
        assert raster.planes(fast.window, v).tobytes() == numpy_only(raster.planes, fast.window, v).tobytes()


def test_vertex_stage_kernels_equal_numpy(numpy_only):
    """mat_vec, clipping's classification of triangles (with the polygons it then clips) and the
    viewport transform: the numpy stages' bits, with NaN, infinite, zero-w and on-plane vertices."""
    from glpipe.cpu import clipping, raster
    from glpipe.cpu.programs import homogeneous, mat_vec
    from glpipe.cpu.state import Viewport

    rng = np.random.default_rng(19)
    n = 4000
    p = _awkward_floats(rng, 3 * n).reshape(n, 3)
    matrix = rng.normal(0, 2, (4, 4)).astype(np.float32)
    for m, v in ((matrix, homogeneous(p)), (matrix[:3], homogeneous(p)), (matrix[:3, :3], p),
                 (matrix[:3, :3], homogeneous(p)[:, 1:])):  # the last: columns of a wider array
        assert mat_vec(m, v).tobytes() == numpy_only(mat_vec, m, v).tobytes()
    clip = rng.normal(0, 1.5, (n, 4)).astype(np.float32)
    clip[::9, 0] = clip[::9, 3]      # on x = w
    clip[::13, 2] = -clip[::13, 3]   # on z = -w
    clip[::17, 3] = 0.0
    clip[::101, 1] = np.nan
    clip[::103, 2] = np.inf
    faces = rng.integers(0, n, (6000, 3))
    varyings = rng.normal(0, 1, (n, 3)).astype(np.float32)
    for perspective in (True, False):
        fast = clipping.clip_indexed(faces, clip, varyings, perspective)
        slow = numpy_only(clipping.clip_indexed, faces, clip, varyings, perspective)
        assert len(fast[0]) > 1000 and len(fast[1]) > n, "triangles kept and clipped"
        assert all(a.dtype == b.dtype and a.tobytes() == b.tobytes() for a, b in zip(fast, slow))
    viewport = Viewport(3, 5, 320, 240, 0.25, 0.75)
    with np.errstate(all="ignore"):
        fast = raster.viewport_transform(clip, viewport)
        slow = numpy_only(raster.viewport_transform, clip, viewport)
    assert fast.dtype == slow.dtype == np.float32 and fast.tobytes() == slow.tobytes()


def test_view_volume_outcodes_equal_the_plane_distances(numpy_only):
    """clip_triangles' direct comparisons against the view volume give the bits of
    outcodes(), which sums plane_distances, on finite coordinates (on the planes too)."""
    from glpipe.cpu import clipping

    rng = np.random.default_rng(6)
    clip = rng.normal(0, 2, (20000, 4)).astype(np.float32)
    clip[::7, 0] = clip[::7, 3]     # exactly on x = w
    clip[::11, 2] = -clip[::11, 3]  # exactly on z = -w
    clip[::13] = -0.0
    assert np.array_equal(clipping._view_volume_outcodes(clip), clipping.outcodes(clip))


def test_rasterization_kernel_covers_the_same_centres(numpy_only):
    """Boxes scanned by the kernel give the fragments of the numpy grids and spans (in another
    batch order, which no later stage depends on: the depth test keeps a minimum, blending sorts)."""
    from glpipe.cpu import raster
    from glpipe.cpu.state import RasterState

    rng = np.random.default_rng(7)
    m = 3000
    scale = np.exp2(rng.uniform(0, 8, (m, 1, 1)))  # triangles from a pixel wide to past the viewport
    centre = rng.uniform(0, 200, (m, 1, 2))
    xy = centre + rng.normal(0, 1, (m, 3, 2)) * scale
    xy[:50] = np.round(xy[:50])  # vertices on pixel corners and centres: edges through centres
    window = np.concatenate([xy, rng.uniform(0, 1, (m, 3, 1))], axis=2).astype(np.float32)
    tris = raster.setup_triangles(window, RasterState())

    def fragments():
        batches = list(raster.rasterize(tris, (200, 150)))
        f = np.stack([np.concatenate([getattr(b, k) for b in batches]) for k in ("triangle", "y", "x")])
        return f[:, np.lexsort(f[::-1])]

    fast, slow = fragments(), numpy_only(fragments)
    assert slow.shape[1] > 100000
    assert np.array_equal(fast, slow)


def test_fixed_to_depth_kernel_equals_numpy(numpy_only):
    from glpipe.cpu.state import DEPTH_MAX, fixed_to_depth

    d = np.concatenate([np.arange(0, 5000), np.arange(DEPTH_MAX - 5000, DEPTH_MAX + 1),
                        np.random.default_rng(8).integers(0, DEPTH_MAX + 1, 19999)]).astype(np.uint32).reshape(-1, 10)
    assert fixed_to_depth(d).tobytes() == numpy_only(fixed_to_depth, d).tobytes()


def test_blend_kernel_equals_numpy(numpy_only):
    """Many layers per pixel, in shuffled submission, blended in primitive order both ways."""
    from glpipe.cpu.fragment_ops import blend
    from glpipe.cpu.state import Framebuffer

    rng = np.random.default_rng(9)
    k = 20000
    pixel = rng.integers(0, 32 * 24, k)
    order = rng.permutation(k)
    rgba = (rng.random((k, 4)) * 1.1 - 0.05).astype(np.float32)
    framebuffers = []
    for run in (blend, lambda *a: numpy_only(blend, *a)):
        fb = Framebuffer.cleared((32, 24), (0.2, 0.4, 0.6, 0.8))
        fb.color[:] = rng.integers(0, 256, fb.color.shape, dtype=np.uint8) if not framebuffers else framebuffers[0][1]
        start = fb.color.copy()
        run(fb, pixel, order, rgba)
        framebuffers.append((fb.color, start))
    assert np.array_equal(framebuffers[0][1], framebuffers[1][1])
    assert not np.array_equal(framebuffers[0][0], framebuffers[0][1])
    assert np.array_equal(framebuffers[0][0], framebuffers[1][0])


@pytest.mark.parametrize("func", ["less", "lequal"])
@pytest.mark.parametrize("cleared", [True, False])
def test_fused_visibility_keeps_the_keys_of_the_stages_one_by_one(func, cleared, numpy_only):
    """Rasterization, depth interpolation and the depth test in one kernel loop leave the
    visibility buffer as the three stages do, over a depth buffer cleared or already drawn into."""
    from glpipe.cpu import raster
    from glpipe.cpu.fragment_ops import VisibilityBuffer
    from glpipe.cpu.pipeline import fused_visibility
    from glpipe.cpu.state import DEPTH_MAX, RasterState, depth_to_fixed
    from glpipe.plan import DepthState

    rng = np.random.default_rng(10)
    size = (120, 90)
    m = 2000
    xy = rng.uniform(-20, 140, (m, 1, 2)) + rng.normal(0, 1, (m, 3, 2)) * np.exp2(rng.uniform(0, 6, (m, 1, 1)))
    z = rng.choice([0.25, 0.5, rng.uniform(-0.2, 1.2)], (m, 3))  # equal depths, and depths past [0, 1]
    window = np.concatenate([xy, z[..., None]], axis=2).astype(np.float32)
    tris = raster.setup_triangles(window, RasterState())
    plane = raster.planes(tris.window, tris.window[..., 2:3])
    depth = np.full(size[0] * size[1], DEPTH_MAX, np.uint32) if cleared else \
        rng.integers(0, DEPTH_MAX + 1, size[0] * size[1]).astype(np.uint32)
    state = DepthState(True, func, True)
    fused = VisibilityBuffer(size, depth, func)
    assert fused_visibility(fused, state, tris, plane, 7)
    staged = VisibilityBuffer(size, depth, func)

    def stages():
        for f in raster.rasterize(tris, size):
            zf = raster.evaluate_planes(plane, f.triangle, f.x, f.y)[:, 0]
            staged.depth_test(state, f.y * size[0] + f.x, depth_to_fixed(zf), f.triangle + 7)

    numpy_only(stages)
    assert (staged.key != staged.key.max()).sum() > 1000
    assert np.array_equal(fused.key, staged.key)


def test_numpy_power_is_the_same_for_an_element_in_any_array():
    """shading._highlight takes the power only of the lit elements; numpy's float32 power (its
    own vectorised code, not the C library's powf) must then give each element the same bits
    whether it is computed alone, in a slice of any length and offset, or in a gathered subset."""
    rng = np.random.default_rng(11)
    s = (rng.random(50001) * 1.2).astype(np.float32)
    for n in (np.float32(32.0), np.float32(7.5), np.float32(1.0)):
        whole = np.power(s, n)
        for length in (1, 2, 3, 7, 15, 16, 17, 33, 1000):
            for start in (0, 1, 5, 13):
                assert np.array_equal(np.power(s[start:start + length], n), whole[start:start + length])
        subset = np.flatnonzero(rng.random(len(s)) < 0.4)
        assert np.array_equal(np.power(s[subset], n), whole[subset])
        assert all(np.power(s[i], n) == whole[i] for i in range(0, 500, 7))


def test_numpy_power_is_zero_where_the_highlight_skips_it():
    """shading._highlight leaves the highlight at 0 without the power for s <= zero_power_below(n):
    numpy's float32 power gives +0 there (s^n <= 2^-160), for any shininess; and just above, the
    power is still taken."""
    from glpipe.cpu.shading import _highlight, zero_power_below

    rng = np.random.default_rng(20)
    for n in (0.0, 0.5, 1.0, 2.0, 7.5, 24.0, 32.0, 64.0, 128.0, 1000.0, 1e6):
        floor = zero_power_below(n)
        assert floor.dtype == np.float32 and 0 <= floor < 1
        s = np.concatenate([rng.uniform(0, 1, 20000) * floor, [floor, np.nextafter(floor, np.float32(0))]])
        s = s.astype(np.float32)
        s = s[s > 0]
        assert not np.power(s, np.float32(n)).any()
        above = np.nextafter(floor, np.float32(1), dtype=np.float32)
        assert _highlight(np.ones(2, np.float32), np.array([floor, above], np.float32), n)[1] == np.power(above, np.float32(n))


@pytest.mark.parametrize("func", ["less", "lequal"])
def test_winners_kernel_equals_numpy(func, numpy_only):
    from glpipe.cpu.fragment_ops import VisibilityBuffer
    from glpipe.plan import DepthState

    rng = np.random.default_rng(12)
    vis = VisibilityBuffer((64, 48), np.full(64 * 48, 1 << 23, np.uint32), func)
    n = 5000
    vis.depth_test(DepthState(True, func, True), rng.integers(0, 64 * 48, n), rng.integers(0, 1 << 24, n).astype(np.uint32),
                   rng.integers(0, 1000, n))
    fast, slow = vis.winners(), numpy_only(vis.winners)
    assert len(fast[0]) > 500
    assert all(a.dtype == b.dtype and np.array_equal(a, b) for a, b in zip(fast, slow))
    # span by span (pipeline.resolve's tasks), the spans' winners make up the whole buffer's
    for span in (slice(0, 1000), slice(1000, 1001), slice(5, 5), slice(3000, None)):
        fast, slow = vis.winners(span), numpy_only(vis.winners, span)
        assert all(a.dtype == b.dtype and np.array_equal(a, b) for a, b in zip(fast, slow))
    spans = [vis.winners(slice(s, s + 700)) for s in range(0, 64 * 48, 700)]
    assert all(np.array_equal(np.concatenate(parts), whole) for parts, whole in zip(zip(*spans), vis.winners()))
    assert vis.depth.ndim == 0, "a uniform depth buffer is kept as one value"
    drawn = np.full(64 * 48, 1 << 23, np.uint32)
    drawn[-1] -= 1  # one pixel differs, in the last block of the uniformity test
    assert VisibilityBuffer((64, 48), drawn, func).depth.ndim == 1
    assert numpy_only(VisibilityBuffer, (64, 48), drawn, func).depth.ndim == 1


@pytest.mark.parametrize("wrap", ["repeat", "clamp", "mirror"])
@pytest.mark.parametrize("size,filter", [((8, 4), "mipmap"), ((7, 5), "linear")])
def test_bump_kernel_equals_numpy(wrap, size, filter, numpy_only):
    """programs.bumped's compiled twin (tangent frame, four height taps, the perturbed normal)
    gives the numpy stages' bits, with NaN and zero tangents, coordinates far outside [0, 1]."""
    from glpipe.cpu.programs import bumped
    from glpipe.cpu.shading import normalize
    from glpipe.cpu.texture import Sampler

    rng = np.random.default_rng(14)
    k = 5000
    N = numpy_only(normalize, rng.normal(0, 1, (k, 3)).astype(np.float32))
    tangent = rng.normal(0, 1, (k, 4)).astype(np.float32)
    tangent[:, 3] = np.sign(tangent[:, 3])
    tangent[:20, :3] = 0.0       # a tangent the normal cannot orthogonalise: NaN
    tangent[20:30, 1] = np.nan
    uv = (rng.random((k, 2)) * 3 - 1).astype(np.float32)
    uv[30:40] = np.array([np.nan, np.inf, 1e20, 0.0], np.float32)[rng.integers(0, 4, (10, 2))]
    texture = _texture(rng, *size)
    u = type("Uniforms", (), {"bump_map": Sampler(texture, filter, wrap), "bump_scale": 4.0,
                              "bump_texel": (1.0 / np.array(size, np.float32)).astype(np.float32)})()
    fast = bumped(N, tangent, uv, u)
    slow = numpy_only(bumped, N, tangent, uv, u)
    assert np.isfinite(fast).sum() > 2 * k and not np.array_equal(fast, N)
    assert fast.dtype == slow.dtype == np.float32 and fast.tobytes() == slow.tobytes()
    # the varyings as the fragment shader hands them over: columns of one interpolated array
    packed = np.concatenate([N, tangent, uv], axis=1)
    strided = bumped(packed[:, :3], packed[:, 3:7], packed[:, 7:], u)
    assert strided.tobytes() == slow.tobytes()


def test_level_of_detail_kernel_on_tiny_and_huge_derivatives(numpy_only):
    """The kernel reads log2 from a float32's bits; zero, subnormal and infinite rho^2 (tiny or
    huge derivatives) go the frexp way: every lambda as the numpy stage's."""
    from glpipe.cpu.texture import level_of_detail

    rng = np.random.default_rng(15)
    texture = _texture(rng, 8, 8)
    n = 8000
    dx = (rng.normal(0, 1, (n, 2)) * np.exp2(rng.uniform(-80, 70, (n, 1)))).astype(np.float32)
    dy = (rng.normal(0, 1, (n, 2)) * np.exp2(rng.uniform(-80, 70, (n, 1)))).astype(np.float32)
    dx[:40] = np.array([np.nan, np.inf, -np.inf, 0.0, -0.0, 1e-45], np.float32)[rng.integers(0, 6, (40, 2))]
    dy[:20] = 0.0
    lod = level_of_detail(texture, dx, dy)
    assert np.isneginf(lod).any() and np.isposinf(lod).any()
    assert ((lod > -75) & (lod < -63)).sum() > 50, "subnormal rho^2: lambda = log2(rho) in [-74.5, -63)"
    assert lod.tobytes() == numpy_only(level_of_detail, texture, dx, dy).tobytes()


def test_pixel_coordinates_kernel_equals_divmod(numpy_only):
    """Flat pixel indices back to (x, y): ascending (rows in turn, rows skipped, a row's end and
    the next row's start), descending and shuffled."""
    from glpipe.cpu.raster import pixel_coordinates

    rng = np.random.default_rng(16)
    width = 37
    ascending = np.unique(np.concatenate([rng.integers(0, width * 50, 900), [0, width - 1, width, 5 * width - 1,
                                                                             5 * width, 40 * width]]))
    for pixel in (ascending, ascending[::-1], rng.permutation(ascending), ascending[:1], ascending[:0]):
        fast, slow = pixel_coordinates(pixel, width), numpy_only(pixel_coordinates, pixel, width)
        assert all(a.dtype == b.dtype and np.array_equal(a, b) for a, b in zip(fast, slow))
        assert np.array_equal(fast[1] * width + fast[0], pixel)


def test_color_write_kernel_equals_numpy(numpy_only):
    from glpipe.cpu.fragment_ops import write_color

    rng = np.random.default_rng(17)
    k = 3000
    rgba = np.concatenate([_awkward_floats(rng, 4 * k - 1024), (np.arange(1024, dtype=np.float32) + 0.5) / 255])
    rgba = rgba.reshape(k, 4)
    pixel = rng.permutation(20000)[:k]
    colors = []
    for run in (write_color, lambda *a: numpy_only(write_color, *a)):
        color = np.zeros((20000, 4), np.uint8)
        run(color, pixel, rgba)
        colors.append(color)
    assert np.count_nonzero(colors[0]) > k
    assert np.array_equal(*colors)


def test_fragment_color_kernel_equals_numpy(numpy_only):
    from glpipe.cpu.shading import fragment_color

    rng = np.random.default_rng(13)
    k = 4000
    diffuse, specular = (_awkward_floats(rng, 3 * k).reshape(k, 3) for _ in range(2))
    albedo = rng.random((k, 4), dtype=np.float32)
    emission = np.array([0.1, 0.0, 0.3], np.float32)
    fast = fragment_color(diffuse, albedo, specular, emission, 0.7)
    assert np.isnan(fast).any() and (fast == 1).any() and (fast == 0).any()
    assert fast.tobytes() == numpy_only(fragment_color, diffuse, albedo, specular, emission, 0.7).tobytes()


def test_kernels_come_on_by_themselves_once_enough_pixels_are_rendered(monkeypatch):
    """GLPIPE_KERNELS unset: numba's start is paid only once the process has rendered
    AUTO_PIXELS pixels with the reference; "1" turns the kernels on at once, "0" never."""
    monkeypatch.setitem(kernels._state, "pixels", 0)
    monkeypatch.setitem(kernels._state, "held", False)
    saved = kernels.use(None)
    try:
        monkeypatch.delenv("GLPIPE_KERNELS", raising=False)
        kernels.note_render(kernels.AUTO_PIXELS - 1)
        assert not kernels.enabled()
        monkeypatch.setenv("GLPIPE_KERNELS", "1")
        assert kernels.enabled()
        kernels.use(None)
        monkeypatch.setenv("GLPIPE_KERNELS", "0")
        kernels.note_render(10 * kernels.AUTO_PIXELS)
        assert not kernels.enabled()
        monkeypatch.delenv("GLPIPE_KERNELS")
        assert kernels.enabled()
    finally:
        kernels.use(saved)


def test_a_batch_says_at_its_start_whether_the_kernels_pay(monkeypatch):
    """kernels.expect: a batch of at least AUTO_PIXELS turns them on before its first render; a
    smaller one holds them off however many pixels it turns out to render, until release()
    (two --jobs workers each paid numba's start near their end); GLPIPE_KERNELS still rules."""
    monkeypatch.setitem(kernels._state, "pixels", 0)
    monkeypatch.setitem(kernels._state, "held", False)
    saved = kernels.use(None)
    try:
        monkeypatch.delenv("GLPIPE_KERNELS", raising=False)
        assert kernels.expect(kernels.AUTO_PIXELS) and kernels.enabled()
        kernels.use(None)
        assert not kernels.expect(kernels.AUTO_PIXELS - 1)
        kernels.note_render(10 * kernels.AUTO_PIXELS)
        assert not kernels.enabled()  # held: without expect, this count turns them on
        kernels.release()
        assert kernels.enabled()
        kernels.use(None)
        monkeypatch.setenv("GLPIPE_KERNELS", "0")
        assert not kernels.expect(10 * kernels.AUTO_PIXELS)
        monkeypatch.setenv("GLPIPE_KERNELS", "1")
        assert kernels.expect(0)
    finally:
        kernels.use(saved)
        kernels.release()


@pytest.mark.parametrize("name", ["texture_perspective", "bump_sphere", "transparency", "primitives"])
def test_spec_verdict_is_the_same_with_and_without_kernels(name, gpu, numpy_only):
    """compare --mode spec's evidence comes from the reference's draws, and its candidates from
    shading fragments again: the verdict is the same whichever path drew and shaded them."""
    from glpipe.compare import compare
    from glpipe.cpu.pipeline import execute
    from glpipe.plan import plan
    from glpipe.spec import Evidence
    from glpipe.tolerances import DEFAULT

    scene = glpipe.load_scene(SCENES / f"{name}.toml").with_size((96, 72))
    frame = gpu.render(scene)
    bits = int(gpu.context.ctx.info["GL_SUBPIXEL_BITS"])

    def verdict():
        evidence = Evidence(tuple(scene.size))
        cpu = execute(plan(scene), evidence)
        result = compare(cpu, frame, DEFAULT.replace(**dict(scene.compare)), spec=(evidence, bits))
        return cpu.color.tobytes(), result.passed, result.failures, result.max_abs, result.pixels_over_tol, repr(result.spec)

    fast, slow = verdict(), numpy_only(verdict)
    assert fast == slow
