"""Run every shader in a folder through `glpipe play`, as a new user would, and count what happens.

A shader is a .frag/.glsl/.fs file with mainImage or main, a Shadertoy JSON export (.json), or a
Shadertoy project folder (one holding Image.glsl). A file NAME.args beside a shader holds extra
`glpipe play` options for it (e.g. `--tex photo.png`, `-I lygia`). Each shader runs in its own
process, in its own folder, with a time limit: one that renders no frame in time is a hang.

    .venv/bin/python benchmarks/playground_corpus.py [FOLDER] [--size 64x36] [--frames 2] [--timeout 20]

FOLDER defaults to benchmarks/playground_corpus/ (shaders written for glpipe). Prints the count
of: ran / compile error / unsupported input / hang / other, then every cause with its count and
one shader that shows it. --json writes the same as JSON.

    .venv/bin/python benchmarks/playground_corpus.py --encode

instead times GIF encoding of examples/playground's shaders (48 frames, 320x240): Pillow's
own (a palette per frame, identical frames merged) against glpipe's write_animation.
"""
from __future__ import annotations

import argparse
import json
import re
import shlex
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUFFIXES = (".frag", ".glsl", ".fs")
KINDS = ("ran", "compile error", "unsupported input", "hang", "other")


def shaders_in(folder: Path) -> list[Path]:
    """Every runnable shader under ``folder``; a project folder counts once (its passes are not shaders)."""
    found = []
    projects = [p.parent for p in folder.rglob("*") if p.is_file() and p.name.lower() in ("image.glsl", "image.frag")]
    for path in sorted(folder.rglob("*")):
        if any(project == path or project in path.parents for project in projects):
            if path in projects:
                found.append(path)
            continue
        if path.is_file() and path.suffix.lower() == ".json":
            found.append(path)
        elif path.is_file() and path.suffix.lower() in SUFFIXES:
            try:
                code = re.sub(r"//[^\n]*|/\*.*?\*/", "", path.read_bytes().decode("utf-8", "replace"), flags=re.S)
            except OSError:
                continue
            # an include library has neither entry point
            if re.search(r"\bvoid\s+(mainImage|main)\s*\(", code):
                found.append(path)
    return found


def cause_of(message: str) -> str:
    """A message without its file, line and names, so that the same cause counts once."""
    text = re.sub(r"^glpipe: error: ", "", message.strip())
    text = re.sub(r"^\S+?(\.frag|\.glsl|\.fs|\.json|\.toml|[/\\][^:]*)( \([^)]*\))?(:\d+)?: ", "", text)
    text = re.sub(r"^error: ", "", text)
    text = re.sub(r"[`'\"][^`'\"]*[`'\"]", "X", text)
    return re.sub(r"\b\d+\b", "N", text)[:110]


def classify(returncode: int | None, stderr: str) -> tuple[str, str]:
    lines = [ln for ln in stderr.splitlines() if ln.startswith("glpipe: error:")]
    first = lines[0] if lines else (stderr.strip().splitlines() or ["(no message)"])[-1]
    if returncode is None:
        return "hang", "no frame within the time limit"
    if returncode == 0:
        return "ran", ""
    if stderr.startswith("usage:"):
        return "other", "option: " + cause_of(stderr.strip().splitlines()[-1])
    if "Traceback" in stderr:
        return "other", "traceback: " + (stderr.strip().splitlines() or [""])[-1][:100]
    if re.search(r"not supported|not found: expected|no such", first) and "#include" not in first:
        return "unsupported input", cause_of(first)
    if re.search(r":\d+: error:|: error: |#include|#version", first):
        return "compile error", cause_of(first)
    return "other", cause_of(first)


def run_one(shader: Path, args) -> dict:
    extra = []
    sidecar = shader.with_suffix(".args") if shader.is_file() else shader.parent / (shader.name + ".args")
    if sidecar.exists():
        extra = shlex.split(sidecar.read_text())
    with tempfile.TemporaryDirectory() as out:
        command = [sys.executable, "-m", "glpipe", "play", str(shader.resolve()), "-o", str(Path(out) / "out.gif"),
                   "--size", args.size, "--frames", str(args.frames), "--fps", "10", *extra]
        start = time.perf_counter()
        try:
            done = subprocess.run(command, capture_output=True, text=True, timeout=args.timeout, cwd=shader.parent)
            kind, cause = classify(done.returncode, done.stderr)
            message = done.stderr.strip().splitlines()[0] if done.stderr.strip() else ""
        except subprocess.TimeoutExpired:
            kind, cause, message = "hang", f"no {args.frames} frames within {args.timeout:g} s", ""
    return {"shader": str(shader), "kind": kind, "cause": cause, "message": message,
            "seconds": round(time.perf_counter() - start, 2)}


