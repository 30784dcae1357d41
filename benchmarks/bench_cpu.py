"""CPU reference speed against the GPU path, side by side, and how it scales.

Scene: icosphere (subdivisions 5, 6, 7), one directional light, Phong, at 512, 1024 and 2048
pixels square, then three textured scenes at 512x512. For each case the GPU and CPU renders
alternate in one process (noise hits both) and the medians and their ratio are printed. Then
the peak memory of the CPU's 2048x2048 case.

``--baseline DIR`` times another checkout of glpipe beside this one (e.g. main's tree, made with
``git archive main | tar -x -C DIR``): each tree runs in its own worker process, and the two
workers take turns render by render, so the machine's noise hits both trees alike. ``--json
OUT`` writes the figures for a later run to compare with.

    .venv/bin/python benchmarks/bench_cpu.py [--repeats 5] [--quick] [--baseline DIR] [--json OUT]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

# the compiled kernels from the first render (by default they wait for 3M pixels, see
# glpipe/cpu/kernels.py); the first render's cost is printed apart where it is measured
os.environ.setdefault("GLPIPE_KERNELS", "1")
ROOT = Path(__file__).resolve().parents[1]
# a worker for --baseline imports the glpipe of the tree it was started for
sys.path.insert(0, os.environ.get("GLPIPE_BENCH_TREE", str(ROOT)))
sys.path.insert(0, str(ROOT / "benchmarks"))

import glpipe  # noqa: E402
from glpipe.gpu.renderer import get_renderer  # noqa: E402

from bench_gpu import SCENE_TEMPLATE as SCENE  # noqa: E402  the same scene, subdivisions as a parameter

ICOSPHERES = [(5, 512), (6, 512), (7, 512), (5, 1024), (5, 2048)]
TEXTURED = ("texture_perspective", "bump_sphere", "transparency")


def cases(quick: bool) -> list[tuple[str, str]]:
    """(label, what) of every row: what is "s,w" for an icosphere or a shipped scene's name."""
    rows = [(f"{20 * 4 ** s:>9} {w:>4}x{w:<4}", f"{s},{w}") for s, w in (ICOSPHERES[:1] if quick else ICOSPHERES)]
    if not quick:
        rows += [(f"{name:>19}", name) for name in TEXTURED]
    return rows


def load_case(what: str):
    if "," in what:
        s, w = (int(v) for v in what.split(","))
        return glpipe.parse_scene(SCENE.format(w=w, h=w, s=s))
    return glpipe.load_scene(ROOT / "scenes" / f"{what}.toml").with_size((512, 512))


def one_round(scene) -> tuple[float, float]:
    """(gpu seconds, cpu seconds) of one render each."""
    gpu = get_renderer()
    t0 = time.perf_counter()
    gpu.render(scene)
    g = time.perf_counter() - t0
    t0 = time.perf_counter()
    glpipe.render(scene, backend="cpu")
    return g, time.perf_counter() - t0


def worker() -> int:
    """--worker: read "warm WHAT" / "time WHAT" lines, answer with one JSON line each."""
    scenes = {}
    for line in sys.stdin:
        command, what = line.split()
        scene = scenes.setdefault(what, load_case(what))
        if command == "warm":
            t0 = time.perf_counter()
            one_round(scene)
            print(json.dumps({"first_s": time.perf_counter() - t0}), flush=True)
        else:
            g, c = one_round(scene)
            print(json.dumps({"gpu": g, "cpu": c}), flush=True)
    return 0


class Worker:
    def __init__(self, tree: Path):
        env = dict(os.environ, GLPIPE_BENCH_TREE=str(tree))
        self.process = subprocess.Popen([sys.executable, __file__, "--worker"], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, text=True, env=env, cwd=ROOT)

    def ask(self, command: str, what: str) -> dict:
        self.process.stdin.write(f"{command} {what}\n")
        self.process.stdin.flush()
        return json.loads(self.process.stdout.readline())

    def close(self):
        self.process.stdin.close()
        self.process.wait()


def side_by_side(args) -> dict:
    workers = {"baseline": Worker(Path(args.baseline).resolve()), "this tree": Worker(ROOT)}
    print(f"{'case':>19}  {'':>9}  {'gpu ms':>8}  {'cpu ms':>8}  {'cpu/gpu':>7}   (medians of {args.repeats}; "
          f"cpu min in brackets)")
    figures = {}
    try:
        for label, what in cases(args.quick):
            first = {name: w.ask("warm", what)["first_s"] for name, w in workers.items()}
            samples = {name: [] for name in workers}
            for _ in range(args.repeats):
                for name, w in workers.items():
                    samples[name].append(w.ask("time", what))
            row = {}
            for name, values in samples.items():
                g = statistics.median(v["gpu"] for v in values)
                c = statistics.median(v["cpu"] for v in values)
                row[name] = {"gpu_ms": g * 1e3, "cpu_ms": c * 1e3, "cpu_min_ms": min(v["cpu"] for v in values) * 1e3,
                             "ratio": c / g, "first_round_s": first[name]}
                print(f"{label}  {name:>9}  {g * 1e3:8.1f}  {c * 1e3:8.1f}  {c / g:7.2f}   "
                      f"[{row[name]['cpu_min_ms']:.1f}]  first round {first[name]:.2f} s")
            row["cpu_speedup"] = row["baseline"]["cpu_ms"] / row["this tree"]["cpu_ms"]
            print(f"{'':>19}  CPU speed-up over the baseline: {row['cpu_speedup']:.2f}x")
            figures[what] = row
    finally:
        for w in workers.values():
            w.close()
    return figures


def medians(scene, repeats):
    one_round(scene)
    g, c = zip(*(one_round(scene) for _ in range(repeats)))
    return statistics.median(g), statistics.median(c)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="only the 512 / subdivisions 5 case")
    parser.add_argument("--baseline", help="another glpipe checkout to time beside this one")
    parser.add_argument("--json", help="write the figures here")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        return worker()
    if args.baseline:
        figures = side_by_side(args)
    else:
        figures = {}
        print(f"{'case':>19}  {'gpu ms':>8}  {'cpu ms':>8}  {'cpu/gpu':>7}")
        for label, what in cases(args.quick):
            g, c = medians(load_case(what), args.repeats)
            figures[what] = {"this tree": {"gpu_ms": g * 1e3, "cpu_ms": c * 1e3, "ratio": c / g}}
            print(f"{label}  {g * 1e3:8.1f}  {c * 1e3:8.1f}  {c / g:7.2f}")
        if not args.quick:
            scene = load_case("5,2048")
            tracemalloc.start()
            glpipe.render(scene, backend="cpu")
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            print(f"peak memory of the CPU render, 2048x2048, subdivisions 5: {peak / 2**20:.0f} MiB (tracemalloc)")
    if args.json:
        Path(args.json).write_text(json.dumps({"repeats": args.repeats, "cases": figures}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
