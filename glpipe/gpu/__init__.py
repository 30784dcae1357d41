"""The GPU path: GLSL programs run by a real OpenGL through moderngl, headless (EGL or OSMesa)."""
