"""Every comparison tolerance of glpipe, in one place.

A scene may override any of them in a ``[compare]`` table, and ``glpipe compare`` / ``diff`` on
the command line (``--tol-channel 2`` ...); the command line wins over the scene, the scene over
these defaults.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerance:
    """When two renders count as the same picture.

    channel          a pixel is within tolerance when every channel differs by at most this
                     many 8-bit steps (after the position-deviation search, if radius > 0)
    radius           position deviation: a pixel may match any pixel within this many pixels in
                     the other image (checked both ways), as the conformance suite's
                     intThresholdPositionDeviationCompare
    allowed_fraction share of pixels allowed beyond ``channel``
    allowed_pixels   count of pixels allowed beyond ``channel`` (the larger allowance applies)
    max_abs          no pixel may differ by more than this, anywhere (after the deviation search)
    depth            largest |z_a - z_b| in window z over pixels both cover
    coverage         pixels allowed to be covered in one image and background in the other
    flip_mean        largest mean FLIP error; None: FLIP is reported, never judged
    """

    channel: int = 1
    radius: int = 0
    allowed_fraction: float = 0.001
    allowed_pixels: int = 0
    max_abs: int = 3
    depth: float = 1e-5
    coverage: int = 0
    flip_mean: float | None = None

    def allowed(self, pixel_count: int) -> int:
        """How many pixels may exceed ``channel`` in an image of ``pixel_count`` pixels."""
        return max(self.allowed_pixels, math.floor(self.allowed_fraction * pixel_count))

    def replace(self, **changes) -> "Tolerance":
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})


DEFAULT = Tolerance()
EXACT = Tolerance(channel=0, radius=0, allowed_fraction=0.0, allowed_pixels=0, max_abs=0, depth=0.0, coverage=0)

# kind of each key for the scene loader and the command line: (type, lower bound)
KEYS = {
    "channel": (int, 0), "radius": (int, 0), "allowed_fraction": (float, 0.0), "allowed_pixels": (int, 0),
    "max_abs": (int, 0), "depth": (float, 0.0), "coverage": (int, 0), "flip_mean": (float, 0.0),
}
