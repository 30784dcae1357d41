"""Ctrl-C stops a long command within about a second, even inside a long GL draw or numpy loop."""
from __future__ import annotations

import signal
import subprocess
import sys
import time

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
