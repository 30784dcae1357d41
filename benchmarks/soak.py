"""Memory over long runs: the resident set's growth while glpipe renders on and on.

Each case runs in this process after a warm-up and prints the growth of the resident set size
(VmRSS) from its start to its end, and the GL cache's entries:

- the same scene rendered N times (default 10,000) on the GPU;
- a size sweep: the scene at 400 different sizes, GPU and CPU;
- a thread pool: 4 threads rendering 100 scenes each (a GL context per thread);
- playground reloads: a shader changed and rebuilt 100 times, as ``play --watch`` does on save;
- a deforming mesh: a new mesh of 10k vertices every frame, 300 frames.

    .venv/bin/python benchmarks/soak.py [--renders 10000] [--json OUT]
"""
from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import glpipe  # noqa: E402
from glpipe.gpu.renderer import get_renderer  # noqa: E402


def rss_mib() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def measure(name, work, results):
    work(2)  # warm-up: the first renders make what every later one reuses
    gc.collect()
    start = rss_mib()
    count = work(None)
    gc.collect()
    growth = rss_mib() - start
    results[name] = {"count": count, "growth_mib": round(growth, 1), "gl_entries": len(get_renderer().resources)}
    print(f"{name:<28} {count:>6} runs   {growth:+8.1f} MiB   {len(get_renderer().resources):>4} GL cache entries",
          flush=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--renders", type=int, default=10000)
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args()
    scene = glpipe.load_scene("phong_sphere").with_size((64, 64))
    renderer = get_renderer()
    results = {}

    def same_scene(n):
        for _ in range(n or args.renders):
            renderer.render(scene)
        return n or args.renders

    def size_sweep(n):
        sizes = [(32 + k, 24 + (k * 7) % 200) for k in range(n or 400)]
        for size in sizes:
            s = scene.with_size(size)
            renderer.render(s)
            glpipe.render(s, backend="cpu")
        return len(sizes)

    def thread_pool(n):
        with ThreadPoolExecutor(4) as pool:
            list(pool.map(lambda k: glpipe.render(scene).color.sum(), range(n or 400)))
        return n or 400

    folder = Path(tempfile.mkdtemp())
    shader = folder / "watched.frag"

    def playground_reloads(n):
        from glpipe.playground import Playground

        for k in range(n or 100):
            shader.write_text(f"void mainImage(out vec4 c, in vec2 p) {{ c = vec4(p.x / 512.0, {k % 7} / 7.0, 0.5, 1.0); }}\n")
            with Playground(shader, size=(512, 512)) as pg:
                pg.render(time=0.0)
        return n or 100

    base = glpipe.load_scene("phong_sphere").with_size((64, 64))
    grid = np.stack(np.meshgrid(np.linspace(-1, 1, 100), np.linspace(-1, 1, 100)), axis=-1).reshape(-1, 2)
    faces = np.array([[i * 100 + j, i * 100 + j + 1, (i + 1) * 100 + j] for i in range(99) for j in range(99)])

    def deforming_mesh(n):
        from glpipe import meshes

        for frame in range(n or 300):
            z = 0.2 * np.sin(grid[:, 0] * 3 + frame * 0.1)
            mesh = meshes.triangles(np.c_[grid, z].astype(np.float32), faces.astype(np.uint32))
            renderer.execute(_plan_with_mesh(base, mesh))
        return n or 300

    measure("same scene", same_scene, results)
    measure("size sweep (GPU + CPU)", size_sweep, results)
    measure("thread pool", thread_pool, results)
    measure("playground reloads", playground_reloads, results)
    measure("deforming mesh", deforming_mesh, results)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0


def _plan_with_mesh(scene, mesh):
    """The scene's plan with its one object's vertex arrays taken from ``mesh`` (a new one each
    frame, as an animation would give)."""
    from glpipe import plan as planning

    the_plan = planning.plan(scene)
    attributes, faces = mesh.program_inputs(False)

    def swap(draw):
        if not draw.label.startswith("objects"):
            return draw
        geometry = planning.Geometry(attributes, faces, "triangles", len(attributes["a_position"]), (mesh, False, False))
        return dataclasses.replace(draw, geometry=geometry)

    passes = tuple(dataclasses.replace(p, draws=tuple(swap(d) for d in p.draws)) for p in the_plan.passes)
    return dataclasses.replace(the_plan, passes=passes)


if __name__ == "__main__":
    raise SystemExit(main())
