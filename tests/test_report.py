"""The HTML report of many scenes, opened in a real headless Chromium."""
from __future__ import annotations

import html
import re
import shutil
import subprocess
from urllib.parse import unquote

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
                     "--report", folder / "out", "--size", "96x96", "--mode", "tolerance")
    assert result.returncode == 1  # the strict scene fails
    return folder / "out"


def test_report_files_and_order(report):
    page = (report / "index.html").read_text()
    names = re.findall(r'<td class="name"><a href="\./([^"]+)\.png">', page)
    assert names[0] == "strict_torus" and sorted(names) == ["phong_sphere", "strict_torus", "trefoil"]
    links = re.findall(r'(?:src|href)="([^"]+)"', page)
    assert len(links) == 3 * 7  # per scene: the composite, three thumbnails each linked and shown
    for link in links:
        assert link.startswith("./") and "/" not in link[2:], link
        assert (report / unquote(link)).is_file(), link
    assert sorted(p.name for p in report.iterdir()) == sorted([unquote(link[2:]) for link in set(links)] + ["index.html"])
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


def test_report_links_are_relative_and_percent_encoded(tmp_path):
    """A scene named like a URL scheme stays a relative link to the file written, all text escaped."""
    from glpipe.report import link, write_report

    rows = [{"name": "javascript:alert(1)", "scene": "<b>javascript:alert(1).toml</b>",
             "metrics": {"passed": False, "pixels_over_tol": 3, "flip_mean": 0.5, "failures": ["a <script> & more"],
                         "max_abs": 9, "mean_abs": 0.1, "rmse": 0.2, "psnr": None, "coverage_mismatch": 0,
                         "depth_max_abs": 0.0},
             "composite": "javascript:alert(1).png", "thumbs": ["javascript:alert(1).a.png", "gone.png"]}]
    page = write_report(tmp_path, rows, written={"javascript:alert(1).png", "javascript:alert(1).a.png"}).read_text()
    links = re.findall(r'(?:src|href)="([^"]+)"', page)
    assert links and all(link.startswith("./") and ":" not in link and "(" not in link for link in links), links
    assert "./javascript%3Aalert%281%29.png" in links and "./javascript%3Aalert%281%29.a.png" in links
    assert not any("gone" in link for link in links)  # not written by the command: not linked
    # the page's one script is its own pager (at the end), never a scene's text
    assert page.count("<script") == 1 and page.index("<script>") > page.index("</table>")
    assert "<b>" not in page and html.escape("a <script> & more") in page
    assert link("../up") == "./..%2Fup" and link("a b?#.png") == "./a%20b%3F%23.png"


def test_report_of_a_scene_named_like_a_script(tmp_path):
    scene = tmp_path / "javascript:alert(1).toml"
    scene.write_text((SCENES / "phong_sphere.toml").read_text())
    result = run_cli("compare", scene, "--report", tmp_path / "out", "--size", "16x16")
    assert result.returncode == 0, result.stderr
    page = (tmp_path / "out" / "index.html").read_text()
    for link in re.findall(r'(?:src|href)="([^"]+)"', page):
        assert link.startswith("./javascript%3Aalert%281%29") and (tmp_path / "out" / unquote(link)).is_file()


def dump_dom(page, tmp_path, fragment=""):
    """The page's DOM after its script ran, as headless Chromium has it."""
    result = subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom",
                             page.as_uri() + fragment], check=True, capture_output=True, text=True, timeout=120)
    return result.stdout


def visible_rows(dom):
    return [(re.search(r'data-verdict="(\w+)"', tag).group(1), name) for tag, name in
            re.findall(r'(<tr [^>]*>)<td class="name">(?:<a [^>]*>)?([^<]+)', dom) if " hidden" not in tag]


def test_report_of_thousands_of_scenes_pages_and_filters(tmp_path):
    """3000 rows: a page of them at a time, worst first, and a filter by verdict, in Chromium."""
    from glpipe.report import write_report

    def row(k):
        failed, error = k % 7 == 0, k % 50 == 1
        metrics = {"passed": not (failed or error), "pixels_over_tol": k % 100 if failed else 0, "flip_mean": 0.0,
                   "failures": ["beyond tolerance"] if failed else [], "max_abs": 0, "mean_abs": 0.0, "rmse": 0.0,
                   "psnr": None, "coverage_mismatch": 0, "depth_max_abs": 0.0}
        if error:
            metrics.update({k: None for k in ("max_abs", "pixels_over_tol", "psnr")}, error="worker died",
                           failures=["worker died"])
        return {"name": f"s{k:04d}", "scene": f"s{k:04d}.toml", "metrics": metrics, "composite": f"s{k:04d}.png",
                "thumbs": []}

    rows = [row(k) for k in range(3000)]
    failed = [r["name"] for r in rows if r["metrics"]["failures"] == ["beyond tolerance"]]
    errors = [r["name"] for r in rows if r["metrics"].get("error")]
    page = write_report(tmp_path, rows, written=set())
    dom = dump_dom(page, tmp_path)
    shown = visible_rows(dom)
    assert len(shown) == 50 and {v for v, _ in shown} == {"failed"}  # the first page: the worst
    by_worst = sorted(failed, key=lambda n: (-(int(n[1:]) % 100), n))
    assert [n for _, n in shown] == by_worst[:50]
    assert f"page 1 of {-(-3000 // 50)} (3000 scenes)" in dom
    passed = len(rows) - len(failed) - len(errors)
    assert f"3000 scenes, {passed} passed, {len(failed) + len(errors)} failed (0 expected, {len(errors)} with errors)" in dom
    dom = dump_dom(page, tmp_path, "#verdict=error&per=25&page=2")
    assert visible_rows(dom) == [("error", n) for n in sorted(errors)[25:50]]
    assert f"page 2 of {-(-len(errors) // 25)} ({len(errors)} scenes)" in dom
