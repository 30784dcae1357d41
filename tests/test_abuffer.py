"""The A-buffer: per-pixel fragment lists resolved in depth order, whatever the drawing order
(glpipe/cpu/fragment_ops.py, resolve_abuffer)."""
from __future__ import annotations

import numpy as np

from glpipe.cpu.fragment_ops import resolve_abuffer
from glpipe.cpu.state import Framebuffer


def resolved(pixels, z, rgba, background, size=(1, 1), order=None, max_layers=8):
    framebuffer = Framebuffer.cleared(size, background)
    pixels = np.asarray(pixels, dtype=np.int64)
    order = np.arange(len(pixels)) if order is None else np.asarray(order)
    resolve_abuffer(framebuffer, pixels, np.asarray(z, np.float32), order, np.asarray(rgba, np.float32), max_layers)
    return framebuffer.color.reshape(-1, 4).astype(int)


def over(rgba, behind):
    """One 8-bit blend step computed from the equation C = a C_s + (1 - a) C_d, rounded."""
    a = round(rgba[3] * 255) / 255
    src = np.round(np.asarray(rgba[:3]) * 255)
    return np.round(a * src + (1 - a) * behind)


def test_resolution_is_the_weighted_composite_by_depth():
    # submitted near first: blue at z 0.2 (a 0.5), then red at z 0.6 (a 0.25), over green
    blue, red = [0.0, 0.0, 1.0, 0.5], [1.0, 0.0, 0.0, 0.25]
    got = resolved([0, 0], [0.2, 0.6], [blue, red], (0.0, 1.0, 0.0, 1.0))
    expected = over(blue, over(red, np.array([0, 255, 0])))
    assert np.abs(got[0, :3] - expected).max() <= 1


def test_order_independent_and_equal_depths_kept_once():
    rng = np.random.default_rng(0)
    n = 400
    pixel = rng.integers(0, 16, n)
    z = rng.uniform(0, 1, n).astype(np.float32)
    rgba = rng.uniform(0, 1, (n, 4))
    results = []
    for order in (np.arange(n), rng.permutation(n)):
        # the submission order is the fragment's rank in its draw; here simply its position
        results.append(resolved(pixel[order], z[order], rgba[order], (0.1, 0.2, 0.3, 1.0), (4, 4), max_layers=n))
    assert np.array_equal(results[0], results[1])
    # two fragments at exactly one depth: peeling keeps the first drawn only
    first, second = [1.0, 0.0, 0.0, 0.5], [0.0, 0.0, 1.0, 0.5]
    got = resolved([0, 0], [0.5, 0.5], [first, second], (0.0, 0.0, 0.0, 1.0))
    assert np.abs(got[0, :3] - over(first, np.zeros(3))).max() <= 1


def test_at_most_max_layers_nearest_kept_and_nothing_to_resolve():
    layers = [[1.0, 1.0, 1.0, 0.5]] * 5
    got = resolved([0] * 5, [0.1, 0.2, 0.3, 0.4, 0.5], layers, (0.0, 0.0, 0.0, 1.0), max_layers=2)
    behind = np.zeros(3)
    for _ in range(2):
        behind = over(layers[0], behind)
    assert np.abs(got[0, :3] - behind).max() <= 1
    # no fragment at all (every one hidden by the opaque surface): the image is left as it is
    assert np.array_equal(resolved([], [], np.zeros((0, 4)), (0.2, 0.4, 0.6, 1.0))[0], [51, 102, 153, 255])


def test_abuffer_scene_resolves_interpenetrating_glass():
    """Where panes cut through each other, sorting whole objects is wrong and the A-buffer is not:
    the two modes differ there, and the A-buffer does not care in which order objects come."""
    import dataclasses

    import glpipe
    from conftest import SCENES

    scene = glpipe.load_scene(SCENES / "abuffer.toml")
    sorted_mode = dataclasses.replace(scene, render=dataclasses.replace(scene.render, transparency="sorted"))
    reordered = dataclasses.replace(scene, objects=(scene.objects[0],) + tuple(reversed(scene.objects[1:])))
    for backend in ("gpu", "cpu"):
        a = glpipe.render(scene, backend=backend).color.astype(int)
        s = glpipe.render(sorted_mode, backend=backend).color.astype(int)
        r = glpipe.render(reordered, backend=backend).color.astype(int)
        assert (np.abs(a - s).max(axis=2) > 8).mean() > 0.03, backend
        assert np.abs(a - r).max() <= 1, backend
