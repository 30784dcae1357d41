"""GPU path speed: glpipe's steady-state frame against a minimal moderngl loop, side by side.

Scene: icosphere subdivisions=5 (20,480 triangles), one directional light, Phong, colour and depth
read back to numpy, at 512x512 and 1024x1024. The baseline below is the least code that draws
the same picture with moderngl; both run interleaved in one process so machine noise hits both.
Also times the whole process `glpipe render SCENE -o OUT.png` (start-up included).

    .venv/bin/python benchmarks/bench_gpu.py [--frames 40] [--processes 7]
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import glpipe  # noqa: E402
from glpipe import camera  # noqa: E402
from glpipe.gpu.renderer import get_renderer  # noqa: E402

SCENE_TEMPLATE = """
[render]
size = [{w}, {h}]
shading = "phong"
[camera]
eye = [0.0, 0.0, 3.0]
[[lights]]
type = "directional"
direction = [-1.0, -1.0, -2.0]
[[objects]]
mesh = "icosphere"
params = {{ subdivisions = {s} }}
[objects.material]
diffuse = [0.8, 0.2, 0.2]
"""
SCENE = SCENE_TEMPLATE.replace("{s}", "5")

VERT = """#version 330 core
uniform mat4 mvp; in vec3 p; in vec3 n; out vec3 wp; out vec3 wn;
void main() { gl_Position = mvp * vec4(p, 1.0); wp = p; wn = n; }"""
FRAG = """#version 330 core
uniform vec3 L; uniform vec3 eye; uniform float shininess; uniform vec3 ambient; uniform vec3 kd; uniform vec3 ks;
in vec3 wp; in vec3 wn; out vec4 c;
void main() {
  vec3 N = normalize(wn); vec3 V = normalize(eye - wp); float d = max(dot(N, L), 0.0);
  float s = d > 0.0 ? pow(max(dot(reflect(-L, N), V), 0.0), shininess) : 0.0;
  c = vec4(clamp(ambient + kd * d + ks * s, 0.0, 1.0), 1.0);
}"""


class MinimalLoop:
    """The baseline: one program, one VAO, one FBO, draw and read back."""

    def __init__(self, ctx, scene):
        self.ctx = ctx
        mesh = scene.objects[0].load_mesh()
        self.size = scene.size
        self.prog = ctx.program(vertex_shader=VERT, fragment_shader=FRAG)
        vbo_p = ctx.buffer(mesh.positions.tobytes())
        vbo_n = ctx.buffer(mesh.normals.tobytes())
        ibo = ctx.buffer(mesh.faces.astype("u4").tobytes())
        self.vao = ctx.vertex_array(self.prog, [(vbo_p, "3f", "p"), (vbo_n, "3f", "n")], index_buffer=ibo, index_element_size=4)
        self.fbo = ctx.framebuffer([ctx.renderbuffer(self.size, 4)], ctx.depth_renderbuffer(self.size))
        view, proj = camera.camera_matrices(scene.camera, self.size)
        self.mvp = (proj @ view).astype("f4")
        self.prog["L"].value = tuple(np.array([1.0, 1.0, 2.0]) / np.sqrt(6.0))
        self.prog["eye"].value = (0.0, 0.0, 3.0)
        # the material comes from the scene file, so it is uniforms here too, as in any such renderer
        self.prog["shininess"].value = 32.0
        self.prog["ambient"].value = (0.16, 0.04, 0.04)
        self.prog["kd"].value = (0.8, 0.2, 0.2)
        self.prog["ks"].value = (0.5, 0.5, 0.5)

    def frame(self):
        import moderngl

        ctx, (w, h) = self.ctx, self.size
        self.fbo.use()
        ctx.viewport = (0, 0, w, h)
        self.fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        self.prog["mvp"].write(self.mvp.T.tobytes())
        self.vao.render(moderngl.TRIANGLES)
        color = np.frombuffer(self.fbo.read(components=4, alignment=1), np.uint8).reshape(h, w, 4)[::-1]
        depth = np.frombuffer(self.fbo.read(components=1, attachment=-1, alignment=1, dtype="f4"), np.float32).reshape(h, w)[::-1]
        return color, depth


def time_interleaved(fns: dict, frames: int) -> dict:
    times = {name: [] for name in fns}
    for fn in fns.values():  # warm-up: shader compile, first upload
        fn()
    for _ in range(frames):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    return {name: statistics.median(v) for name, v in times.items()}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--processes", type=int, default=7)
    args = parser.parse_args()
    renderer = get_renderer()
    print(f"context: {renderer.context.kind}, {renderer.context.info()['renderer']}")
    print(f"{'size':>10}  {'minimal ms':>10}  {'glpipe ms':>9}  {'ratio':>6}")
    for w in (512, 1024):
        scene = glpipe.parse_scene(SCENE.format(w=w, h=w))
        base = MinimalLoop(renderer.ctx, scene)
        medians = time_interleaved({"minimal": base.frame, "glpipe": lambda: renderer.render(scene)}, args.frames)
        ratio = medians["glpipe"] / medians["minimal"]
        print(f"{w}x{w:<5}  {medians['minimal'] * 1e3:10.2f}  {medians['glpipe'] * 1e3:9.2f}  {ratio:6.3f}")

    with tempfile.TemporaryDirectory() as tmp:
        scene_path = Path(tmp) / "bench.toml"
        scene_path.write_text(SCENE.format(w=512, h=512))
        glpipe_cmd = [sys.executable, "-m", "glpipe", "render", str(scene_path), "-o", str(Path(tmp) / "o.png")]
        bare_cmd = [sys.executable, "-c", "pass"]
        walls = {"python -c pass": [], "glpipe render (512)": []}
        for _ in range(args.processes):
            for name, cmd in (("python -c pass", bare_cmd), ("glpipe render (512)", glpipe_cmd)):
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True, cwd=ROOT)
                walls[name].append(time.perf_counter() - t0)
        for name, values in walls.items():
            print(f"whole process, {name}: median {statistics.median(values):.3f} s "
                  f"(min {min(values):.3f}, max {max(values):.3f}, n={len(values)})")


if __name__ == "__main__":
    main()
