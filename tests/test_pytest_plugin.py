"""The render_regression fixture, run by pytest itself in a temporary project (pytester)."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from glpipe.compare import load_image

pytest_plugins = ["pytester"]
# the inner runs need neither the cache nor hypothesis (whose plugin, loaded afresh, costs seconds a run)
INNER = ("-p", "no:cacheprovider", "-p", "no:hypothesispytest")

SCENE = """
[render]
size = [32, 24]
[[objects]]
mesh = "box"
rotate = [20.0, 30.0, 0.0]
[objects.material]
diffuse = {diffuse}
"""

TEST = """
import glpipe

def test_box(render_regression):
    render_regression.check("box.toml")

def test_frame_and_scene(render_regression):
    scene = glpipe.load_scene("box.toml")
    render_regression.check(glpipe.render(scene, backend="cpu"), name="box_cpu")
    render_regression.check(scene.with_keys({{"render.shading": "flat"}}), backend="cpu")
"""


@pytest.fixture
def warm_glpipe(gpu):
    """glpipe's modules imported here first: pytester unloads what an inner run imports, and
    a module imported afresh would make its own GL context and programs every run."""
    import glpipe.compare
    import glpipe.cpu.pipeline
    import glpipe.pytest_plugin
    import glpipe.report
    import glpipe.scene  # noqa: F401


@pytest.fixture
def project(pytester, warm_glpipe):
    pytester.makefile(".toml", box=SCENE.format(diffuse="[0.8, 0.2, 0.2]"))
    pytester.makepyfile(test_boxes=TEST.format())
    pytester.chdir()
    return pytester


def test_first_run_writes_and_fails_then_passes(project):
    first = project.runpytest(*INNER)
    first.assert_outcomes(failed=2)
    first.stdout.fnmatch_lines(["*render_regression: no approved image *approved/test_box.png: wrote the current render*"])
    approved = project.path / "approved"
    assert sorted(p.name for p in approved.iterdir()) == ["box_cpu.png", "test_box.png"]
    # the second check of a test runs once the first passes: it is written on the second run
    second = project.runpytest(*INNER)
    second.assert_outcomes(passed=1, failed=1)
    assert (approved / "test_frame_and_scene.png").exists()
    third = project.runpytest(*INNER)
    third.assert_outcomes(passed=2)
    image = load_image(approved / "test_box.png")
    assert image.shape[:2] == (24, 32) and (image[..., :3] != 0).any()


def test_a_changed_scene_fails_with_the_composite_and_regen_approves_it(project):
    for _ in range(2):
        project.runpytest(*INNER)
    assert project.runpytest(*INNER).ret == 0
    approved = project.path / "approved" / "test_box.png"
    before = approved.read_bytes()
    project.makefile(".toml", box=SCENE.format(diffuse="[0.2, 0.2, 0.8]"))
    changed = project.runpytest(*INNER, "-k", "test_box and not frame")
    changed.assert_outcomes(failed=1)
    changed.stdout.fnmatch_lines(["*render_regression: test_box differs from *test_box.png*max_abs*psnr*composite: *test_box.failed.png*"])
    composite = load_image(project.path / "approved" / "test_box.failed.png")
    assert composite.shape[1] > 3 * 32  # the panels side by side
    assert approved.read_bytes() == before  # a failure never approves
    regen = project.runpytest(*INNER, "--glpipe-regen")
    regen.assert_outcomes(passed=2)
    assert approved.read_bytes() != before
    unchanged = {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in (project.path / "approved").glob("box_cpu.png")}
    project.runpytest(*INNER, "--glpipe-regen").assert_outcomes(passed=2)
    assert {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in unchanged} == unchanged
    assert project.runpytest(*INNER).ret == 0


def test_the_plugin_imports_neither_numpy_nor_gl():
    code = ("import sys, glpipe.pytest_plugin; "
            "print(' '.join(n for n in ('numpy', 'moderngl', 'PIL', 'glpipe.scene') if n in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=dict(os.environ))
    assert result.returncode == 0 and result.stdout.strip() == "", result.stdout + result.stderr
