"""The CPU reference's output kept to the byte, to check that a speed change changes no pixel.

Renders every scenes/*.toml and scenes/validation/*.toml at its own size, and the bench_cpu.py
scenes, on the CPU backend with object ids, and saves (``save``) or compares (``check``) colour,
depth and ids as DIR/<name>.npz. Make the snapshot with the tree before the change (through
PYTHONPATH), check with the tree after it, with GLPIPE_KERNELS=1 (the default here, as in
bench_cpu.py) and GLPIPE_KERNELS=0 for both paths:

    PYTHONPATH=/tmp/main .venv/bin/python benchmarks/cpu_snapshot.py save /tmp/snapshot
    GLPIPE_KERNELS=1 .venv/bin/python benchmarks/cpu_snapshot.py check /tmp/snapshot [NAME ...]

Exit 0 when every array is the same, 1 otherwise.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

import glpipe
from glpipe.cpu.pipeline import render_scene

ROOT = Path(glpipe.__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_cpu import ICOSPHERES, SCENE, TEXTURED  # noqa: E402


def scenes():
    for p in sorted((ROOT / "scenes").glob("*.toml")):
        yield p.stem, glpipe.load_scene(p)
    for p in sorted((ROOT / "scenes" / "validation").glob("*.toml")):
        yield "validation_" + p.stem, glpipe.load_scene(p)
    for s, w in ICOSPHERES:
        yield f"bench_s{s}_{w}", glpipe.parse_scene(SCENE.format(w=w, h=w, s=s))
    for name in TEXTURED:
        yield f"bench_{name}_512", glpipe.load_scene(ROOT / "scenes" / f"{name}.toml").with_size((512, 512))


def main() -> int:
    if len(sys.argv) < 3 or sys.argv[1] not in ("save", "check"):
        print(__doc__)
        return 2
    mode, folder, only = sys.argv[1], Path(sys.argv[2]), sys.argv[3:]
    folder.mkdir(parents=True, exist_ok=True)
    different = 0
    for name, scene in scenes():
        if only and not any(o in name for o in only):
            continue
        t0 = time.perf_counter()
        frame = render_scene(scene, ids=True)
        arrays = {"color": frame.color, "depth": frame.depth}
        if frame.ids is not None:
            arrays["ids"] = frame.ids
        ms = (time.perf_counter() - t0) * 1e3
        path = folder / f"{name}.npz"
        if mode == "save":
            np.savez_compressed(path, **arrays)
            print(f"saved {name} ({ms:.0f} ms)")
            continue
        kept = np.load(path)
        same = set(kept.files) == set(arrays) and all(
            kept[k].dtype == arrays[k].dtype and kept[k].shape == arrays[k].shape
            and kept[k].tobytes() == arrays[k].tobytes() for k in kept.files)
        different += not same
        print(f"{'same' if same else 'DIFFERENT'} {name} ({ms:.0f} ms)")
    if mode == "check":
        print("all the same" if not different else f"{different} different")
    return 1 if different else 0


if __name__ == "__main__":
    raise SystemExit(main())
