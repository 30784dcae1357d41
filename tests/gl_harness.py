"""Draw raw clip-space triangles on the real GL and on the reference, one coverage mask each."""
from __future__ import annotations

import numpy as np

from glpipe.cpu import clipping, raster
from glpipe.cpu.state import RasterState, Viewport

_PROGRAMS = {}


def _program(ctx):
    if id(ctx) not in _PROGRAMS:
        _PROGRAMS[id(ctx)] = ctx.program(
            vertex_shader="#version 330 core\nin vec4 p;\nvoid main() { gl_Position = p; }\n",
            fragment_shader="#version 330 core\nout vec4 c;\nvoid main() { c = vec4(1.0); }\n")
    return _PROGRAMS[id(ctx)]


def gpu_coverage(ctx, clip: np.ndarray, size, cull: str = "none") -> np.ndarray:
    """(m, H, W) bool, rows in GL order: pixels each (3, 4) clip-space triangle covers on the GPU."""
    import moderngl

    width, height = size
    prog = _program(ctx)
    fbo = ctx.framebuffer([ctx.renderbuffer(size, 4)])
    vbo = ctx.buffer(np.ascontiguousarray(clip, dtype="f4").tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "4f", "p")])
    fbo.use()
    ctx.viewport = (0, 0, width, height)
    ctx.disable(moderngl.DEPTH_TEST)
    if cull == "none":
        ctx.disable(moderngl.CULL_FACE)
    else:
        ctx.enable(moderngl.CULL_FACE)
        ctx.front_face = "ccw"
        ctx.cull_face = cull
    out = np.zeros((len(clip), height, width), dtype=bool)
    for i in range(len(clip)):
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        vao.render(moderngl.TRIANGLES, vertices=3, first=3 * i)
        out[i] = np.frombuffer(fbo.read(components=1, alignment=1), dtype=np.uint8).reshape(height, width) > 0
    ctx.disable(moderngl.CULL_FACE)
    for obj in (vao, vbo, fbo):
        obj.release()
    return out


def cpu_coverage(clip: np.ndarray, size, cull: str = "none") -> np.ndarray:
    """(m, H, W) bool, rows in GL order: the reference's coverage of each clip-space triangle."""
    width, height = size
    clip = np.asarray(clip, dtype=np.float32)
    m = len(clip)
    clipped, _, source = clipping.clip_triangles(clip, np.zeros((m, 3, 0), dtype=np.float32))
    window = raster.viewport_transform(clipped.reshape(-1, 4), Viewport(0, 0, width, height)).reshape(-1, 3, 3)
    tris = raster.setup_triangles(window, RasterState(cull_enabled=cull != "none", cull_face=cull))
    out = np.zeros((m, height, width), dtype=bool)
    for frags in raster.rasterize(tris, size):
        out[source[tris.index[frags.triangle]], frags.y, frags.x] = True
    return out


def gpu_lines(ctx, segments: np.ndarray, size) -> np.ndarray:
    """(m, H, W) bool, GL row order: the pixels GL_LINES draws for each pixel-centre segment.

    segments : (m, 2, 2) integer pixel coordinates (i, j) of the two ends; each end is placed at
    its pixel's centre.
    """
    import moderngl

    width, height = size
    prog = ctx.program(
        vertex_shader="#version 330 core\nin vec2 p;\nuniform vec2 size;\n"
                      "void main() { gl_Position = vec4((p + 0.5) / size * 2.0 - 1.0, 0.0, 1.0); }\n",
        fragment_shader="#version 330 core\nout vec4 c;\nvoid main() { c = vec4(1.0); }\n")
    prog["size"].value = (float(width), float(height))
    fbo = ctx.framebuffer([ctx.renderbuffer(size, 4)])
    vao = ctx.vertex_array(prog, [(ctx.buffer(np.ascontiguousarray(segments, dtype="f4").tobytes()), "2f", "p")])
    fbo.use()
    ctx.viewport = (0, 0, width, height)
    ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
    out = np.zeros((len(segments), height, width), dtype=bool)
    for k in range(len(segments)):
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        vao.render(moderngl.LINES, vertices=2, first=2 * k)
        out[k] = np.frombuffer(fbo.read(components=1, alignment=1), dtype=np.uint8).reshape(height, width) > 0
    return out
