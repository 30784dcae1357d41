"""The A-buffer: per-pixel fragment lists resolved in depth order, whatever the drawing order."""
from __future__ import annotations

import numpy as np

from glpipe.cpu.abuffer import ABuffer


def test_resolution_is_the_weighted_composite_by_depth():
    buffer = ABuffer((1, 1))
    # submitted near first: blue at z 0.2 (a 0.5), then red at z 0.6 (a 0.25)
    buffer.add([0], [0.2], [[0.0, 0.0, 1.0, 0.5]])
    buffer.add([0], [0.6], [[1.0, 0.0, 0.0, 0.25]])
    out = buffer.resolve(np.array([[0.0, 1.0, 0.0]]), np.array([1.0]))
    behind_red = 0.25 * np.array([1, 0, 0]) + 0.75 * np.array([0, 1, 0])
    expected = 0.5 * np.array([0, 0, 1]) + 0.5 * behind_red
    assert np.allclose(out[0], expected)


def test_order_independent_and_hidden_fragments_skipped():
    rng = np.random.default_rng(0)
    n = 500
    pixel = rng.integers(0, 16, n)
    depth = rng.uniform(0, 1, n)
    rgba = rng.uniform(0, 1, (n, 4))
    opaque = rng.uniform(0, 1, (16, 3))
    opaque_depth = rng.uniform(0.3, 1.0, 16)
    results = []
    for order in (np.arange(n), rng.permutation(n), np.argsort(depth)):
        buffer = ABuffer((4, 4))
        for chunk in np.array_split(order, 7):
            buffer.add(pixel[chunk], depth[chunk], rgba[chunk])
        results.append(buffer.resolve(opaque, opaque_depth))
    assert np.allclose(results[0], results[1]) and np.allclose(results[0], results[2])
    # a pixel whose fragments are all behind its opaque surface keeps the opaque colour
    buffer = ABuffer((1, 1))
    buffer.add([0, 0], [0.9, 0.95], [[1, 1, 1, 1.0], [1, 0, 1, 0.5]])
    assert np.allclose(buffer.resolve(np.array([[0.1, 0.2, 0.3]]), np.array([0.5])), [[0.1, 0.2, 0.3]])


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
