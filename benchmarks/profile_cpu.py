"""Stage-by-stage profile of the CPU reference on the bench_cpu.py scenes.

Each stage function of glpipe/cpu is wrapped with a timer (exclusive time: a stage called
inside another is counted once, in itself), the scenes are rendered ``--repeats`` times with
one thread (GLPIPE_THREADS=1, so the figures are each stage's own cost, not a share of the
cores), and per scene the median milliseconds of every stage are printed, with what the
timers did not cover as "other". ``--json OUT`` writes the figures; ``--compare OLD.json``
prints each stage beside the same stage of an earlier run (e.g. of main's tree, run with
PYTHONPATH pointing at it).

    .venv/bin/python benchmarks/profile_cpu.py [--repeats 3] [--json OUT] [--compare OLD.json] [--quick]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

os.environ["GLPIPE_THREADS"] = "1"
# the compiled kernels from the first render (by default they wait for 3M pixels, see
# glpipe/cpu/kernels.py); the first render's cost is printed apart where it is measured
os.environ.setdefault("GLPIPE_KERNELS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import glpipe  # noqa: E402
from glpipe.cpu import assembly, clipping, fragment_ops, interpolation, pipeline, programs, raster, state  # noqa: E402

from bench_gpu import SCENE_TEMPLATE  # noqa: E402

# stage name -> (object, attribute) of the functions it covers, in the pipeline's order
STAGES = {
    "plan": [(pipeline, "plan")],
    "clear": [(state.Framebuffer, "cleared")],
    "vertex shader": [(pipeline, "mesh_vertex_shader"), (pipeline, "pack")],
    "primitive assembly": [(assembly, "assemble_triangles"), (assembly, "triangle_indices")],
    "clipping": [(clipping, "clip_triangles"), (clipping, "clip_indexed")],
    "viewport transform": [(raster, "viewport_transform")],
    "triangle setup and culling": [(raster, "setup_triangles"), (raster, "setup_indexed")],
    "interpolant setup": [(interpolation, "setup"), (interpolation, "setup_indexed")],
    "rasterization": [(raster, "rasterize")],
    # the compiled kernels run rasterization, depth interpolation and the depth test as one loop
    "rasterization + depth test (one loop)": [(pipeline, "fused_visibility")],
    "plane evaluation (depth, varyings)": [(raster, "evaluate_planes"), (pipeline, "depth_to_fixed")],
    "depth test": [(fragment_ops.VisibilityBuffer, "depth_test"), (fragment_ops.PainterBuffer, "depth_test"),
                   (pipeline, "depth_test_no_write"), (fragment_ops.VisibilityBuffer, "winners"),
                   (fragment_ops.PainterBuffer, "winners")],
    "varying interpolation": [(interpolation.Interpolants, "at"), (interpolation.Interpolants, "quad_derivatives")],
    "lighting": [(programs, "illuminate")],
    "texturing": [(programs, "sample"), (programs, "level_of_detail"), (programs, "sample_cube"), (programs, "bumped"),
                  (programs, "sample_volume"), (programs, "solid_color")],
    "fragment shader (rest)": [(pipeline, "mesh_fragment_shader"), (pipeline, "sky_fragment_shader")],
    "output (Frame, depth read back)": [(pipeline, "fixed_to_depth")],
    "colour write": [(pipeline, "float_to_unorm8"), (pipeline, "write_color")],
    "blending": [(pipeline, "blend"), (pipeline, "resolve_abuffer")],
    "2D shapes": [(pipeline, "draw_shape")],
}

_totals: dict = defaultdict(float)
_stack: list = []


def _timed(stage: str, function, generator: bool = False):
    def enter():
        _stack.append(0.0)
        return time.perf_counter()

    def leave(t0):
        elapsed = time.perf_counter() - t0
        inner = _stack.pop()
        _totals[stage] += elapsed - inner
        if _stack:
            _stack[-1] += elapsed

    if generator:
        def wrapper(*args, **kwargs):
            iterator = function(*args, **kwargs)
            while True:
                t0 = enter()
                try:
                    item = next(iterator)
                except StopIteration:
                    leave(t0)
                    return
                leave(t0)
                yield item
    else:
        def wrapper(*args, **kwargs):
            t0 = enter()
            try:
                return function(*args, **kwargs)
            finally:
                leave(t0)
    return wrapper


def install() -> None:
    import inspect

    for stage, targets in STAGES.items():
        for owner, name in targets:
            if not hasattr(owner, name):
                continue  # a stage function another version of glpipe does not have
            raw = inspect.getattr_static(owner, name)
            function = raw.__func__ if isinstance(raw, (classmethod, staticmethod)) else raw
            wrapped = _timed(stage, function, inspect.isgeneratorfunction(function))
            if isinstance(raw, classmethod):
                wrapped = classmethod(wrapped)
            setattr(owner, name, wrapped)


def cases(quick: bool):
    sizes = [(5, 512)] if quick else [(5, 512), (6, 512), (7, 512), (5, 1024), (5, 2048)]
    for s, w in sizes:
        yield f"icosphere s{s} {w}x{w}", glpipe.parse_scene(SCENE_TEMPLATE.format(w=w, h=w, s=s))
    if not quick:
        for name in ("texture_perspective", "bump_sphere", "transparency"):
            yield f"{name} 512x512", glpipe.load_scene(ROOT / "scenes" / f"{name}.toml").with_size((512, 512))


def profile(scene, repeats: int) -> dict:
    glpipe.render(scene, backend="cpu")  # warm: meshes, textures, compiled kernels
    runs = []
    for _ in range(repeats):
        _totals.clear()
        t0 = time.perf_counter()
        glpipe.render(scene, backend="cpu")
        total = time.perf_counter() - t0
        run = {stage: _totals.get(stage, 0.0) for stage in STAGES}
        run["other"] = total - sum(run.values())
        run["total"] = total
        runs.append(run)
    return {stage: statistics.median(r[stage] for r in runs) * 1e3 for stage in runs[0]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="only the 512 / subdivisions 5 case")
    parser.add_argument("--json", help="write the figures (ms, medians) here")
    parser.add_argument("--compare", help="an earlier --json to print beside this run")
    args = parser.parse_args()
    install()
    old = json.loads(Path(args.compare).read_text())["cases"] if args.compare else {}
    figures = {}
    for name, scene in cases(args.quick):
        figures[name] = row = profile(scene, args.repeats)
        print(f"\n{name}: {row['total']:.1f} ms" + (f" (earlier run: {old[name]['total']:.1f} ms)" if name in old else ""))
        for stage, ms in row.items():
            if stage == "total" or (ms < 0.05 and old.get(name, {}).get(stage, 0.0) < 0.05):
                continue
            before = old.get(name, {}).get(stage)
            beside = f"   earlier {before:8.1f}" if before is not None else ""
            print(f"  {stage:<38} {ms:8.1f}{beside}")
    if args.json:
        Path(args.json).write_text(json.dumps({"threads": 1, "repeats": args.repeats, "cases": figures}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
