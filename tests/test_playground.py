"""The shader playground: exact pixels, uniforms per frame, sequences and GIFs, errors at the
user's lines, --watch, multi-pass feedback, and every example script."""
from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import pytest
from PIL import Image

import glpipe
from conftest import ROOT, run_cli

GRADIENT = """void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    fragColor = vec4(fragCoord / iResolution.xy, 0.0, 1.0);
}
"""


def write(folder, name, text):
    path = folder / name
    path.write_text(text)
    return path


def unorm8(x):
    """GL's float -> 8-bit conversion: round(clamp(x) * 255)."""
    return np.floor(np.clip(x, 0, 1) * 255 + 0.5).astype(int)


def test_exact_ties_round_to_even_on_both_backends(gl, tmp_path):
    """Colours exactly halfway between two 8-bit steps, (k + 1/2) / 255: the GPU rounds the
    float32 product to even (measured), and so does the reference's conversion."""
    from glpipe.cpu.state import float_to_unorm8

    shader = """void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    float v = (floor(fragCoord.x) + 0.5) / 255.0;
    fragColor = vec4(v, v, v, 1.0);
}
"""
    image = glpipe.Playground(write(tmp_path, "ties.frag", shader), size=(255, 1)).render()
    v = ((np.arange(255, dtype=np.float32) + np.float32(0.5)) / np.float32(255)).astype(np.float32)
    even = np.rint(v * np.float32(255)).astype(int)
    assert (even % 2 == 0).all() and (even != unorm8(v)).sum() > 100  # half-up would differ at these
    assert np.array_equal(image[0, :, 0].astype(int), even)
    assert np.array_equal(float_to_unorm8(v).astype(int), even)


def test_gradient_exact_bytes_and_orientation(gl, tmp_path):
    pg = glpipe.Playground(write(tmp_path, "g.frag", GRADIENT), size=(40, 30))
    image = pg.render()
    assert image.shape == (30, 40, 4) and image.dtype == np.uint8
    for row, col in [(0, 0), (0, 39), (29, 0), (12, 17), (29, 39)]:
        # fragCoord: origin bottom-left, centres at +0.5; row 0 of the image is the top
        x, y = col + 0.5, 30 - row - 0.5
        assert image[row, col, 0] == unorm8(x / 40), (row, col)
        assert image[row, col, 1] == unorm8(y / 30), (row, col)
        assert image[row, col, 2] == 0 and image[row, col, 3] == 255


def test_cli_gradient_png(tmp_path):
    out = tmp_path / "g.png"
    result = run_cli("play", write(tmp_path, "g.frag", GRADIENT), "-o", out, "--size", "16x8")
    assert result.returncode == 0, result.stderr
    image = np.asarray(Image.open(out))
    assert image[0, 0, 1] == unorm8(7.5 / 8) and image[7, 15, 0] == unorm8(15.5 / 16)


def test_plain_shader_with_glslviewer_uniforms(gl, tmp_path):
    shader = write(tmp_path, "plain.frag", """#version 330 core
uniform vec2 u_resolution;
uniform float u_time;
uniform int u_frame;
uniform vec3 u_tint;
out vec4 color;
void main() {
    color = vec4(u_time / 10.0, float(u_frame) / 255.0, u_tint.z, gl_FragCoord.x / u_resolution.x);
}
""")
    pg = glpipe.Playground(shader, size=(4, 4))
    pg.uniforms["u_tint"] = (0.0, 0.0, 0.5)
    images = list(pg.frames(3, fps=2.0))
    for k, image in enumerate(images):
        assert image[0, 0, 0] == unorm8(k / 2.0 / 10.0) and image[0, 0, 1] == k and image[0, 0, 2] == unorm8(0.5)
    assert images[0][0, 3, 3] == unorm8(3.5 / 4)


def test_shadertoy_time_frame_and_rate_advance(gl, tmp_path):
    shader = write(tmp_path, "t.frag", """void mainImage(out vec4 o, in vec2 c) {
    o = vec4(iTime / 4.5, float(iFrame) / 255.0, iTimeDelta, iFrameRate / 255.0);
}
""")
    pg = glpipe.Playground(shader, size=(2, 2), keep_alpha=True)   # alpha carries iFrameRate here
    images = list(pg.frames(4, fps=5.0, start=1.0))
    for k, image in enumerate(images):
        assert image[0, 0, 0] == unorm8((1.0 + k / 5.0) / 4.5)
        assert image[0, 0, 1] == k
        assert image[0, 0, 3] == 5
    assert images[0][0, 0, 2] == 0 and images[2][0, 0, 2] == unorm8(0.2)


