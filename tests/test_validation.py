"""The validation suite: every shipped scene, CPU against GPU and both against approved images.

Approved images live in reference/ (at half the scene's size, to keep the repository small).
``pytest --regen-reference`` rewrites them from the GPU. A failure writes the composite to
test-output/ and names it in the message.
"""
from __future__ import annotations

import os

import numpy as np
import pytest

import glpipe
from glpipe.compare import compare, load_image
from glpipe.frame import write_png, write_png_if_changed
from glpipe.tolerances import DEFAULT
from conftest import REFERENCE, SCENES, TEST_OUTPUT

SCENE_FILES = sorted(SCENES.glob("*.toml"))
# an approved image may come from another driver: allow a pixel of edge shift and small colour steps
GOLDEN = DEFAULT.replace(channel=2, radius=1, allowed_fraction=0.002, max_abs=8)


def golden_tolerance(scene):
    """GOLDEN, loosened further wherever the scene's own [compare] table is looser."""
    own = DEFAULT.replace(**dict(scene.compare))
    return GOLDEN.replace(channel=max(GOLDEN.channel, own.channel), radius=max(GOLDEN.radius, own.radius),
                          allowed_fraction=max(GOLDEN.allowed_fraction, own.allowed_fraction),
                          max_abs=max(GOLDEN.max_abs, own.max_abs))


def reference_size(scene):
    w, h = scene.size
    return (max(16, w // 2), max(16, h // 2))


def _fail_with_composite(result, name: str, what: str):
    TEST_OUTPUT.mkdir(exist_ok=True)
    path = TEST_OUTPUT / f"{name}.png"
    write_png(path, result.composite(title=f"{name}: {what}"))
    pytest.fail(f"{what}: {'; '.join(result.failures)} (composite: {path})")


@pytest.mark.parametrize("path", SCENE_FILES, ids=[p.stem for p in SCENE_FILES])
def test_cpu_matches_gpu(gpu, path):
    scene = glpipe.load_scene(path)
    result = compare(glpipe.render(scene, backend="cpu"), gpu.render(scene), DEFAULT.replace(**dict(scene.compare)))
    if not result.passed:
        _fail_with_composite(result, f"{path.stem}.cpu-vs-gpu", "CPU and GPU disagree")
    assert result.coverage_mismatch == 0


@pytest.mark.parametrize("path", SCENE_FILES, ids=[p.stem for p in SCENE_FILES])
def test_against_approved_image(gpu, path, regen_reference):
    scene = glpipe.load_scene(path)
    scene = scene.with_size(reference_size(scene))
    approved = REFERENCE / f"{path.stem}.png"
    frames = {"gpu": gpu.render(scene), "cpu": glpipe.render(scene, backend="cpu")}
    if regen_reference:
        REFERENCE.mkdir(exist_ok=True)
        write_png_if_changed(approved, frames["gpu"].color)  # unchanged pixels: the file stays as it is
    assert approved.exists(), f"no approved image {approved}: run pytest --regen-reference"
    reference = load_image(approved)
    for backend, frame in frames.items():
        result = compare(reference, frame.color, golden_tolerance(scene), labels=("approved", backend))
        if not result.passed:
            _fail_with_composite(result, f"{path.stem}.{backend}-vs-approved", f"{backend} differs from {approved.name}")


def test_every_scene_has_an_approved_image():
    assert sorted(p.stem for p in REFERENCE.glob("*.png")) == sorted(p.stem for p in SCENE_FILES)


def test_regen_leaves_an_image_whose_pixels_did_not_change_untouched(gpu, tmp_path):
    scene = glpipe.load_scene(SCENES / "phong_sphere.toml").with_size((24, 24))
    color = gpu.render(scene).color
    path = tmp_path / "approved.png"
    assert write_png_if_changed(path, color)
    before = (path.read_bytes(), path.stat().st_mtime_ns)
    os.utime(path, ns=(before[1] - 10**9, before[1] - 10**9))  # a second older: a rewrite would show
    stamp = path.stat().st_mtime_ns
    assert not write_png_if_changed(path, gpu.render(scene).color)
    assert path.read_bytes() == before[0] and path.stat().st_mtime_ns == stamp
    changed = color.copy()
    changed[5, 5, 0] ^= 1
    assert write_png_if_changed(path, changed)
    assert np.array_equal(load_image(path), changed) and path.stat().st_mtime_ns != stamp


def test_failure_writes_the_composite(gpu, tmp_path, monkeypatch):
    """A deliberately broken render fails with the composite's path in the message."""
    import test_validation

    monkeypatch.setattr(test_validation, "TEST_OUTPUT", tmp_path)
    scene = glpipe.load_scene(SCENES / "phong_sphere.toml").with_size((32, 32))
    good = gpu.render(scene)
    broken = good.color.copy()
    broken[10:14, 10:14] = 0
    result = compare(good.color, broken, GOLDEN)
    with pytest.raises(pytest.fail.Exception, match=str(tmp_path / "broken.png")):
        _fail_with_composite(result, "broken", "deliberate")
    assert (tmp_path / "broken.png").exists()
    assert np.asarray(load_image(tmp_path / "broken.png")).shape[1] >= 5 * 224
