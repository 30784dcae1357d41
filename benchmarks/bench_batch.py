"""``glpipe compare`` over many scenes: one process, ``--jobs N`` worker processes, and a Dask
LocalCluster of N workers (``--dask local --jobs N``), side by side in one run.

The scenes are the shipped ones, copied round-robin under distinct names into a scratch folder
(with their assets) until there are ``--count`` of them, all rendered at ``--size``. Each way
runs the real command line (start-up, cluster start and all) on the same files, in turn, for
``--rounds`` rounds; the table gives the median wall time, the speed-up over one process, and
the per-scene overhead: (workers x wall - the scenes' own render and compare seconds) / scenes,
the time a scene costs beyond its own work. The metrics of the three ways are checked equal.

Each round also runs each way on its first ``--jobs`` scenes alone, which splits the wall time
into a fixed part (start-up and shut-down: for Dask the LocalCluster's start and close) and a
part per scene: per scene = (wall - small wall) / (scenes - small scenes), fixed = small wall -
small scenes x per scene. The last line says what the distributed path costs over ``--jobs``
in each part.

    .venv/bin/python benchmarks/bench_batch.py --count 200 --size 256x256 --jobs 2
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GLPIPE = [sys.executable, "-m", "glpipe"]


def make_corpus(folder: Path, count: int) -> list[Path]:
    shipped = sorted((ROOT / "scenes").glob("*.toml"))
    shutil.copytree(ROOT / "scenes" / "assets", folder / "assets")
    out = []
    for k in range(count):
        source = shipped[k % len(shipped)]
        target = folder / f"{k:04d}_{source.stem}.toml"
        shutil.copy(source, target)
        out.append(target)
    return out


def run(way: str, extra: list, scenes: list, size: str, out: Path) -> dict:
    t0 = time.perf_counter()
    result = subprocess.run([*GLPIPE, "compare", *map(str, scenes), "--size", size, "--json", str(out), *extra],
                            capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if result.returncode not in (0, 1):
        sys.exit(f"{way}: exit {result.returncode}: {result.stderr.strip()[-2000:]}")
    data = json.loads(out.read_text())
    work = sum(sum(m["seconds"].values()) for m in data["scenes"].values())
    for m in data["scenes"].values():
        m.pop("seconds")
    return {"wall": wall, "work": work, "metrics": data}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--size", default="256x256")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--json", help="write the timings here")
    args = ap.parse_args(argv)

    ways = {"serial": [], f"--jobs {args.jobs}": ["--jobs", str(args.jobs)],
            f"--dask local ({args.jobs} workers)": ["--dask", "local", "--jobs", str(args.jobs)]}
    workers = {"serial": 1, **{w: args.jobs for w in list(ways)[1:]}}
    small = max(2, args.jobs)  # --jobs runs one scene in this process: as many as there are workers
    if args.count <= small:
        print(f"bench_batch: --count: expected more than {small} scenes (the fixed part is measured on {small})",
              file=sys.stderr)
        return 2
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="glpipe-bench-batch-") as scratch:
        scratch = Path(scratch)
        scenes = make_corpus(scratch / "scenes", args.count)
        runs: dict[str, list] = {w: [] for w in ways}
        smalls: dict[str, list] = {w: [] for w in ways}
        for r in range(args.rounds):
            for way, extra in ways.items():  # the ways in turn, so a busy spell hits each alike
                runs[way].append(run(way, extra, scenes, args.size, scratch / "m.json"))
                smalls[way].append(run(way, extra, scenes[:small], args.size, scratch / "m.json")["wall"])
                print(f"round {r + 1}: {way}: {runs[way][-1]['wall']:.1f} s ({small} scenes: "
                      f"{smalls[way][-1]:.2f} s)", file=sys.stderr)
    load_after = os.getloadavg()
    reference = runs["serial"][0]["metrics"]
    same = all(x["metrics"] == reference for rs in runs.values() for x in rs)
    serial = statistics.median(x["wall"] for x in runs["serial"])
    cores = os.cpu_count()
    print(f"{args.count} scenes at {args.size}, {args.rounds} round(s), {cores} cores; load average (1, 5, 15 min) "
          f"before: {', '.join(f'{x:.2f}' for x in load_before)}; after: {', '.join(f'{x:.2f}' for x in load_after)}")
    print(f"{'way':<28} {'wall s':>8} {'x serial':>9} {'work s':>8} {'overhead ms/scene':>18} {'fixed s':>8} "
          f"{'ms/scene':>9}")
    table = {}
    for way in ways:
        wall = statistics.median(x["wall"] for x in runs[way])
        work = statistics.median(x["work"] for x in runs[way])
        overhead = (workers[way] * wall - work) / args.count * 1000
        # per round, then the median: a busy spell in one round does not mix with another's
        per_scene = statistics.median((x["wall"] - s) / (args.count - small) for x, s in zip(runs[way], smalls[way]))
        fixed = statistics.median(s - small * (x["wall"] - s) / (args.count - small)
                                  for x, s in zip(runs[way], smalls[way]))
        table[way] = {"wall": wall, "speedup": serial / wall, "work": work, "overhead_ms": overhead,
                      "fixed": fixed, "per_scene_ms": per_scene * 1000, "walls": [x["wall"] for x in runs[way]]}
        print(f"{way:<28} {wall:>8.1f} {serial / wall:>9.2f} {work:>8.1f} {overhead:>18.0f} {fixed:>8.2f} "
              f"{per_scene * 1000:>9.1f}")
    jobs, dask = (table[w] for w in list(ways)[1:])
    # the ways ran in turn within each round, so a round's ratios share the machine's speed then
    # (it moves by tens of percent from minute to minute here): their median and spread too
    per_round = [(s / j, d / j) for s, j, d in zip(table["serial"]["walls"], jobs["walls"], dask["walls"])]
    for k, label in ((0, "--jobs x serial"), (1, "Dask / --jobs")):
        values = sorted(r[k] for r in per_round)
        print(f"{label}, round by round: median {statistics.median(values):.2f} "
              f"(from {values[0]:.2f} to {values[-1]:.2f})")
    print(f"Dask / --jobs wall: {dask['wall'] / jobs['wall']:.3f}  (distributed path: "
          f"{(dask['wall'] - jobs['wall']) / args.count * 1000:+.0f} ms a scene over --jobs, cluster start included; "
          f"{dask['fixed'] - jobs['fixed']:+.2f} s fixed (start and close), "
          f"{dask['per_scene_ms'] - jobs['per_scene_ms']:+.1f} ms a scene)")
    print(f"metrics identical in every way: {'yes' if same else 'NO'}")
    if args.json:
        Path(args.json).write_text(json.dumps({"count": args.count, "size": args.size, "table": table,
                                               "per_round": per_round,
                                               "load_before": load_before, "load_after": load_after,
                                               "identical": same}, indent=2))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
