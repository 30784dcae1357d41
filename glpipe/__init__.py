"""glpipe: the raster pipeline twice — GLSL on a real OpenGL, and a numpy reference — and the diff.

>>> import glpipe
>>> scene = glpipe.load_scene("phong_sphere")
>>> frame = glpipe.render(scene, backend="gpu")   # Frame: .color (H, W, 4) uint8, .depth (H, W) float32
"""
from .compare import Comparison, compare
from .errors import ContextError, GlpipeError, GlpipeWarning, SceneError, ShaderError
from .frame import Frame
from .render import render
from .scene import Scene, load_scene, parse_scene

__all__ = ["Comparison", "ContextError", "Frame", "Playground", "compare", "GlpipeError", "GlpipeWarning", "Scene", "SceneError", "ShaderError", "load_scene",
           "parse_scene", "render"]
__version__ = "0.1.0"


def __getattr__(name):
    # the playground pulls in the GL context code: imported on first use only
    if name == "Playground":
        from .playground import Playground

        return Playground
    raise AttributeError(f"module 'glpipe' has no attribute {name!r}")
