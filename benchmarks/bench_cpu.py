"""CPU reference speed against the GPU path, side by side, and how it scales.

Scene: icosphere (subdivisions 5, 6, 7), one directional light, Phong, at 512, 1024 and 2048
pixels square. For each case the GPU and CPU renders alternate in one process (noise hits both)
and the medians and their ratio are printed. Then the peak memory of the CPU's 2048x2048 case.

    .venv/bin/python benchmarks/bench_cpu.py [--repeats 5] [--quick]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import glpipe  # noqa: E402
from glpipe.gpu.renderer import get_renderer  # noqa: E402

from bench_gpu import SCENE_TEMPLATE as SCENE  # noqa: E402  the same scene, subdivisions as a parameter


def medians(scene, repeats):
    gpu = get_renderer()
    gpu.render(scene)
    glpipe.render(scene, backend="cpu")
    g, c = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        gpu.render(scene)
        g.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        glpipe.render(scene, backend="cpu")
        c.append(time.perf_counter() - t0)
    return statistics.median(g), statistics.median(c)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="only the 512 / subdivisions 5 case")
    args = parser.parse_args()
    cases = [(5, 512)] if args.quick else [(5, 512), (6, 512), (7, 512), (5, 1024), (5, 2048)]
    print(f"{'subdiv':>6} {'triangles':>9} {'size':>9}  {'gpu ms':>8}  {'cpu ms':>8}  {'cpu/gpu':>7}")
    for s, w in cases:
        scene = glpipe.parse_scene(SCENE.format(w=w, h=w, s=s))
        g, c = medians(scene, args.repeats)
        print(f"{s:>6} {20 * 4 ** s:>9} {w:>4}x{w:<4}  {g * 1e3:8.1f}  {c * 1e3:8.1f}  {c / g:7.2f}")
    if not args.quick:
        print("textured scenes at 512x512 (trilinear mipmaps; bump, specular map and colour texture):")
        for name in ("texture_perspective", "bump_sphere", "transparency"):
            scene = glpipe.load_scene(ROOT / "scenes" / f"{name}.toml").with_size((512, 512))
            g, c = medians(scene, args.repeats)
            print(f"{name:>26}  {g * 1e3:8.1f}  {c * 1e3:8.1f}  {c / g:7.2f}")
        scene = glpipe.parse_scene(SCENE.format(w=2048, h=2048, s=5))
        tracemalloc.start()
        glpipe.render(scene, backend="cpu")
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        print(f"peak memory of the CPU render, 2048x2048, subdivisions 5: {peak / 2**20:.0f} MiB (tracemalloc)")


if __name__ == "__main__":
    main()
