"""Whole-process start-up: `glpipe render` of a 512x512 scene beside `python -c pass`, side by side.

Every round runs each command once, in turn, so machine noise hits all of them; the medians,
and glpipe's median minus the bare interpreter's, are printed: wall-clock time, and the CPU
time (user + system) the process used, which a busy machine disturbs less. ``--baseline DIR`` adds the same
command run from another checkout of glpipe (imported through PYTHONPATH), e.g. main's tree
made with ``git archive main | tar -x -C DIR``. With ``--json OUT`` the figures are written for
a later run to compare with.

    .venv/bin/python benchmarks/bench_startup.py [--rounds 15] [--baseline DIR] [--json OUT]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_gpu import SCENE  # noqa: E402  the 20k-triangle icosphere


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--baseline", help="another glpipe checkout to time beside this one")
    parser.add_argument("--backend", default="gpu", choices=("gpu", "cpu"))
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "bench.toml"
        scene.write_text(SCENE.format(w=512, h=512))
        render = ["-m", "glpipe", "render", str(scene), "-o", str(Path(tmp) / "out.png"), "--backend", args.backend]
        commands = {"python -c pass": ([sys.executable, "-c", "pass"], None)}
        if args.baseline:
            commands["glpipe render (baseline)"] = ([sys.executable, *render], str(Path(args.baseline).resolve()))
        commands["glpipe render"] = ([sys.executable, *render], str(ROOT))
        walls = {name: [] for name in commands}
        cpu = {name: [] for name in commands}
        for _ in range(args.rounds):
            for name, (command, path) in commands.items():
                env = dict(os.environ)
                if path is not None:
                    env["PYTHONPATH"] = path
                used = resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.perf_counter()
                subprocess.run(command, check=True, env=env, cwd=tmp)
                walls[name].append(time.perf_counter() - t0)
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu[name].append(after.ru_utime - used.ru_utime + after.ru_stime - used.ru_stime)
    figures = {name: {"median_s": statistics.median(v), "min_s": min(v), "max_s": max(v), "n": len(v),
                      "cpu_median_s": statistics.median(cpu[name])} for name, v in walls.items()}
    bare = figures["python -c pass"]["median_s"]
    for name, f in figures.items():
        extra = "" if name == "python -c pass" else f"  (+{f['median_s'] - bare:.3f} s over python -c pass)"
        print(f"{name:<26} median {f['median_s']:.3f} s  min {f['min_s']:.3f}  max {f['max_s']:.3f}  "
              f"cpu {f['cpu_median_s']:.3f} s  n={f['n']}{extra}")
    if args.baseline:
        ratio = figures["glpipe render"]["median_s"] / figures["glpipe render (baseline)"]["median_s"]
        cpu_ratio = figures["glpipe render"]["cpu_median_s"] / figures["glpipe render (baseline)"]["cpu_median_s"]
        print(f"this tree / baseline: {ratio:.2f}x wall, {cpu_ratio:.2f}x cpu")
    if args.json:
        Path(args.json).write_text(json.dumps({"backend": args.backend, "commands": figures}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
