"""Where `glpipe compare` spends its time on a 512x512 scene: the two renders against the rest.

The rest is the metrics, FLIP, the composite and the PNG writes. Each scene is compared a few
times in one process; medians are printed with the share spent outside the renders.

    .venv/bin/python benchmarks/bench_compare.py [--repeats 5]
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import glpipe  # noqa: E402
from glpipe.compare import compare  # noqa: E402
from glpipe.frame import write_png  # noqa: E402


def one(scene, folder):
    t = [time.perf_counter()]
    gpu = glpipe.render(scene, backend="gpu")
    t.append(time.perf_counter())
    cpu = glpipe.render(scene, backend="cpu")
    t.append(time.perf_counter())
    result = compare(cpu, gpu)
    t.append(time.perf_counter())
    write_png(Path(folder) / "composite.png", result.composite("bench"))
    t.append(time.perf_counter())
    return {"gpu": t[1] - t[0], "cpu": t[2] - t[1], "metrics+FLIP": t[3] - t[2], "composite+PNG": t[4] - t[3]}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"{'scene (512x512)':<16} {'gpu':>7} {'cpu':>7} {'metrics+FLIP':>13} {'composite+PNG':>14} {'outside renders':>16}")
    with tempfile.TemporaryDirectory() as folder:
        for name in ("phong_sphere", "blinn_torus", "eight_lights", "showcase"):
            scene = glpipe.load_scene(ROOT / "scenes" / f"{name}.toml").with_size((512, 512))
            one(scene, folder)
            runs = [one(scene, folder) for _ in range(args.repeats)]
            med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
            outside = med["metrics+FLIP"] + med["composite+PNG"]
            share = outside / sum(med.values())
            print(f"{name:<16} {med['gpu'] * 1e3:6.1f}ms {med['cpu'] * 1e3:6.1f}ms {med['metrics+FLIP'] * 1e3:11.1f}ms "
                  f"{med['composite+PNG'] * 1e3:12.1f}ms {share * 100:15.1f}%")
        # the command as a user runs it: pictures are written on a second thread while the next
        # scene renders; whole process, imports and context creation included
        names = [str(ROOT / "scenes" / f"{n}.toml") for n in ("phong_sphere", "blinn_torus", "eight_lights", "showcase")]
        walls, renders = [], []
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "glpipe", "compare", *names, "--size", "512x512", "--out-dir", folder,
                            "--json", str(Path(folder) / "m.json")], check=True, capture_output=True, cwd=ROOT)
            walls.append(time.perf_counter() - t0)
            seconds = [m["seconds"] for m in json.loads((Path(folder) / "m.json").read_text())["scenes"].values()]
            renders.append(sum(s["gpu"] + s["cpu"] for s in seconds))
        wall, rendered = statistics.median(walls), statistics.median(renders)
        print(f"glpipe compare of the 4 scenes at 512x512, --out-dir, whole process: {wall:.2f} s, of which renders "
              f"{rendered:.2f} s; outside renders {(wall - rendered) / wall * 100:.0f}%")


if __name__ == "__main__":
    main()
