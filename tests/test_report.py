"""The HTML report of many scenes, opened in a real headless Chromium."""
from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from conftest import SCENES, run_cli

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars"]


def screenshot(page, out, tmp_path, size=(1400, 900)):
    subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={tmp_path / 'profile'}", f"--window-size={size[0]},{size[1]}",
                    f"--screenshot={out}", page.as_uri()], check=True, capture_output=True, timeout=120)
    return np.asarray(Image.open(out).convert("RGB"))


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("report")
    strict = folder / "strict_torus.toml"
    strict.write_text((SCENES / "blinn_torus.toml").read_text() + "\n[compare]\ndepth = 0.0\n")
    result = run_cli("compare", SCENES / "phong_sphere.toml", strict, SCENES / "trefoil.toml",
                     "--report", folder / "out", "--size", "96x96")
    assert result.returncode == 1  # the strict scene fails
    return folder / "out"


def test_report_files_and_order(report):
    page = (report / "index.html").read_text()
    names = re.findall(r'<td class="name"><a href="([^"]+)\.png">', page)
    assert names[0] == "strict_torus" and sorted(names) == ["phong_sphere", "strict_torus", "trefoil"]
    for src in re.findall(r'src="([^"]+)"', page):
        assert (report / src).is_file(), src
    assert "http" not in page.replace("http-equiv", "")  # self-contained: nothing fetched from elsewhere
    assert "3 scenes, 2 passed, 1 failed" in page


def test_report_in_headless_chromium(report, tmp_path):
    assert CHROMIUM, "no chromium on PATH: scripts/setup.sh installs Debian's chromium package"
    shot = screenshot(report / "index.html", tmp_path / "report.png", tmp_path)
    assert shot.shape == (900, 1400, 3)
    assert shot.std() > 20  # a page with content, not a blank one
    # the failing scene's verdict is drawn in the report's red, near the top (first row)
    red = (np.abs(shot.astype(int) - (176, 0, 32)).max(axis=2) < 40)
    rows = np.nonzero(red.any(axis=1))[0]
    assert len(rows) and rows.min() < 300
    # thumbnails loaded: a block of the phong sphere's red appears somewhere on the page
    sphere = (shot[..., 0] > 150) & (shot[..., 1] < 80) & (shot[..., 2] < 80)
    assert sphere.sum() > 200


def test_magma_lut_is_flips_own_colour_map():
    """Every entry read back reproduces FLIP's colour for errors in its bucket; the map runs
    from near black to near white through magma's purple and orange."""
    import flip_evaluator

    from glpipe.report import magma_lut

    lut = magma_lut()
    assert lut.shape == (256, 3) and lut.dtype == np.uint8
    rng = np.random.default_rng(0)
    a = rng.random((24, 24, 3), dtype=np.float32)
    b = np.ascontiguousarray(np.clip(a + rng.normal(0, 0.3, a.shape), 0, 1).astype(np.float32))
    values, _, _ = flip_evaluator.evaluate(a, b, "LDR", applyMagma=False, computeMeanError=False)
    colors, _, _ = flip_evaluator.evaluate(a, b, "LDR", applyMagma=True, computeMeanError=False)
    index = np.clip(np.rint(values[..., 0] * 255), 0, 255).astype(int)
    ours = lut[index].astype(int)
    theirs = np.rint(colors * 255).astype(int)
    assert np.abs(ours - theirs).max() <= 1
    assert lut[0].max() < 20 and lut[255].astype(int).sum() > 600  # near black at 0, pale yellow at 1
    assert lut[128, 0] > lut[128, 1]  # magma's middle is red-purple