def test_gif_frames_and_delay(tmp_path):
    out = tmp_path / "anim.gif"
    shader = write(tmp_path, "t.frag", "void mainImage(out vec4 o, in vec2 c) { o = vec4(fract(iTime), 0.0, 0.0, 1.0); }\n")
    result = run_cli("play", shader, "-o", out, "--size", "8x8", "--frames", "5", "--fps", "10")
    assert result.returncode == 0, result.stderr
    gif = Image.open(out)
    assert gif.n_frames == 5 and gif.info["duration"] == 100
    reds = []
    for k in range(5):
        gif.seek(k)
        reds.append(np.asarray(gif.convert("RGB"))[0, 0, 0])
    assert reds == sorted(reds) and reds[0] < reds[-1]


def test_png_sequence_and_apng(tmp_path):
    shader = write(tmp_path, "t.frag", "void mainImage(out vec4 o, in vec2 c) { o = vec4(float(iFrame) / 255.0); }\n")
    assert run_cli("play", shader, "-o", tmp_path / "f_%03d.png", "--size", "4x4", "--frames", "3").returncode == 0
    for k in range(3):
        assert np.asarray(Image.open(tmp_path / f"f_{k:03d}.png"))[0, 0, 0] == k
    assert run_cli("play", shader, "-o", tmp_path / "a.png", "--size", "4x4", "--frames", "3", "--fps", "4").returncode == 0
    apng = Image.open(tmp_path / "a.png")
    assert getattr(apng, "n_frames", 1) == 3


def test_compile_error_lines_in_both_forms(tmp_path):
    shadertoy = write(tmp_path, "toy.frag", "// a comment\n\nvoid mainImage(out vec4 o, in vec2 c) {\n    o = vec4(1.0);\n    o += undefined_thing;\n}\n")
    result = run_cli("play", shadertoy, "-o", tmp_path / "x.png", "--size", "4x4")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "toy.frag:5: error:" in result.stderr, result.stderr
    plain = write(tmp_path, "plain.frag", "#version 330 core\nout vec4 c;\nvoid main() {\n    c = vec4(nope);\n}\n")
    result = run_cli("play", plain, "-o", tmp_path / "x.png", "--size", "4x4")
    assert result.returncode == 2 and "plain.frag:4: error:" in result.stderr, result.stderr
    no_version = write(tmp_path, "nov.frag", "out vec4 c;\nvoid main() {\n    c = vec4(1.0) * bad;\n}\n")
    result = run_cli("play", no_version, "-o", tmp_path / "x.png", "--size", "4x4")
    assert result.returncode == 2 and "nov.frag:3: error:" in result.stderr, result.stderr
    assert not (tmp_path / "x.png").exists()


def test_compile_error_through_include(tmp_path):
    write(tmp_path, "lib.glsl", "vec3 tint() {\n    return vec3(1.0);\n}\nfloat broken() { return missing_value; }\n")
    shader = write(tmp_path, "inc.frag", '#include "lib.glsl"\nvoid mainImage(out vec4 o, in vec2 c) {\n    o = vec4(tint() * broken(), 1.0);\n}\n')
    result = run_cli("play", shader, "-o", tmp_path / "x.png", "--size", "4x4")
    assert result.returncode == 2 and "lib.glsl:4: error:" in result.stderr, result.stderr


def test_uniform_option_and_channels(tmp_path):
    image = np.zeros((2, 2, 3), dtype=np.uint8)
    image[:] = (0, 128, 255)
    Image.fromarray(image).save(tmp_path / "tex.png")
    shader = write(tmp_path, "u.frag", """uniform float u_gain;
uniform vec3 u_color;
void mainImage(out vec4 o, in vec2 c) {
    o = vec4(u_color * u_gain, 1.0) + 0.0 * texture(iChannel1, c / iResolution.xy);
    o.b = texture(iChannel1, vec2(0.5)).b * iChannelResolution[1].x / 2.0;
}
""")
    out = tmp_path / "u.png"
    result = run_cli("play", shader, "-o", out, "--size", "4x4", "--uniform", "u_gain=0.5", "--uniform", "u_color=1,0.4,0",
                     "--channel1", tmp_path / "tex.png")
    assert result.returncode == 0, result.stderr
    pixel = np.asarray(Image.open(out))[0, 0]
    assert tuple(pixel[:3]) == (unorm8(0.5), unorm8(0.2), 255)
    bad = run_cli("play", shader, "-o", out, "--uniform", "u_gain")
    assert bad.returncode == 2 and "NAME=VALUE" in bad.stderr


