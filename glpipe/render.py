"""``glpipe.render``: one entry point for both backends."""
from __future__ import annotations

import os
from typing import TYPE_CHECKING

from .errors import GlpipeError
from .frame import Frame

if TYPE_CHECKING:
    from .scene import Scene

BACKENDS = ("gpu", "cpu")


def render(scene: "Scene | str | os.PathLike", backend: str = "gpu", size: tuple[int, int] | None = None,
           gl: str | None = None, ids: bool = False) -> Frame:
    """Render ``scene`` (a Scene or a path) with ``backend``; ``size = (width, height)`` overrides.

    ``gl`` picks the GPU context kind ("auto", "egl", "osmesa"); the CPU backend ignores it.
    ``ids``: the Frame's ``ids`` too, (H, W) uint32 object index + 1 of the opaque object at each
    pixel (0: none).
    """
    from .scene import Scene, load_scene

    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    if size is not None:
        scene = scene.with_size(size)
    if backend == "gpu":
        from .gpu.renderer import get_renderer

        return get_renderer(gl).render(scene, ids)
    if backend == "cpu":
        from .cpu.pipeline import render_scene

        return render_scene(scene, ids)
    raise GlpipeError(f"backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
