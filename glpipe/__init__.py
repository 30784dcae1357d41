"""glpipe: the raster pipeline twice — GLSL on a real OpenGL, and a numpy reference — and the diff.

>>> import glpipe
>>> scene = glpipe.load_scene("phong_sphere")
>>> frame = glpipe.render(scene, backend="gpu")   # Frame: .color (H, W, 4) uint8, .depth (H, W) float32

The names below are imported on first use: ``import glpipe`` itself loads neither numpy nor GL
(the command line and the pytest plugin start without them).
"""
from __future__ import annotations

import sys
import types
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # what type checkers and editors see; at run time __getattr__ imports them
    from .compare import Comparison, compare
    from .errors import ContextError, GlpipeError, GlpipeWarning, SceneError, ShaderError
    from .frame import Frame
    from .playground import Playground
    from .render import render
    from .scene import Scene, load_scene, parse_scene

# exported name -> the submodule defining it
_EXPORTS = {"Comparison": "compare", "compare": "compare", "ContextError": "errors", "GlpipeError": "errors", "GlpipeWarning": "errors",
            "SceneError": "errors", "ShaderError": "errors", "Frame": "frame", "Playground": "playground",
            "render": "render", "Scene": "scene", "load_scene": "scene", "parse_scene": "scene"}

__all__ = sorted(_EXPORTS)
__version__ = "0.1.0"

def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'glpipe' has no attribute {name!r}")
    from importlib import import_module

    # not cached here: the submodule in sys.modules is the one answer (tools that unload and
    # reload modules, pytester among them, then still get one Scene class)
    return getattr(import_module(f".{module}", __name__), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))


class _Package(types.ModuleType):
    """Keeps ``glpipe.render`` and ``glpipe.compare`` the functions: importing the submodules of
    the same names would otherwise set the package's attributes to the modules."""

    def __setattr__(self, name: str, value) -> None:
        if isinstance(value, types.ModuleType) and _EXPORTS.get(name) == name:
            return  # the submodule stays in sys.modules under glpipe.<name>
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
