"""Every shading mode, light type, attenuation mode and specular model against the equation.

The scene is a unit-normal plane filling an orthographic view, so the surface point under each
pixel centre is known exactly. Expected colours are computed here in float64, straight from

    I = I_a k_a + sum_p att(d_p) I_p (k_d max(N.L_p, 0) + k_s max(R_p.V, 0)^n)

and compared with the GPU's pixels to within the 8-bit rounding step.
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from conftest import pixel_centres, scene_from, toml_list as tl

SIZE = 24
EYE = np.array([0.0, 0.0, 3.0])
KA, KD, KS, N_EXP = np.array([0.9, 0.8, 0.7]), np.array([0.6, 0.5, 0.4]), np.array([0.5, 0.6, 0.7]), 12.0
I_A = np.array([0.1, 0.15, 0.2])
LIGHTS = {
    "point": {"type": "point", "position": np.array([0.6, 0.8, 1.2]), "color": np.array([0.9, 0.8, 1.0])},
    "directional": {"type": "directional", "direction": np.array([-0.3, -0.5, -1.0]), "color": np.array([0.7, 0.9, 0.8])},
}
COEFFS = (0.5, 0.3, 0.2)


def lit(P, N, light, attenuation="none", blinn=False):
    """The illumination equation in float64 for points P (..., 3) with normals N (..., 3)."""
    to_eye = EYE - P
    V = to_eye / np.linalg.norm(to_eye, axis=-1, keepdims=True)
    I = np.broadcast_to(I_A * KA, P.shape).copy()
    if light["type"] == "directional":
        L = -light["direction"] / np.linalg.norm(light["direction"])
        L = np.broadcast_to(L, P.shape)
        att = np.ones(P.shape[:-1])
    else:
        to_light = light["position"] - P
        d = np.linalg.norm(to_light, axis=-1)
        L = to_light / d[..., None]
        d_eye = np.linalg.norm(to_eye, axis=-1)
        att = {"none": np.ones_like(d), "inverse_square": 1 / d**2, "seed": 1 / (d + d_eye) ** 2,
               "gl": 1 / (COEFFS[0] + COEFFS[1] * d + COEFFS[2] * d**2)}[attenuation]
    n_dot_l = np.sum(N * L, axis=-1)
    if blinn:
        H = (L + V) / np.linalg.norm(L + V, axis=-1, keepdims=True)
        s = np.sum(N * H, axis=-1)
    else:
        R = 2 * n_dot_l[..., None] * N - L
        s = np.sum(R * V, axis=-1)
    highlight = np.where(s > 0, np.maximum(s, 0) ** N_EXP, 0.0)
    term = att[..., None] * light["color"] * (KD * n_dot_l[..., None] + KS * highlight[..., None])
    return I + np.where(n_dot_l[..., None] > 0, term, 0.0)


PLANE_OBJECT = f"""
[[objects]]
mesh = "plane"
rotate = [90.0, 0.0, 0.0]
[objects.material]
ambient = {tl(KA)}
diffuse = {tl(KD)}
specular = {tl(KS)}
shininess = {N_EXP}
"""


def plane_scene(shading, light, attenuation="none", blinn=False):
    if light["type"] == "point":
        light_toml = f'type = "point"\nposition = {tl(light["position"])}'
    else:
        light_toml = f'type = "directional"\ndirection = {tl(light["direction"])}'
    return scene_from(f"""
