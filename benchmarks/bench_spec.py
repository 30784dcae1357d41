"""What spec mode costs beside tolerance mode, outside the renders.

Per scene (every shipped scene at 512x512, and the validation scenes at their own sizes), in
one process, alternating so that noise hits both sides:

- tolerance mode: ``compare(cpu, gpu, tolerance)``;
- spec mode: the CPU render's extra cost of recording its evidence (render with evidence minus
  render without), plus ``compare(cpu, gpu, spec=(evidence, bits))``.

The figure is the ratio of the medians' sums, spec / tolerance: what spec mode adds to a
comparison beyond the renders both modes make. With ``--json OUT`` the figures are written for
a later run to compare with.

    .venv/bin/python benchmarks/bench_spec.py [--repeats 5] [--json OUT]
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import glpipe  # noqa: E402
from glpipe.compare import compare  # noqa: E402
from glpipe.cpu.pipeline import execute  # noqa: E402
from glpipe.gpu.renderer import get_renderer  # noqa: E402
from glpipe.plan import plan  # noqa: E402
from glpipe.spec import Evidence  # noqa: E402
from glpipe.tolerances import DEFAULT  # noqa: E402


def timed(function):
    t0 = time.perf_counter()
    value = function()
    return value, time.perf_counter() - t0


def measure(scene, repeats: int, bits: int) -> dict:
    gpu = get_renderer().render(scene)
    the_plan = plan(scene)
    tolerance = DEFAULT.replace(**dict(scene.compare))
    samples = {"render": [], "render_evidence": [], "tolerance": [], "spec": []}
    for _ in range(repeats):
        cpu, t = timed(lambda: execute(the_plan))
        samples["render"].append(t)
        evidence = Evidence(tuple(scene.size))
        cpu_e, t = timed(lambda: execute(the_plan, evidence))
        samples["render_evidence"].append(t)
        _, t = timed(lambda: compare(cpu, gpu, tolerance))
        samples["tolerance"].append(t)
        _, t = timed(lambda: compare(cpu_e, gpu, tolerance, spec=(evidence, bits)))
        samples["spec"].append(t)
    return {k: statistics.median(v) for k, v in samples.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args()
    renderer = get_renderer()
    bits = int(renderer.context.ctx.info["GL_SUBPIXEL_BITS"])
    print(f"context: {renderer.context.info()['renderer']}, {bits} sub-pixel bits")
    scenes = [(p.stem, glpipe.load_scene(p).with_size((512, 512))) for p in sorted((ROOT / "scenes").glob("*.toml"))]
    scenes += [("validation/" + p.stem, glpipe.load_scene(p)) for p in sorted((ROOT / "scenes" / "validation").glob("*.toml"))]
    rows = {}
    print(f"{'scene':<34} {'render':>8} {'+evidence':>10} {'tolerance':>10} {'spec':>8}   (ms, medians)")
    for name, scene in scenes:
        m = measure(scene, args.repeats, bits)
        rows[name] = m
        print(f"{name:<34} {m['render'] * 1e3:8.1f} {(m['render_evidence'] - m['render']) * 1e3:10.2f} "
              f"{m['tolerance'] * 1e3:10.2f} {m['spec'] * 1e3:8.2f}")
    evidence = sum(max(0.0, m["render_evidence"] - m["render"]) for m in rows.values())
    tolerance = sum(m["tolerance"] for m in rows.values())
    spec = sum(m["spec"] for m in rows.values())
    renders = sum(m["render"] for m in rows.values())
    ratio = (spec + evidence) / tolerance
    print(f"\nall scenes: CPU renders {renders:.3f} s; tolerance compare {tolerance:.3f} s; spec compare {spec:.3f} s "
          f"+ evidence {evidence:.3f} s")
    print(f"spec / tolerance outside the renders: {ratio:.2f}x")
    if args.json:
        Path(args.json).write_text(json.dumps({"scenes": rows, "ratio": ratio, "subpixel_bits": bits}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
