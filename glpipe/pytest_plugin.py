"""glpipe's pytest plugin: golden-image tests of your own scenes.

Installed with glpipe (entry point ``pytest11``), it adds the fixture ``render_regression`` and
the option ``--glpipe-regen``::

    def test_my_scene(render_regression):
        render_regression.check("scenes/my_scene.toml")       # a path, a Scene or a Frame

The approved image is ``approved/<name>.png`` beside the test file (``name``: the test's name,
or the one given). The first run writes it and fails saying so: look at it, commit it, run
again. A render that differs beyond the tolerance fails with the metrics and writes the
composite (approved, render, differences) to ``approved/<name>.failed.png``; ``--glpipe-regen``
rewrites the approved images from the current renders (an image whose pixels did not change is
left untouched).

Importing this module costs nothing: glpipe itself is imported when the fixture is first used.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest


def pytest_addoption(parser) -> None:
    group = parser.getgroup("glpipe")
    group.addoption("--glpipe-regen", action="store_true", default=False,
                    help="glpipe: rewrite the approved images of render_regression from the current renders")


class RenderRegression:
    """The ``render_regression`` fixture: ``check`` a render against its approved PNG."""

    def __init__(self, test_file: Path, test_name: str, regen: bool):
        self.folder = Path(test_file).parent / "approved"
        self.test_name = test_name
        self.regen = regen
        self._checked: set[str] = set()

    def check(self, scene: Any, name: str | None = None, backend: str = "gpu", tolerance: Any = None,
              size: tuple[int, int] | None = None) -> Any:
        """Render ``scene`` (a scene file path, a :class:`glpipe.Scene`, or an already rendered
        :class:`glpipe.Frame`) with ``backend`` and compare it with ``approved/<name>.png``.

        ``name``: the image's name (default: the test's, with ``-2``, ``-3``, ... for further
        checks in one test). ``tolerance``: a :class:`glpipe.tolerances.Tolerance` (default: a
        pixel of edge shift and small colour steps, so that an image approved on one driver
        passes on another). ``size = (width, height)`` overrides the scene's. Returns the
        :class:`glpipe.compare.Comparison` when an approved image existed.
        """
        import glpipe
        from glpipe.compare import compare, load_image
        from glpipe.frame import write_png, write_png_if_changed

        name = name or self._next_name()
        frame = scene if isinstance(scene, glpipe.Frame) else glpipe.render(scene, backend=backend, size=size)
        approved = self.folder / f"{name}.png"
        if self.regen or not approved.exists():
            self.folder.mkdir(parents=True, exist_ok=True)
            write_png_if_changed(approved, frame.color)  # an unchanged image keeps its bytes and time stamp
            if self.regen:
                return None
            pytest.fail(f"render_regression: no approved image {approved}: wrote the current render there; "
                        "look at it, commit it and run again", pytrace=False)
        result = compare(load_image(approved), frame.color, tolerance or default_tolerance(), labels=("approved", frame.backend or "render"))
        if not result.passed:
            composite = self.folder / f"{name}.failed.png"
            write_png(composite, result.composite(title=f"{name}: approved vs {frame.backend or 'render'}"))
            values = result.metrics()
            metrics = ", ".join(f"{k} {values[k]:.4g}" if isinstance(values[k], float) else f"{k} {values[k]}"
                                for k in ("max_abs", "mean_abs", "rmse", "psnr", "pixels_over_tol", "flip_mean"))
            pytest.fail(f"render_regression: {name} differs from {approved}: {'; '.join(result.failures)} ({metrics}); "
                        f"composite: {composite}; run pytest --glpipe-regen to approve the new render", pytrace=False)
        return result

    def _next_name(self) -> str:
        base = "".join(c if c.isalnum() or c in "-_." else "_" for c in self.test_name)
        name, k = base, 1
        while name in self._checked:
            k += 1
            name = f"{base}-{k}"
        self._checked.add(name)
        return name


def default_tolerance():
    """A pixel of edge shift, colour steps of 2 and 0.2% of the pixels beyond: what an image
    approved on one OpenGL passes on another (the suite's own golden images use the same)."""
    from glpipe.tolerances import DEFAULT

    return DEFAULT.replace(channel=2, radius=1, allowed_fraction=0.002, max_abs=8)


@pytest.fixture
def render_regression(request) -> RenderRegression:
    """Compare renders with approved PNGs in ``approved/`` beside the test file (see
    :class:`RenderRegression`); ``pytest --glpipe-regen`` rewrites them."""
    return RenderRegression(Path(request.path), request.node.name, request.config.getoption("--glpipe-regen"))