[render]
size = [{SIZE}, {SIZE}]
shading = "{shading}"
[camera]
eye = {tl(EYE)}
projection = "orthographic"
ortho_height = 2.0
near = 1.0
far = 5.0
[lighting]
ambient = {tl(I_A)}
attenuation = "{attenuation}"
attenuation_coefficients = {tl(COEFFS)}
specular = "{'blinn' if blinn else 'phong'}"
[[lights]]
{light_toml}
color = {tl(light["color"])}
{PLANE_OBJECT}""")


def surface_points():
    """(H, W, 3) world points under the pixel centres: the view spans [-1, 1]^2 on the z = 0 plane."""
    x, y = pixel_centres(SIZE, SIZE)
    return np.stack([x / SIZE * 2 - 1, y / SIZE * 2 - 1, np.zeros_like(x)], axis=-1)


def expected_image(shading, light, attenuation, blinn):
    P = surface_points()
    N = np.broadcast_to([0.0, 0.0, 1.0], P.shape)
    if shading == "phong":
        I = lit(P, N, light, attenuation, blinn)
    else:
        # the plane is two triangles: lower-left (-1,-1) (1,-1) (-1,1) and upper-right (-1,1) (1,-1) (1,1)
        tris = [np.array([[-1, -1, 0], [1, -1, 0], [-1, 1, 0]], float), np.array([[-1, 1, 0], [1, -1, 0], [1, 1, 0]], float)]
        upper = (P[..., 0] + P[..., 1]) > 0
        I = np.zeros_like(P)
        for k, tri in enumerate(tris):
            mask = upper if k else ~upper
            if shading == "flat":
                I[mask] = lit(tri.mean(axis=0), np.array([0.0, 0.0, 1.0]), light, attenuation, blinn)
            else:
                corner = np.clip(lit(tri, np.broadcast_to([0.0, 0.0, 1.0], tri.shape), light, attenuation, blinn), 0, 1)
                # barycentric weights of each point in this triangle (affine: orthographic, w = 1)
                a, b, c = tri[:, :2]
                p = P[mask][:, :2]
                def cross2(u, v):
                    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
                area = cross2(b - a, c - a)
                wa = cross2(c - b, p - b) / area
                wb = cross2(a - c, p - c) / area
                wc = 1 - wa - wb
                I[mask] = wa[:, None] * corner[0] + wb[:, None] * corner[1] + wc[:, None] * corner[2]
    return np.clip(I, 0, 1) * 255


CASES = [(s, l, "none", False) for s, l in itertools.product(("flat", "gouraud", "phong"), LIGHTS)]
CASES += [("phong", "point", a, False) for a in ("inverse_square", "seed", "gl")]
CASES += [("gouraud", "point", "seed", False), ("phong", "point", "none", True), ("phong", "directional", "none", True)]


@pytest.mark.parametrize("shading,light,attenuation,blinn", CASES)
def test_plane_matches_equation(gpu, shading, light, attenuation, blinn):
    frame = gpu.render(plane_scene(shading, LIGHTS[light], attenuation, blinn))
    expected = expected_image(shading, LIGHTS[light], attenuation, blinn)
    got = frame.color[..., :3].astype(float)
    # skip the pixels on the triangles' shared diagonal for flat/Gouraud: they belong to either
    x, y = pixel_centres(SIZE, SIZE)
    keep = np.abs((x / SIZE * 2 - 1) + (y / SIZE * 2 - 1)) > 1e-9
    error = np.abs(got - expected)[keep]
    assert error.max() <= 1.0, f"max error {error.max():.2f}/255 at {np.unravel_index(np.argmax(np.abs(got - expected)), got.shape)}"
    assert frame.color[..., 3].min() == 255
    # the plane is genuinely lit differently across the image in every case but flat
    if shading != "flat":
        assert np.ptp(got) > 5


def test_plane_depth_is_window_z(gpu):
    # orthographic near 1, far 5, plane at eye distance 3: z_ndc = -2/(f-n) z_e - (f+n)/(f-n) = 0
    frame = gpu.render(plane_scene("phong", LIGHTS["point"]))
    assert frame.depth.dtype == np.float32 and frame.depth.shape == (SIZE, SIZE)
    assert np.abs(frame.depth - 0.5).max() < 1e-6


def test_light_behind_surface_gives_only_ambient(gpu):
    light = {"type": "point", "position": np.array([0.0, 0.0, -2.0]), "color": np.array([1.0, 1.0, 1.0])}
    frame = gpu.render(plane_scene("phong", light))
    ambient = np.clip(I_A * KA, 0, 1) * 255
    assert np.abs(frame.color[..., :3] - ambient).max() <= 1.0


def test_lights_add_up(gpu):
    """Eight lights at once: each light's contribution adds to the ambient term."""
    positions = [(np.cos(a) * 0.8, np.sin(a) * 0.8, 1.5) for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)]
    colors = [(0.1 + 0.02 * i, 0.05, 0.12 - 0.01 * i) for i in range(8)]
    light_toml = "\n".join(f'[[lights]]\nposition = {tl(p)}\ncolor = {tl(c)}' for p, c in zip(positions, colors))
    scene = scene_from(f"""
[render]
size = [{SIZE}, {SIZE}]
[camera]
eye = {tl(EYE)}
projection = "orthographic"
near = 1.0
far = 5.0
[lighting]
ambient = {tl(I_A)}
{light_toml}
{PLANE_OBJECT}""")
    frame = gpu.render(scene)
    P = surface_points()
    N = np.broadcast_to([0.0, 0.0, 1.0], P.shape)
    total = I_A * KA + sum(lit(P, N, {"type": "point", "position": np.array(p), "color": np.array(c)}) - I_A * KA
                           for p, c in zip(positions, colors))
    assert np.abs(frame.color[..., :3] - np.clip(total, 0, 1) * 255).max() <= 1.0


