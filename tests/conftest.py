"""Shared fixtures: one real EGL context for the whole session, small framebuffers everywhere."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenes"


REFERENCE = ROOT / "reference"
TEST_OUTPUT = ROOT / "test-output"


def pytest_addoption(parser):
    parser.addoption("--regen-reference", action="store_true",
                     help="rewrite the approved images in reference/ from the current GPU renders")


@pytest.fixture(scope="session")
def regen_reference(request):
    return request.config.getoption("--regen-reference")


@pytest.fixture(scope="session")
def gl():
    """The process's EGL context (real llvmpipe here, a vendor driver elsewhere)."""
    from glpipe.gpu.context import gl_context

    return gl_context("egl")


@pytest.fixture(scope="session")
def gpu(gl):
    """The GPU renderer on the session's context."""
    from glpipe.gpu.renderer import get_renderer

    return get_renderer("egl")


def scene_from(text: str, tmp_path: Path | None = None, name="scene.toml"):
    """Parse scene TOML text (written to ``tmp_path`` when given, so relative files resolve)."""
    from glpipe.scene import load_scene, parse_scene

    if tmp_path is None:
        return parse_scene(text, Path("inline.toml"))
    path = tmp_path / name
    path.write_text(text)
    return load_scene(path)


def run_cli(*args, env=None, cwd=None):
    """Run ``python -m glpipe ARGS`` in a subprocess; returns CompletedProcess with text output."""
    full_env = dict(os.environ)
    full_env.update(env or {})
    return subprocess.run([sys.executable, "-m", "glpipe", *map(str, args)], capture_output=True, text=True,
                          env=full_env, cwd=cwd, timeout=120)


def pixel_centres(width: int, height: int):
    """(H, W) arrays of window-space pixel centres, row 0 = TOP row (window y = H - 0.5)."""
    x = np.arange(width) + 0.5
    y = height - (np.arange(height) + 0.5)
    return np.meshgrid(x, y)


def toml_list(values) -> str:
    """A TOML array of floats from any sequence (numpy scalars included)."""
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"
