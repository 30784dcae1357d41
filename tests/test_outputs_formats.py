"""Outputs are in the format their names say: colour by suffix, depth as .npy, 16-bit PNG or TIFF."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

import glpipe
from conftest import SCENES, run_cli

SPHERE = SCENES / "phong_sphere.toml"


@pytest.mark.parametrize("suffix,kind", [(".png", "PNG"), (".jpg", "JPEG"), (".webp", "WEBP"), (".gif", "GIF"),
                                         (".bmp", "BMP"), (".tif", "TIFF")])
def test_render_writes_the_format_its_suffix_names(tmp_path, suffix, kind):
    out = tmp_path / f"x{suffix}"
    result = run_cli("render", SPHERE, "--size", "40x32", "-o", out)
    assert result.returncode == 0, result.stderr
    with Image.open(out) as image:
        assert image.format == kind and image.size == (40, 32)
        pixels = np.asarray(image.convert("RGB")).astype(int)
    expected = glpipe.render(glpipe.load_scene(SPHERE).with_size((40, 32)))
    error = np.abs(pixels - expected.color[..., :3].astype(int))
    # lossless formats give the render's bytes; JPEG and GIF's palette come close
    assert error.max() == 0 if kind in ("PNG", "WEBP", "BMP", "TIFF") else error.mean() < 6


def test_depth_out_formats(tmp_path):
    frame = glpipe.render(glpipe.load_scene(SPHERE).with_size((40, 32)))
    for name in ("d.npy", "d.png", "d.tif"):
        result = run_cli("render", SPHERE, "--size", "40x32", "-o", tmp_path / "x.png", "--depth-out", tmp_path / name)
        assert result.returncode == 0, result.stderr
    assert np.array_equal(np.load(tmp_path / "d.npy"), frame.depth)
    with Image.open(tmp_path / "d.png") as image:
        assert image.mode.startswith("I")  # 16-bit grey
        assert np.array_equal(np.asarray(image).astype(np.int64), np.rint(frame.depth.astype(np.float64) * 65535).astype(np.int64))
    with Image.open(tmp_path / "d.tif") as image:
        assert np.array_equal(np.asarray(image), frame.depth)


@pytest.mark.parametrize("args,fragment", [(["-o", "x.xyz"], "x.xyz: expected an image suffix"),
                                           (["-o", "x.png", "--depth-out", "d.exr"], "d.exr: expected a depth file suffix")])
def test_unknown_suffixes_are_refused_before_rendering(tmp_path, args, fragment):
    result = run_cli("render", SPHERE, *args, cwd=tmp_path)
    assert result.returncode == 2 and fragment in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_compare_composite_as_jpeg_and_a_frame_in_a_notebook(tmp_path):
    assert run_cli("compare", SPHERE, "--size", "32x32", "-o", tmp_path / "c.jpg").returncode == 0
    with Image.open(tmp_path / "c.jpg") as image:
        assert image.format == "JPEG"
    frame = glpipe.render(glpipe.load_scene(SPHERE).with_size((24, 20)))
    data = frame._repr_png_()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    import io

    assert np.array_equal(np.asarray(Image.open(io.BytesIO(data))), frame.color)


def test_version():
    result = run_cli("--version")
    assert result.returncode == 0 and result.stdout.startswith("glpipe ") and result.stdout.split()[1][0].isdigit()


def test_dash_writes_png_to_stdout(tmp_path):
    """`-o -` puts the PNG on stdout (for a pipe), the same picture a file gets; no file named '-'."""
    import io
    import subprocess
    import sys

    from PIL import Image

    cmd = [sys.executable, "-m", "glpipe", "render", "phong_sphere", "--size", "40x30", "-o", "-",
           "--depth-out", str(tmp_path / "d.npy")]
    piped = subprocess.run(cmd, capture_output=True, timeout=120, cwd=tmp_path)
    assert piped.returncode == 0, piped.stderr
    assert not (tmp_path / "-").exists() and (tmp_path / "d.npy").exists()
    picture = np.asarray(Image.open(io.BytesIO(piped.stdout)))
    assert picture.shape == (30, 40, 4)
    assert run_cli("render", "phong_sphere", "--size", "40x30", "-o", tmp_path / "f.png").returncode == 0
    assert np.array_equal(picture, np.asarray(Image.open(tmp_path / "f.png")))
