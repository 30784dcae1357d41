"""glpipe: the raster pipeline twice — GLSL on a real OpenGL, and a numpy reference — and the diff.

>>> import glpipe
>>> scene = glpipe.load_scene("phong_sphere")
>>> frame = glpipe.render(scene, backend="gpu")   # Frame: .color (H, W, 4) uint8, .depth (H, W) float32
"""
import sys
import types

from .errors import ContextError, GlpipeError, SceneError, ShaderError

__all__ = ["Comparison", "ContextError", "Frame", "Playground", "compare", "GlpipeError", "Scene", "SceneError", "ShaderError", "load_scene",
           "parse_scene", "render"]
__version__ = "0.1.0"

# the public names and the modules that define them, imported on first use, so that a command
# starts without what it does not need (`glpipe render` never loads compare.py, and the CLI sets
# numpy's thread count before numpy is imported); the playground pulls in the GL context code
_LAZY = {"Comparison": "compare", "compare": "compare", "Frame": "frame", "render": "render", "Scene": "scene",
         "load_scene": "scene", "parse_scene": "scene", "Playground": "playground"}


def __getattr__(name):
    import importlib

    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    try:  # a submodule not imported yet (glpipe.scene, glpipe.tolerances, ...), as when this file imported them
        return importlib.import_module(f".{name}", __name__)
    except ModuleNotFoundError as exc:
        if exc.name != f"{__name__}.{name}":
            raise
    raise AttributeError(f"module 'glpipe' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """The package module: importing the submodule glpipe.compare (or glpipe.render) binds it as
    the package's attribute of that name; the attribute stays the function, as it always was."""

    def __setattr__(self, name, value):
        if isinstance(value, types.ModuleType) and _LAZY.get(name) == name:
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
