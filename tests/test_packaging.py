"""The wheel carries shaders/ and scenes/, and an installed glpipe renders from any folder."""
from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import zipfile

from conftest import ROOT


def test_wheel_installs_and_renders_elsewhere(tmp_path):
    wheel_dir = tmp_path / "wheel"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", wheel_dir, ROOT],
                   check=True, capture_output=True, timeout=300)
    wheel = next(wheel_dir.glob("glpipe-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for required in ("glpipe/shaders/mesh.vert", "glpipe/shaders/lighting.glsl", "glpipe/scenes/showcase.toml",
                     "glpipe/scenes/assets/trefoil.obj", "glpipe/gpu/renderer.py", "glpipe/py.typed",
                     "glpipe/pytest_plugin.py"):
        assert required in names, required
    # the pytest plugin is found by its entry point (users' suites get render_regression)
    entry_points = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith(".dist-info/entry_points.txt")))
    assert "[pytest11]\nglpipe = glpipe.pytest_plugin" in entry_points.decode()
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", site, wheel],
                   check=True, capture_output=True, timeout=300)
    # the installed copy comes first; the venv supplies moderngl, numpy and the rest
    env = dict(os.environ, PYTHONPATH=f"{site}{os.pathsep}{sysconfig.get_paths()['purelib']}")
    work = tmp_path / "elsewhere"
    work.mkdir()
    code = ("import glpipe, sys; print(glpipe.__file__); "
            "from glpipe.cli import main; sys.exit(main(['render', 'showcase', '-o', 'x.png', '--size', '32x18']))")
    result = subprocess.run([sys.executable, "-I", "-c", f"import sys; sys.path[:0] = {[str(site), sysconfig.get_paths()['purelib']]!r}; " + code],
                            cwd=work, env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().startswith(str(site)), result.stdout
    assert (work / "x.png").stat().st_size > 100
