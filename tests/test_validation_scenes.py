"""The validation scenes (scenes/validation/): each exercises one stage or state of the GPU path
that the shipped scenes leave out or hide (see each file's header), small enough to run on the
CPU in a fraction of a second. Each is compared CPU against GPU as test_validation.py compares
the shipped scenes: the scene's own [compare] table over the defaults.

A scene listed in DEVIATIONS is one where the reference follows the spec and this machine's
OpenGL (Mesa llvmpipe) measurably does not; it is expected to fail there, strictly, so the
entry is removed the day the implementation (or the reference) changes.
"""
from __future__ import annotations

import pytest

import glpipe
from glpipe.compare import compare
from glpipe.tolerances import DEFAULT
from conftest import SCENES
from test_validation import _fail_with_composite

VALIDATION = SCENES / "validation"
SCENE_FILES = sorted(VALIDATION.glob("*.toml"))

# scene stem -> why it fails on llvmpipe (measured on Mesa 22.3.6)
DEVIATIONS = {
    "affine_near_eye": "llvmpipe's clipper gives noperspective varyings at near-plane vertices values that are not "
                       "linear in window space: its clipped view differs from the crop of its own 3x wider view "
                       "(same pixel centres) at 3583 of 6912 pixels, by up to 202; the reference's differs by 1",
    "affine_floor_crop": "the same clipper at the viewport's bottom corners: llvmpipe's picture differs from the "
                         "centre crop of its own unclipped 3x wider view at 1164 of 2154 pixels; the reference equals "
                         "its crop exactly (tests/test_clipping_spec.py)",
}


def _is_llvmpipe(gpu) -> bool:
    return "llvmpipe" in str(gpu.context.info().get("renderer", "")).lower()


@pytest.mark.parametrize("path", SCENE_FILES, ids=[p.stem for p in SCENE_FILES])
def test_validation_scene_cpu_matches_gpu(gpu, path, request):
    if path.stem in DEVIATIONS and _is_llvmpipe(gpu):
        request.applymarker(pytest.mark.xfail(strict=True, reason=DEVIATIONS[path.stem]))
    scene = glpipe.load_scene(path)
    result = compare(glpipe.render(scene, backend="cpu"), gpu.render(scene), DEFAULT.replace(**dict(scene.compare)))
    if not result.passed:
        _fail_with_composite(result, f"validation.{path.stem}.cpu-vs-gpu", "CPU and GPU disagree")
    assert result.coverage_mismatch == 0


def test_validation_scenes_are_small_and_say_why():
    """Every scene fits the suite's budget (at most 128 x 96) and opens with a comment header."""
    assert len(SCENE_FILES) >= 20
    for path in SCENE_FILES:
        scene = glpipe.load_scene(path)
        width, height = scene.size
        assert width * height <= 128 * 96, f"{path.name}: {width}x{height}"
        header = path.read_text(encoding="utf-8").splitlines()[:2]
        assert all(line.startswith("#") for line in header), f"{path.name}: no comment header"
