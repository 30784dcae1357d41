"""The comparison catches what it should and tolerates what the thresholds say, exactly."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from PIL import Image

import glpipe
from glpipe.compare import channel_error, compare, deviation_at, flip_error
from glpipe.frame import Frame
from glpipe.tolerances import DEFAULT, EXACT
from conftest import SCENES, run_cli

H, W = 48, 64


def flat_image(value=(40, 80, 120, 255)):
    img = np.zeros((H, W, 4), dtype=np.uint8)
    img[:] = value
    return img


def frame(color, depth=None):
    if depth is None:
        depth = np.full(color.shape[:2], 0.5, dtype=np.float32)
    return Frame(color, depth.astype(np.float32), "test")


def edge_image(x):
    img = flat_image((0, 0, 0, 255))
    img[:, x:] = (200, 200, 200, 255)
    return img


def test_identical_images():
    a = flat_image()
    r = compare(a, a.copy())
    assert r.passed and r.max_abs == 0 and r.mean_abs == 0 and r.rmse == 0 and r.psnr is None
    assert r.pixels_over_tol == 0 and r.flip_mean == 0.0
    assert r.coverage_mismatch is None and r.depth_max_abs is None


def test_metrics_by_hand():
    a = flat_image((0, 0, 0, 255))
    b = a.copy()
    b[3, 5, 0] = 10
    r = compare(a, b, EXACT)
    n = H * W * 4
    assert r.max_abs == 10 and r.pixels_over_tol == 1
    assert math.isclose(r.mean_abs, 10 / n)
    assert math.isclose(r.rmse, math.sqrt(100 / n))
    assert math.isclose(r.psnr, 20 * math.log10(255 / math.sqrt(100 / n)))
    assert not r.passed and r.flip_mean > 0


def test_one_pixel_change_tolerated_or_detected_as_thresholds_say():
    a = flat_image()
    b = a.copy()
    b[10, 10, 1] += 2
    # default: channel 1, 0.1% of 3072 pixels = 3 allowed beyond it, max 3 anywhere
    r = compare(a, b)
    assert r.pixels_over_tol == 1 and r.allowed_pixels == 3 and r.passed
    assert not compare(a, b, EXACT).passed
    assert compare(a, b, EXACT.replace(channel=2, max_abs=2)).passed
    b[10, 10, 1] += 2  # now 4 steps: beyond max_abs 3
    r = compare(a, b)
    assert not r.passed and any("differs by 4" in f for f in r.failures)


def test_colour_off_by_two_everywhere():
    a = flat_image()
    b = a.copy()
    b[..., 0] += 2
    assert compare(a, b).pixels_over_tol == H * W and not compare(a, b).passed
    assert compare(a, b, DEFAULT.replace(channel=2)).passed


def test_shifted_edge_needs_position_deviation():
    a, b = edge_image(30), edge_image(31)
    strict = compare(a, b)
    assert strict.pixels_over_tol == H and not strict.passed
    deviating = compare(a, b, DEFAULT.replace(radius=1))
    assert deviating.pixels_over_tol == 0 and deviating.passed
    # two pixels of shift are beyond a radius of one: both columns between the edges fail
    assert compare(a, edge_image(32), DEFAULT.replace(radius=1)).pixels_over_tol == 2 * H


def test_position_deviation_checks_both_ways():
    a = flat_image((0, 0, 0, 255))
    b = a.copy()
    b[20, 20] = (255, 255, 255, 255)  # a dot only in b: no pixel of a matches it
    assert channel_error(a, b, radius=2)[20, 20] == 255
    assert channel_error(b, a, radius=2)[20, 20] == 255


def test_depth_change_and_coverage():
    color = flat_image()
    depth = np.full((H, W), 0.5, dtype=np.float32)
    near = depth.copy()
    near[5, 5] -= 2e-5
    r = compare(frame(color, depth), frame(color, near))
    assert not r.passed and math.isclose(r.depth_max_abs, 2e-5, rel_tol=1e-3)
    close = depth.copy()
    close[5, 5] -= 5e-6
    assert compare(frame(color, depth), frame(color, close)).passed
    hole = depth.copy()
    hole[7, 9] = 1.0  # background in one image only
    r = compare(frame(color, depth), frame(color, hole))
    assert r.coverage_mismatch == 1 and not r.passed
    assert compare(frame(color, depth), frame(color, hole), DEFAULT.replace(coverage=1)).passed


def test_flip_regions_equal_full_evaluation():
    import flip_evaluator

    rng = np.random.default_rng(1)
    a = rng.integers(0, 256, (160, 200, 3), dtype=np.uint8)
    b = a.copy()
    b[20:24, 30:33] = rng.integers(0, 256, (4, 3, 3))
    b[120, 170] = 255 - b[120, 170]
    mean, error = flip_error(a, b)
    full, full_mean, _ = flip_evaluator.evaluate(a.astype(np.float32) / 255, b.astype(np.float32) / 255, "LDR",
                                                 applyMagma=False, parameters={"ppd": 67.0})
    assert mean > 0
    assert abs(mean - full_mean) < 1e-6
    assert np.abs(error - full[..., 0]).max() < 1e-5


def test_flip_of_scattered_and_clustered_differences_equals_full_evaluation():
    """Many groups of windows (isolated pixels, pairs just within and beyond a reach, a block,
    pixels at the borders): the map and mean are those of one evaluation of the whole image."""
    import flip_evaluator

    rng = np.random.default_rng(4)
    a = rng.integers(0, 256, (150, 230, 3), dtype=np.uint8)
    b = a.copy()
    # FLIP reaches 10 pixels at 67 ppd: pairs 20, 21 and 22 pixels apart, a diagonal pair, borders
    points = [(0, 0), (149, 229), (0, 120), (75, 0), (40, 40), (40, 60), (40, 81), (40, 103), (90, 90), (91, 91)]
    points += [tuple(p) for p in rng.integers((0, 0), (150, 230), (25, 2))]
    for y, x in points:
        b[y, x] = 255 - b[y, x]
    b[100:110, 150:170] = rng.integers(0, 256, (10, 20, 3))
    mean, error = flip_error(a, b)
    full, full_mean, _ = flip_evaluator.evaluate(a.astype(np.float32) / 255, b.astype(np.float32) / 255, "LDR",
                                                 applyMagma=False, parameters={"ppd": 67.0})
    assert (error > 0).sum() > 5000
    assert abs(mean - full_mean) < 1e-6 and np.abs(error - full[..., 0]).max() < 1e-5


@pytest.mark.parametrize("radius", [1, 2])
def test_deviation_at_differing_pixels_equals_the_whole_image_search(radius):
    rng = np.random.default_rng(radius)
    a = rng.integers(0, 256, (30, 40, 4), dtype=np.uint8)
    b = a.copy()
    b[rng.random((30, 40)) < 0.2] += np.uint8(3)
    b[:, 10:] = a[:, 9:-1]  # a shifted part
    ys, xs = np.nonzero((a != b).any(axis=2))
    full = channel_error(a, b, radius)
    assert full.max() > 0 and (full[(a == b).all(axis=2)] == 0).all()
    assert np.array_equal(deviation_at(a, b, ys, xs, radius), full[ys, xs])


def test_mismatched_sizes_are_an_error():
    with pytest.raises(glpipe.GlpipeError, match="expected the same size"):
        compare(np.zeros((4, 4, 4), np.uint8), np.zeros((4, 5, 4), np.uint8))


def test_composite_has_captioned_panels():
    a, b = edge_image(30), edge_image(31)
    r = compare(frame(a), frame(b))
    picture = r.composite("edge")
    assert picture.dtype == np.uint8 and picture.shape[2] == 3
    # small images are zoomed to at least 224 pixels per panel; five panels without a depth difference
    assert picture.shape[1] >= 5 * 224
    # the shifted column is red in the mask panel: 64 pixels wide zoom 4x to 256, so 48*4 rows by 4 columns
    red = (picture == (255, 0, 0)).all(axis=2)
    assert red.sum() == (H * 4) * 4
    # a depth difference adds the sixth panel
    depth = np.full((H, W), 0.5, np.float32)
    depth2 = depth.copy()
    depth2[0, 0] = 0.25
    assert compare(frame(a, depth), frame(a, depth2)).composite().shape[1] > picture.shape[1]


def test_compare_cli_json_and_outputs(tmp_path):
    out, metrics = tmp_path / "c.png", tmp_path / "m.json"
    result = run_cli("compare", SCENES / "phong_sphere.toml", "-o", out, "--json", metrics, "--size", "64x64")
    assert result.returncode == 0, result.stderr
    data = json.loads(metrics.read_text())
    scene = data["scenes"][str(SCENES / "phong_sphere.toml")]
    for key in ("max_abs", "mean_abs", "rmse", "psnr", "pixels_over_tol", "coverage_mismatch", "depth_max_abs",
                "flip_mean", "passed"):
        assert key in scene
    assert data["passed"] is True and scene["coverage_mismatch"] == 0
    assert Image.open(out).size[0] >= 5 * 224
    assert "phong_sphere" in result.stdout and "ok" in result.stdout


def test_compare_cli_exit_1_when_a_scene_fails(tmp_path):
    result = run_cli("compare", SCENES / "eight_lights.toml", "--size", "96x72", "--tol-depth", "0",
                     "--json", tmp_path / "m.json")
    assert result.returncode == 1
    assert "FAILED" in result.stdout and "depth differs" in result.stdout


def test_compare_scene_tolerance_table(tmp_path):
    text = (SCENES / "eight_lights.toml").read_text() + "\n[compare]\ndepth = 0.0\n"
    (tmp_path / "strict.toml").write_text(text)
    assert run_cli("compare", tmp_path / "strict.toml", "--size", "96x72", "--mode", "tolerance").returncode == 1
    # the command line wins over the scene
    assert run_cli("compare", tmp_path / "strict.toml", "--size", "96x72", "--tol-depth", "1e-5").returncode == 0


def test_compare_cli_bad_input(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[compare]\nchannel = -1\n")
    result = run_cli("compare", bad)
    assert result.returncode == 2 and "compare.channel" in result.stderr
    result = run_cli("compare", SCENES / "phong_sphere.toml", SCENES / "trefoil.toml", "-o", tmp_path / "x.png")
    assert result.returncode == 2 and "--out-dir" in result.stderr


def test_compare_out_dir(tmp_path):
    result = run_cli("compare", SCENES / "phong_sphere.toml", SCENES / "trefoil.toml", "--out-dir", tmp_path / "d",
                     "--size", "48x48")
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in (tmp_path / "d").iterdir()) == ["phong_sphere.png", "trefoil.png"]


def test_diff_cli(tmp_path):
    a, b = edge_image(30), edge_image(31)
    Image.fromarray(a).save(tmp_path / "a.png")
    Image.fromarray(b).save(tmp_path / "b.png")
    Image.fromarray(a[:10]).save(tmp_path / "small.png")
    (tmp_path / "text.png").write_text("not a png")
    assert run_cli("diff", tmp_path / "a.png", tmp_path / "a.png").returncode == 0
    result = run_cli("diff", tmp_path / "a.png", tmp_path / "b.png", "-o", tmp_path / "d.png", "--json", tmp_path / "d.json")
    assert result.returncode == 1 and (tmp_path / "d.png").exists()
    assert json.loads((tmp_path / "d.json").read_text())["pixels_over_tol"] == H
    assert run_cli("diff", tmp_path / "a.png", tmp_path / "b.png", "--tol-radius", "1").returncode == 0
    size = run_cli("diff", tmp_path / "a.png", tmp_path / "small.png")
    assert size.returncode == 2 and "small.png" in size.stderr and "64x48" in size.stderr
    broken = run_cli("diff", tmp_path / "a.png", tmp_path / "text.png")
    assert broken.returncode == 2 and "text.png: cannot read image" in broken.stderr and "Traceback" not in broken.stderr


def test_output_folder_that_cannot_be_made_is_exit_2(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    for option in ("--out-dir", "--report"):
        result = run_cli("compare", SCENES / "phong_sphere.toml", "--size", "32x32", option, blocker / "out")
        assert result.returncode == 2 and "Traceback" not in result.stderr
        assert "a-file/out: cannot create the output folder: Not a directory" in result.stderr.strip().splitlines()[-1]
    result = run_cli("render", SCENES / "phong_sphere.toml", "--size", "32x32", "-o", blocker / "x.png")
    assert result.returncode == 2 and "cannot create the output folder" in result.stderr


def test_connected_cells_by_hand():
    from glpipe.compare import connected_cells

    grid = np.array([[1, 1, 0, 0, 1],
                     [0, 0, 0, 0, 1],
                     [0, 1, 0, 0, 0],
                     [1, 0, 0, 1, 1],
                     [0, 0, 1, 0, 0]], dtype=bool)
    labels = connected_cells(grid)
    # 8-connected: the top-left pair, the right column pair, the diagonal chain (2,1)-(3,0),
    # and (3,3)-(3,4)-(4,2) through the diagonal (4,2)-(3,3)
    groups = {frozenset(zip(*np.nonzero(labels == k))) for k in range(1, labels.max() + 1)}
    assert groups == {frozenset({(0, 0), (0, 1)}), frozenset({(0, 4), (1, 4)}), frozenset({(2, 1), (3, 0)}),
                      frozenset({(3, 3), (3, 4), (4, 2)})}
    assert (labels[~grid] == 0).all()
    spiral = np.zeros((9, 9), dtype=bool)  # one long snake: many passes of the propagation
    spiral[0, :] = spiral[:, 8] = spiral[8, :] = spiral[2:, 0] = spiral[2, :7] = spiral[2:7, 6] = True
    assert connected_cells(spiral).max() == 1


def test_progress_bar_on_a_terminal_only():
    """On a terminal, comparing several scenes shows tqdm's bar on stderr; piped, stderr stays clean."""
    import fcntl
    import os
    import select
    import struct
    import subprocess
    import sys
    import termios

    scenes = [SCENES / "phong_sphere.toml", SCENES / "trefoil.toml"]
    primary, secondary = os.openpty()
    fcntl.ioctl(secondary, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a 100-column terminal
    seen = b""
    try:
        process = subprocess.Popen([sys.executable, "-m", "glpipe", "compare", *map(str, scenes), "--size", "32x32"],
                                   stdout=subprocess.DEVNULL, stderr=secondary)
        os.close(secondary)
        while True:  # read while the command runs: reading fails (EIO) once its end is closed
            if select.select([primary], [], [], 0.2)[0]:
                try:
                    seen += os.read(primary, 65536)
                except OSError:
                    break
            elif process.poll() is not None:
                break
        process.wait(timeout=120)
    finally:
        os.close(primary)
    assert process.returncode == 0
    assert b"compare" in seen and b"scene" in seen and b"2/2" in seen
    piped = run_cli("compare", *scenes, "--size", "32x32")
    assert piped.returncode == 0 and piped.stderr == ""


def test_compare_and_report_do_not_import_each_other_at_load():
    """report.py owns the panel colours; compare.py reaches report only inside composite()."""
    import ast

    from conftest import ROOT

    for module, other in (("compare", "report"), ("report", "compare")):
        tree = ast.parse((ROOT / "glpipe" / f"{module}.py").read_text())
        top = [node for node in tree.body if isinstance(node, ast.ImportFrom)]
        assert not any(node.module == other for node in top), f"{module}.py imports {other} at load"
    from glpipe import report

    assert report.RED == (255, 0, 0) and report.GREEN_SAME != report.GREEN_CLOSE


def test_picture_names_never_collide():
    """Stems are unique across every file a scene's pictures use (SCENE.png, SCENE.a.png, ...),
    ignoring case, so no scene's picture overwrites another's."""
    from glpipe.cli import _unique_stems

    assert _unique_stems(["x.a.toml", "x.toml", "X.toml", "d/x.toml", "y.toml"]) == ["x.a", "x-2", "X-3", "x-4", "y"]


def test_out_dir_and_report_may_share_a_folder(tmp_path):
    result = run_cli("compare", SCENES / "phong_sphere.toml", "--out-dir", tmp_path / "d", "--report", tmp_path / "d",
                     "--size", "16x16")
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in (tmp_path / "d").iterdir()) == [
        "index.html", "phong_sphere.a.png", "phong_sphere.b.png", "phong_sphere.mask.png", "phong_sphere.png"]
