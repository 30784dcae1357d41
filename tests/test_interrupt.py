"""Ctrl-C stops a long command within about a second, even inside a long GL draw or numpy loop."""
from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np

from conftest import SCENES

HEAVY_SHADER = """#version 330 core
out vec4 colour;
uniform float u_time;
void main() {
    float v = 0.0;
    for (int i = 0; i < 60000; ++i) { v = fract(v * 1.0001 + sin(float(i) + gl_FragCoord.x)); }
    colour = vec4(v, v, v, 1.0);
}
"""


def interrupt_after(args, seconds, cwd):
    process = subprocess.Popen([sys.executable, "-m", "glpipe", *map(str, args)], cwd=cwd,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    time.sleep(seconds)
    assert process.poll() is None, "the command ended before it could be interrupted"
    sent = time.monotonic()
    process.send_signal(signal.SIGINT)
    stderr = process.communicate(timeout=30)[1]
    return process.returncode, time.monotonic() - sent, stderr


def test_ctrl_c_stops_a_long_cpu_render(tmp_path):
    code, took, stderr = interrupt_after(["render", SCENES / "bump_sphere.toml", "--backend", "cpu", "--size",
                                          "4096x4096", "-o", tmp_path / "out.png"], 2.0, tmp_path)
    assert code == 130 and took < 1.5, (code, took, stderr)
    assert stderr.strip().splitlines()[-1] == "glpipe: interrupted"
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_stops_a_heavy_shader(tmp_path):
    shader = tmp_path / "heavy.frag"
    shader.write_text(HEAVY_SHADER)
    code, took, stderr = interrupt_after(["play", shader, "--size", "1024x1024", "--frames", "20", "-o",
                                          tmp_path / "anim.gif"], 2.0, tmp_path)
    assert code == 130 and took < 1.5, (code, took, stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["heavy.frag"]


def test_a_pass_drawn_in_pieces_is_the_same_picture(gl, tmp_path, monkeypatch):
    """Pieces under the scissor (each at most CALL_SECONDS) change no pixel, derivatives included."""
    from glpipe import playground

    shader = tmp_path / "d.frag"
    shader.write_text("void mainImage(out vec4 c, in vec2 p) { vec2 q = p / iResolution.xy;\n"
                      "  float v = sin(q.x * 40.0) * cos(q.y * 33.0);\n"
                      "  c = vec4(fwidth(v) * 10.0, dFdx(q.x) * 300.0, v * 0.5 + 0.5, 1.0); }\n")
    whole = playground.Playground(shader, size=(300, 200)).render(time=0.5)
    monkeypatch.setattr(playground, "CALL_SECONDS", 1e-9)  # every piece the smallest: 64 x 64
    pieces = playground.Playground(shader, size=(300, 200)).render(time=0.5)
    assert np.array_equal(whole, pieces) and np.ptp(whole[..., 0]) > 50 and np.ptp(whole[..., 2]) > 50
