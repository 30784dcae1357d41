"""Compiled twins of the reference's hottest per-fragment loops (numba), and the switch for them.

Each kernel (in _numba_kernels.py) is one loop over fragments doing exactly the float32 (or
integer) operations, in exactly the order, of the numpy function it stands for (named in its
docstring), so the image is the same to the byte with or without them (tests/test_kernels.py
renders scenes both ways). What a kernel cannot do identically stays in numpy: ``np.power`` on
float32 is numpy's own vectorised power, which differs from the C library's ``powf`` in the
last bit, so lighting is split around it.

numba is optional (``pip install glpipe[fast]``). Its start costs about a second of CPU in a
new process (importing numba, then loading the cached machine code; ``cache=True`` keeps it on
disk, so nothing is compiled twice), which one small render does not win back. So by
default (``GLPIPE_KERNELS`` unset) the kernels come on once the process has rendered
AUTO_PIXELS pixels with the reference (long validation runs, the benchmarks); until then, and
without numba, every stage runs its numpy form. ``GLPIPE_KERNELS=1`` turns them on from the
first render, ``GLPIPE_KERNELS=0`` never. The GPU path never imports numba.
"""
from __future__ import annotations

import os

# frame pixels a process renders with the reference for the kernels to pay for numba's start
# (benchmarks/bench_kernel_switch.py, the shipped scenes at 256x256, CPU seconds on minus off:
# +0.67 s at 0.7 M pixels, +0.29 at 1.8 M, -0.06 at 3.5 M, -2.07 at 6.6 M)
AUTO_PIXELS = 3_000_000

# pixels: rendered so far; held: a batch too small to pay for the kernels is being rendered (expect)
_state: dict = {"pixels": 0, "held": False}


def enabled() -> bool:
    """Whether the compiled kernels are used now."""
    on = _state.get("enabled")
    if on is None:
        setting = os.environ.get("GLPIPE_KERNELS", "")
        if setting == "0" or (setting != "1" and (_state["held"] or _state["pixels"] < AUTO_PIXELS)):
            return False
        on = _state["enabled"] = _compile() is not None
    return on


def expect(pixels: int) -> bool:
    """This process is about to render a batch of about ``pixels`` pixels with the reference
    (its frames: a caller that knows no more counts no offscreen pass). With GLPIPE_KERNELS
    unset and no choice made yet: at least AUTO_PIXELS turns the kernels on now (numba starts
    before the first render, not partway through); fewer holds them off until :func:`release`
    (a worker process of one batch never releases). Returns whether the kernels are on."""
    if "enabled" not in _state and os.environ.get("GLPIPE_KERNELS", "") not in ("0", "1"):
        if pixels >= AUTO_PIXELS:
            _state["enabled"] = _compile() is not None
        else:
            _state["held"] = True
    return enabled()


def release() -> None:
    """The batch told of by :func:`expect` is done: the usual rule (AUTO_PIXELS) again."""
    _state["held"] = False


def note_render(pixels: int) -> None:
    """A reference render of ``pixels`` pixels starts (counted toward AUTO_PIXELS)."""
    _state["pixels"] += pixels


def use(on: bool | None) -> bool | None:
    """Turn the kernels on (True) or off (False) for this process, or back to the automatic
    choice (None); returns the setting before, for a later ``use`` to restore. Turning them on
    without numba leaves them off (tests compare both paths with this)."""
    before = _state.get("enabled")
    if on is None:
        _state.pop("enabled", None)
    else:
        _state["enabled"] = bool(on) and _compile() is not None
    return before


def get():
    """The namespace of compiled kernels (only call when :func:`enabled`)."""
    return _state["kernels"]


def _compile():
    if "kernels" not in _state:
        try:
            from . import _numba_kernels
        except ImportError:
            _numba_kernels = None
        _state["kernels"] = _numba_kernels
    return _state["kernels"]

