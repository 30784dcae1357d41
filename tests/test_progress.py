"""render's progress bar: on a terminal, once the job has run GLPIPE_PROGRESS_DELAY seconds; never off one."""
from __future__ import annotations

import fcntl
import os
import pty
import struct
import subprocess
import sys
import termios

from conftest import SCENES, run_cli


def _on_a_terminal(*args, delay: str) -> tuple[int, str]:
    """Run ``python -m glpipe ARGS`` with stdout and stderr on a pseudo-terminal of 100 columns."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a new pty is 0 columns wide
    env = dict(os.environ, GLPIPE_PROGRESS_DELAY=delay)
    process = subprocess.Popen([sys.executable, "-m", "glpipe", *map(str, args)], stdin=slave, stdout=slave,
                               stderr=slave, env=env)
    os.close(slave)
    out = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not chunk:
            break
        out += chunk
    os.close(master)
    return process.wait(timeout=120), out.decode("utf-8", "replace")


def test_a_render_shows_its_stages_on_a_terminal(tmp_path):
    code, shown = _on_a_terminal("render", SCENES / "phong_sphere.toml", "-o", tmp_path / "a.png", "--backend", "cpu",
                                 "--size", "64x64", delay="0")
    assert code == 0 and (tmp_path / "a.png").exists()
    assert "render (cpu), rendering 0/2" in shown and "encoding 1/2" in shown, shown
    # leave=False: the bar's line is cleared at the end
    assert shown.endswith(" \r"), repr(shown[-80:])


def test_no_bar_before_the_delay_nor_off_a_terminal(tmp_path):
    code, shown = _on_a_terminal("render", SCENES / "phong_sphere.toml", "-o", tmp_path / "b.png", "--size", "32x32",
                                 delay="60")
    assert code == 0 and shown == "", repr(shown)
    piped = run_cli("render", SCENES / "phong_sphere.toml", "-o", tmp_path / "c.png", "--size", "32x32",
                    env={"GLPIPE_PROGRESS_DELAY": "0"})
    assert piped.returncode == 0 and piped.stderr == ""
