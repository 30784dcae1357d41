"""Where `glpipe compare` spends its time on 512x512 scenes: the two renders against the rest.

The rest is the metrics, FLIP, the composite and the PNG writes. Two measurements, in one
process, so that noise hits both sides alike:

1. per scene, serially: the two renders, then ``compare()``, then the composite and its PNG;
2. the command itself (``glpipe.cli.main``, warm, in this process) against its baseline, a loop
   that only loads and renders the same scenes with both backends; runs alternate and the
   medians give the share of the command's time that is not rendering:
   (command - renders only) / command;
3. the same as whole processes, as a user runs them: ``python -m glpipe compare`` against a
   process that imports glpipe, loads the scenes and renders them with both backends;
4. over every shipped scene at 512x512: the renders, ``compare()``, and FLIP alone.

    .venv/bin/python benchmarks/bench_compare.py [--repeats 7]
"""
from __future__ import annotations

import argparse
import contextlib
import io
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import glpipe  # noqa: E402
from glpipe import cli  # noqa: E402
from glpipe.compare import compare  # noqa: E402
from glpipe.frame import write_png  # noqa: E402

SCENES = ("phong_sphere", "blinn_torus", "eight_lights", "showcase")
SIZE = (512, 512)


def serial(scene, folder):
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


def renders_only(paths):
    t0 = time.perf_counter()
    for path in paths:
        scene = glpipe.load_scene(path).with_size(SIZE)
        glpipe.render(scene, backend="gpu")
        glpipe.render(scene, backend="cpu")
    return time.perf_counter() - t0


def command(argv):
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(argv)
    assert code == 0, code
    return time.perf_counter() - t0


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    paths = [str(ROOT / "scenes" / f"{n}.toml") for n in SCENES]
    with tempfile.TemporaryDirectory() as folder:
        print(f"{'scene (512x512)':<16} {'gpu':>7} {'cpu':>7} {'metrics+FLIP':>13} {'composite+PNG':>14} {'outside renders':>16}")
        for name, path in zip(SCENES, paths):
            scene = glpipe.load_scene(path).with_size(SIZE)
            serial(scene, folder)
            runs = [serial(scene, folder) for _ in range(args.repeats)]
            med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
            outside = med["metrics+FLIP"] + med["composite+PNG"]
            print(f"{name:<16} {med['gpu'] * 1e3:6.1f}ms {med['cpu'] * 1e3:6.1f}ms {med['metrics+FLIP'] * 1e3:11.1f}ms "
                  f"{med['composite+PNG'] * 1e3:12.1f}ms {outside / sum(med.values()) * 100:15.1f}%")
        print("\nglpipe compare, in process and warm, against loading + rendering the same scenes (medians):")
        cases = [("1 scene, no picture", paths[:1], []),
                 ("1 scene, -o", paths[:1], ["-o", str(Path(folder) / "one.png")]),
                 ("4 scenes, no picture", paths, []),
                 ("4 scenes, --out-dir", paths, ["--out-dir", folder]),
                 ("4 scenes, --report", paths, ["--report", str(Path(folder) / "report")])]
        for label, chosen, extra in cases:
            argv = ["compare", *chosen, "--size", f"{SIZE[0]}x{SIZE[1]}", *extra]
            command(argv)
            renders_only(chosen)
            base, full = [], []
            for _ in range(args.repeats):
                base.append(renders_only(chosen))
                full.append(command(argv))
            b, f = statistics.median(base), statistics.median(full)
            print(f"  {label:<20} command {f * 1e3:7.1f} ms   renders only {b * 1e3:7.1f} ms   "
                  f"outside renders {(f - b) / f * 100:5.1f}%")
        whole_processes(paths, folder, args.repeats)
    flip_share()


RENDERS_ONLY = """
import sys
import glpipe
for path in sys.argv[1:]:
    scene = glpipe.load_scene(path).with_size((512, 512))
    glpipe.render(scene, backend="gpu")
    glpipe.render(scene, backend="cpu")
"""


def process(argv):
    t0 = time.perf_counter()
    subprocess.run([sys.executable, *argv], check=True, capture_output=True, cwd=ROOT)
    return time.perf_counter() - t0


def whole_processes(paths, folder, repeats):
    print("\nwhole processes, as a user runs them (medians):")
    cases = [("1 scene, no picture", paths[:1], []),
             ("1 scene, -o", paths[:1], ["-o", str(Path(folder) / "one.png")]),
             ("4 scenes, --out-dir", paths, ["--out-dir", folder])]
    cases += [(f"{name}, no picture", [str(ROOT / "scenes" / f"{name}.toml")], []) for name in ("texture_perspective", "bump_sphere")]
    for label, chosen, extra in cases:
        base, full = [], []
        for _ in range(repeats):
            base.append(process(["-c", RENDERS_ONLY, *chosen]))
            full.append(process(["-m", "glpipe", "compare", *chosen, "--size", "512x512", *extra]))
        b, f = statistics.median(base), statistics.median(full)
        print(f"  {label:<32} command {f:6.3f} s   renders-only process {b:6.3f} s   outside renders {(f - b) / f * 100:5.1f}%")


def flip_share():
    from glpipe.compare import flip_error

    renders = comparing = flipping = 0.0
    paths = sorted((ROOT / "scenes").glob("*.toml"))
    for path in paths:
        scene = glpipe.load_scene(path).with_size(SIZE)
        t0 = time.perf_counter()
        gpu, cpu = glpipe.render(scene, backend="gpu"), glpipe.render(scene, backend="cpu")
        t1 = time.perf_counter()
        compare(cpu, gpu)
        t2 = time.perf_counter()
        flip_error(cpu.color[..., :3].copy(), gpu.color[..., :3].copy())
        t3 = time.perf_counter()
        renders, comparing, flipping = renders + t1 - t0, comparing + t2 - t1, flipping + t3 - t2
    print(f"\nall {len(paths)} shipped scenes at 512x512, once each: renders {renders:.2f} s, compare() "
          f"{comparing:.2f} s; FLIP alone, timed again on its own: {flipping:.2f} s")


if __name__ == "__main__":
    main()
