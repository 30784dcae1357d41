"""Why scipy is a dependency: trimesh's vertex normals (what glpipe reads of every mesh file and
trimesh object) with and without it, side by side, each in a fresh process.

    .venv/bin/python benchmarks/bench_scipy.py [--subdivisions 6] [--repeats 5]
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys

CODE = """
import sys, time
if {block}:
    sys.modules["scipy"] = None       # as if scipy were not installed: its import fails
import trimesh
sphere = trimesh.creation.icosphere(subdivisions={subdivisions})
mesh = trimesh.Trimesh(sphere.vertices, sphere.faces, process=False)
start = time.perf_counter()
mesh.vertex_normals
print(time.perf_counter() - start, len(mesh.vertices), len(mesh.faces))
"""


def run(block: bool, subdivisions: int):
    result = subprocess.run([sys.executable, "-c", CODE.format(block=block, subdivisions=subdivisions)],
                            capture_output=True, text=True, check=True)
    seconds, vertices, faces = result.stdout.split()
    return float(seconds), int(vertices), int(faces), result.stderr


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--subdivisions", type=int, default=6)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    times = {True: [], False: []}
    stderr = {}
    for _ in range(args.repeats):
        for block in (False, True):  # interleaved: the machine's load falls on both alike
            seconds, vertices, faces, err = run(block, args.subdivisions)
            times[block].append(seconds)
            stderr[block] = err
    with_scipy, without = statistics.median(times[False]), statistics.median(times[True])
    print(f"icosphere subdivisions {args.subdivisions}: {vertices} vertices, {faces} faces; medians of {args.repeats}")
    print(f"vertex normals with scipy    {with_scipy * 1e3:9.1f} ms")
    print(f"vertex normals without scipy {without * 1e3:9.1f} ms  ({without / with_scipy:.0f}x)")
    lines = [line for line in stderr[True].splitlines() if line.strip()]
    print(f"stderr without scipy: {len(lines)} lines" + (f", the last: {lines[-1]}" if lines else ""))


if __name__ == "__main__":
    main()