def test_sphere_phong_probe(gpu):
    """A perspective sphere: pixel probes against a ray-sphere intersection and the equation."""
    scene = scene_from("""
[render]
size = [64, 64]
[camera]
eye = [0.0, 0.0, 3.0]
fov_y = 45.0
[lighting]
ambient = [0.1, 0.15, 0.2]
[[lights]]
type = "directional"
direction = [-0.3, -0.5, -1.0]
color = [0.7, 0.9, 0.8]
[[objects]]
mesh = "icosphere"
params = { subdivisions = 6 }
[objects.material]
ambient = [0.9, 0.8, 0.7]
diffuse = [0.6, 0.5, 0.4]
specular = [0.5, 0.6, 0.7]
shininess = 12.0
""")
    frame = gpu.render(scene)
    tan_half = np.tan(np.radians(22.5))
    for row, col in [(32, 32), (20, 40), (40, 22), (28, 45), (45, 30)]:
        # the eye ray through the pixel centre, then its first hit on the unit sphere
        x_ndc = (col + 0.5) / 32 - 1
        y_ndc = 1 - (row + 0.5) / 32
        d = np.array([x_ndc * tan_half, y_ndc * tan_half, -1.0])
        d /= np.linalg.norm(d)
        b = EYE @ d
        t = -b - np.sqrt(b * b - (EYE @ EYE - 1))
        P = EYE + t * d
        expected = np.clip(lit(P, P, LIGHTS["directional"]), 0, 1) * 255
        # the icosphere is an approximation of the sphere: allow a little more than rounding
        assert np.abs(frame.color[row, col, :3] - expected).max() <= 3.0, (row, col)


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_emission_adds_to_the_lit_colour(gpu, shading):
    """I = (the equation) + emission, clamped: on both backends, within the 8-bit step."""
    import dataclasses

    import glpipe

    emission = np.array([0.3, 0.05, 0.6])
    scene = plane_scene(shading, LIGHTS["directional"])
    obj = scene.objects[0]
    glowing = dataclasses.replace(obj, material=dataclasses.replace(obj.material, emission=tuple(emission)))
    scene = dataclasses.replace(scene, objects=(glowing,))
    expected = np.clip(expected_image(shading, LIGHTS["directional"], "none", False) / 255 + emission, 0, 1) * 255
    x, y = pixel_centres(SIZE, SIZE)
    keep = np.abs((x / SIZE * 2 - 1) + (y / SIZE * 2 - 1)) > 1e-9  # the shared diagonal belongs to either
    for frame in (gpu.render(scene), glpipe.render(scene, backend="cpu")):
        error = np.abs(frame.color[..., :3].astype(float) - expected)[keep]
        assert error.max() <= 1.0, (frame.backend, error.max())
    assert (expected >= 254.5).any() and (expected < 250).mean() > 0.5  # some values clamp, most do not
