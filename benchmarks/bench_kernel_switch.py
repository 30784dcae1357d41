"""Where the reference's compiled kernels pay for numba's start: the AUTO_PIXELS line in
glpipe/cpu/kernels.py.

``glpipe compare`` runs in a new process on the first N scenes of a corpus (the shipped scenes,
copied round-robin, at ``--size``), once with ``GLPIPE_KERNELS=0`` and once with ``=1``, in turn,
for each N and ``--rounds`` rounds. For each N the table gives the medians of the process's CPU
seconds (its own and its children's: user + system) and wall seconds both ways, and the median
of the round-by-round difference (kernels on minus off). A line fitted to the CPU differences
against the frame pixels gives numba's start (the intercept: seconds) and what the kernels save
(the slope: seconds per million pixels); where the line crosses zero is the break-even batch.
CPU time is the figure to decide by: a ``--jobs`` worker has no spare core to hide a cost on.

    .venv/bin/python benchmarks/bench_kernel_switch.py --counts 10,27,54,100 --rounds 3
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_batch import GLPIPE, make_corpus  # noqa: E402


def run(scenes: list, size: str, kernels: str, out: Path) -> tuple[float, float]:
    """(wall s, CPU s of the command and its children) of one ``glpipe compare``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    result = subprocess.run([*GLPIPE, "compare", *map(str, scenes), "--size", size, "--json", str(out)],
                            capture_output=True, text=True, env={**os.environ, "GLPIPE_KERNELS": kernels})
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if result.returncode not in (0, 1):
        sys.exit(f"GLPIPE_KERNELS={kernels}: exit {result.returncode}: {result.stderr.strip()[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def fit(xs: list[float], ys: list[float]) -> tuple[float, float]:
    """Least-squares line y = a + b x: (a, b)."""
    mx, my = statistics.fmean(xs), statistics.fmean(ys)
    b = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
    return my - b * mx, b


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--counts", default="10,27,54,100", help="batch sizes, comma-separated")
    ap.add_argument("--size", default="256x256")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args(argv)
    counts = sorted(int(c) for c in args.counts.split(","))
    w, h = (int(v) for v in args.size.split("x"))
    table = []
    with tempfile.TemporaryDirectory(prefix="glpipe-bench-kernels-") as scratch:
        scratch = Path(scratch)
        scenes = make_corpus(scratch / "scenes", counts[-1])
        for n in counts:
            rows = {"0": [], "1": []}
            for r in range(args.rounds):
                for kernels in ("0", "1"):  # in turn, so a busy spell hits both alike
                    rows[kernels].append(run(scenes[:n], args.size, kernels, scratch / "m.json"))
            diff_cpu = statistics.median(on[1] - off[1] for on, off in zip(rows["1"], rows["0"]))
            diff_wall = statistics.median(on[0] - off[0] for on, off in zip(rows["1"], rows["0"]))
            entry = {"scenes": n, "mpixels": n * w * h / 1e6, "diff_cpu": diff_cpu, "diff_wall": diff_wall,
                     **{f"{k}_{what}": statistics.median(x[i] for x in rows[k])
                        for k in rows for i, what in enumerate(("wall", "cpu"))}}
            table.append(entry)
            print(f"{n:>4} scenes ({entry['mpixels']:.1f} M px): CPU off {entry['0_cpu']:.2f} s, on "
                  f"{entry['1_cpu']:.2f} s, on - off {diff_cpu:+.2f} s; wall off {entry['0_wall']:.2f} s, on "
                  f"{entry['1_wall']:.2f} s, on - off {diff_wall:+.2f} s", file=sys.stderr)
    start, slope = fit([e["mpixels"] for e in table], [e["diff_cpu"] for e in table])
    even = -start / slope if slope < 0 else float("inf")
    print(f"{args.size} frames, {args.rounds} round(s), {os.cpu_count()} cores")
    print(f"{'scenes':>6} {'M px':>6} {'CPU off s':>9} {'CPU on s':>9} {'on-off':>7} {'wall off':>9} {'wall on':>8} "
          f"{'on-off':>7}")
    for e in table:
        print(f"{e['scenes']:>6} {e['mpixels']:>6.1f} {e['0_cpu']:>9.2f} {e['1_cpu']:>9.2f} {e['diff_cpu']:>+7.2f} "
              f"{e['0_wall']:>9.2f} {e['1_wall']:>8.2f} {e['diff_wall']:>+7.2f}")
    print(f"CPU, kernels on - off = {start:+.2f} s {slope:+.3f} s per M px: numba's start {start:.2f} s, "
          f"break-even at {even:.1f} M frame pixels")
    if args.json:
        Path(args.json).write_text(json.dumps({"size": args.size, "rounds": args.rounds, "table": table,
                                               "start_s": start, "s_per_mpx": slope, "break_even_mpx": even},
                                              indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