def encode_figures() -> None:
    import io

    import numpy as np
    from PIL import Image

    sys.path.insert(0, str(ROOT))
    import glpipe
    from glpipe.playground import write_animation

    def mean_error(data: bytes, images) -> float:
        gif, errors = Image.open(io.BytesIO(data)), []
        for k in range(gif.n_frames):
            gif.seek(k)
            errors.append(np.abs(np.asarray(gif.convert("RGB")).astype(int) - images[k][..., :3]).mean())
        return float(np.mean(errors))

    print(f"{'shader':<20} {'Pillow s':>8} {'kB':>6} {'frames':>6} {'err':>5}   {'glpipe s':>8} {'kB':>6} {'frames':>6} {'err':>5}")
    for shader in ("raymarch_phong", "solid_texture", "parametric_curve", "implicit_curve"):
        pg = glpipe.Playground(ROOT / "examples" / "playground" / f"{shader}.frag", size=(320, 240))
        images = list(pg.frames(48, fps=24))
        t = time.perf_counter()
        frames = [Image.fromarray(im).convert("RGB") for im in images]
        old = io.BytesIO()
        frames[0].save(old, format="GIF", save_all=True, append_images=frames[1:], duration=42, loop=0)
        t_old = time.perf_counter() - t
        with tempfile.TemporaryDirectory() as folder:
            out = Path(folder) / "x.gif"
            t = time.perf_counter()
            write_animation(out, images, 24)
            t_new = time.perf_counter() - t
            new = out.read_bytes()
        n_old, n_new = Image.open(io.BytesIO(old.getvalue())).n_frames, Image.open(io.BytesIO(new)).n_frames
        # a merged GIF's frame k is not the k-th image: error only where the counts agree
        e_old = f"{mean_error(old.getvalue(), images):5.2f}" if n_old == 48 else "  -  "
        print(f"{shader:<20} {t_old:8.3f} {len(old.getvalue()) / 1e3:6.0f} {n_old:6d} {e_old}   "
              f"{t_new:8.3f} {len(new) / 1e3:6.0f} {n_new:6d} {mean_error(new, images):5.2f}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", nargs="?", default=str(Path(__file__).with_name("playground_corpus")))
    parser.add_argument("--size", default="64x36")
    parser.add_argument("--frames", type=int, default=2)
    parser.add_argument("--timeout", type=float, default=20.0, help="seconds before a shader counts as a hang")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--json", help="write every result to this JSON file")
    parser.add_argument("--encode", action="store_true", help="time GIF encoding instead (see above)")
    args = parser.parse_args()
    if args.encode:
        encode_figures()
        return 0
    folder = Path(args.folder)
    shaders = shaders_in(folder)
    if not shaders:
        print(f"{folder}: no shaders", file=sys.stderr)
        return 2
    start = time.perf_counter()
    with ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(lambda s: run_one(s, args), shaders))
    elapsed = time.perf_counter() - start
    counts = Counter(r["kind"] for r in results)
    print(f"{len(results)} shaders in {folder} ({elapsed:.1f} s, {args.size}, {args.frames} frames each)")
    for kind in KINDS:
        print(f"  {kind:<18} {counts.get(kind, 0):>4}  {100.0 * counts.get(kind, 0) / len(results):5.1f} %")
    causes = defaultdict(list)
    for r in results:
        if r["kind"] != "ran":
            causes[(r["kind"], r["cause"])].append(r)
    if causes:
        print("causes:")
        for (kind, cause), rs in sorted(causes.items(), key=lambda item: (KINDS.index(item[0][0]), -len(item[1]))):
            print(f"  {len(rs):>4}  {kind}: {cause}")
            print(f"        e.g. {Path(rs[0]['shader']).relative_to(folder)}: {rs[0]['message'][:140]}")
    if args.json:
        Path(args.json).write_text(json.dumps({"counts": dict(counts), "results": results}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