def test_buffer_feedback(gl, tmp_path):
    """Buffer A adds 0.11 to its previous frame; the image shows A. Float buffers keep every step."""
    buffer_a = write(tmp_path, "a.frag", "void mainImage(out vec4 o, in vec2 c) {\n"
                     "    o = texture(iChannel0, c / iResolution.xy) + vec4(0.11);\n}\n")
    image = write(tmp_path, "img.frag", "void mainImage(out vec4 o, in vec2 c) {\n"
                  "    o = vec4(texture(iChannel0, c / iResolution.xy).rgb, 1.0);\n}\n")
    pg = glpipe.Playground(image, size=(4, 4), channels=["A"], buffers={"A": buffer_a})
    values = [pg.render(time=k / 10)[0, 0, 0] for k in range(4)]
    assert values == [unorm8(0.11 * (k + 1)) for k in range(4)]


def test_watch_renders_again_on_change(tmp_path):
    shader = write(tmp_path, "w.frag", "void mainImage(out vec4 o, in vec2 c) { o = vec4(0.2, 0.0, 0.0, 1.0); }\n")
    out = tmp_path / "w.png"
    env = dict(os.environ)
    proc = subprocess.Popen([sys.executable, "-m", "glpipe", "play", str(shader), "-o", str(out), "--size", "4x4", "--watch"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        def wait_for(predicate, timeout=30):
            end = time.time() + timeout
            while time.time() < end:
                if predicate():
                    return True
                time.sleep(0.1)
            return False

        def red():
            try:
                return int(np.asarray(Image.open(out))[0, 0, 0])
            except Exception:
                return None

        assert wait_for(lambda: red() == unorm8(0.2))
        time.sleep(0.3)
        # a compile error is reported and watching goes on
        shader.write_text("void mainImage(out vec4 o, in vec2 c) { o = vec4(oops); }\n")
        time.sleep(1.0)
        shader.write_text("void mainImage(out vec4 o, in vec2 c) { o = vec4(0.8, 0.0, 0.0, 1.0); }\n")
        assert wait_for(lambda: red() == unorm8(0.8))
        assert proc.poll() is None  # still watching
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=10)
    assert "w.frag:1: error:" in err


EXAMPLES = sorted((ROOT / "examples" / "playground").glob("*.py"))
EXAMPLES = [p for p in EXAMPLES if p.stem != "common"]


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_examples_run(tmp_path, script):
    result = subprocess.run([sys.executable, str(script), "--size", "96x64", "--out", str(tmp_path), "--frames", "3"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    outputs = list(tmp_path.iterdir())
    assert outputs, "the example wrote nothing"
    for path in outputs:
        image = Image.open(path)
        assert image.size == (96, 64)
        assert np.asarray(image.convert("RGB")).std() > 3  # a picture, not a blank


@pytest.mark.parametrize("suffix", [".mp4", ".webm"])
def test_play_writes_a_video(tmp_path, suffix):
    """--frames into .mp4 (H.264) or .webm (VP9): every frame, the shader's colour within the
    codec's loss, an odd size padded to even."""
    import imageio_ffmpeg

    shader = tmp_path / "s.frag"
    shader.write_text("void mainImage(out vec4 c, in vec2 p) { c = vec4(1.0, 0.5, 0.25 * floor(iTime * 4.0), 1.0); }")
    out = tmp_path / f"clip{suffix}"
    r = run_cli("play", shader, "-o", out, "--frames", "4", "--fps", "4", "--size", "33x20")
    assert r.returncode == 0, r.stderr
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8).reshape(20, 34, 3) for f in reader]
    assert meta["size"] == (34, 20) and len(frames) == 4
    for k, frame in enumerate(frames):
        expected = np.array([255, 127.5, 255 * min(1.0, 0.25 * k)])
        assert np.abs(frame.reshape(-1, 3).mean(axis=0) - expected).max() < 12, (k, frame.reshape(-1, 3).mean(axis=0))


def test_play_video_without_the_extra_is_a_clear_error(tmp_path, monkeypatch, capsys):
    from glpipe import cli

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # as if not installed
    shader = tmp_path / "s.frag"
    shader.write_text("void mainImage(out vec4 c, in vec2 p) { c = vec4(1.0); }")
    code = cli.main(["play", str(shader), "-o", str(tmp_path / "v.mp4"), "--frames", "2", "--size", "8x8"])
    err = capsys.readouterr().err
    assert code == 2 and "pip install 'glpipe[video]'" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "v.mp4").exists()
