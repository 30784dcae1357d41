"""``glpipe render | compare | diff | play | info`` — the command line.

Exit codes: 0 success; 1 a comparison found a difference beyond tolerance; 2 bad input or
environment. Every error is one line on stderr, without a traceback.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import GlpipeError


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
        if w <= 0 or h <= 0:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH with positive integers (e.g. 512x512), got {text!r}") from None
    return (w, h)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="glpipe", description="The raster pipeline on OpenGL and in numpy, and the diff.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    r = sub.add_parser("render", help="render a scene to PNG")
    r.add_argument("scene", help="scene TOML file (or the name of a shipped scene, e.g. showcase)")
    r.add_argument("-o", "--output", required=True, help="PNG file to write")
    r.add_argument("--backend", choices=("gpu", "cpu"), default="gpu")
    r.add_argument("--size", type=_size, help="WxH, overrides the scene's render.size")
    r.add_argument("--depth-out", help="also write the depth buffer as a (H, W) float32 .npy")
    r.add_argument("--gl", choices=("auto", "egl", "osmesa"), help="OpenGL context kind (default: GLPIPE_GL or auto)")

    c = sub.add_parser("compare", help="render scenes with both backends and compare colour and depth")
    c.add_argument("scenes", nargs="+", help="scene TOML files (or shipped scene names)")
    where = c.add_mutually_exclusive_group()
    where.add_argument("-o", "--output", help="composite PNG (one scene only)")
    where.add_argument("--out-dir", help="folder for one composite PNG per scene (SCENE.png)")
    c.add_argument("--json", help="write the metrics of every scene to this JSON file")
    c.add_argument("--report", help="folder for an HTML report (index.html, images beside it)")
    c.add_argument("--size", type=_size, help="WxH, overrides every scene's render.size")
    c.add_argument("--gl", choices=("auto", "egl", "osmesa"))
    _tolerance_options(c)

    d = sub.add_parser("diff", help="compare two images with the same metrics and panels")
    d.add_argument("a", help="reference image (PNG, JPEG, ...)")
    d.add_argument("b", help="image under test")
    d.add_argument("-o", "--output", help="composite PNG")
    d.add_argument("--json", help="write the metrics to this JSON file")
    _tolerance_options(d)

    p = sub.add_parser("play", help="render a fragment shader (Shadertoy or plain) to PNG, a sequence, GIF or APNG")
    p.add_argument("shader", help="fragment shader: Shadertoy's mainImage, or a plain shader with main()")
    p.add_argument("-o", "--output", required=True,
                   help="OUT.png; with --frames: OUT_%%04d.png (a sequence), OUT.gif or OUT.png (animated)")
    p.add_argument("--size", type=_size, default=(512, 512), help="WxH (default 512x512)")
    p.add_argument("--time", type=float, default=0.0, help="iTime / u_time of the (first) frame, seconds")
    p.add_argument("--frames", type=int, default=1, help="number of frames")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second of a sequence (default 30)")
    p.add_argument("--mouse", default="0,0,0,0", help="iMouse as x,y[,z,w] in pixels")
    p.add_argument("--uniform", action="append", default=[], metavar="NAME=VALUE", help="any other uniform (repeatable)")
    for k in range(4):
        p.add_argument(f"--channel{k}", metavar="IMAGE|CUBEDIR|A..D", help=f"what iChannel{k} / u_tex{k} samples")
    for name in "abcd":
        p.add_argument(f"--buffer-{name}", metavar="SHADER", help=f"buffer {name.upper()}, rendered to a float texture first")
    p.add_argument("--watch", action="store_true", help="render again whenever the shader or an included file changes")
    p.add_argument("--gl", choices=("auto", "egl", "osmesa"))

    i = sub.add_parser("info", help="print the OpenGL context, driver and limits")
    i.add_argument("--gl", choices=("auto", "egl", "osmesa"))
    i.add_argument("--json", action="store_true", help="print JSON instead of lines")
    return parser




def _tolerance_options(parser) -> None:
    from .tolerances import KEYS

    group = parser.add_argument_group("tolerance (overrides the scene's [compare] table)")
    for key, (kind, _) in KEYS.items():
        group.add_argument(f"--tol-{key.replace('_', '-')}", dest=f"tol_{key}", type=_non_negative(kind), metavar="N",
                           help=f"tolerances.Tolerance.{key}")


def _non_negative(kind):
    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a {'whole ' if kind is int else ''}number, got {text!r}") from None
        if value < 0:
            raise argparse.ArgumentTypeError(f"expected a value >= 0, got {text!r}")
        return value
    return parse


def _tolerance(args, scene=None):
    from .tolerances import DEFAULT, KEYS

    tol = DEFAULT.replace(**dict(scene.compare)) if scene is not None else DEFAULT
    return tol.replace(**{k: getattr(args, f"tol_{k}") for k in KEYS})


def _render(args) -> int:
    from .render import render
    from .scene import load_scene

    scene = load_scene(args.scene)
    frame = render(scene, backend=args.backend, size=args.size, gl=args.gl)
    for target in filter(None, (args.output, args.depth_out)):
        _make_folder(Path(target).parent)
    frame.save(args.output, args.depth_out)
    return 0


def _info(args) -> int:
    from .gpu.context import gl_context
    from .scene import builtin_scene_dir

    info = gl_context(args.gl).info()
    info["shipped_scenes"] = sorted(p.stem for p in builtin_scene_dir().glob("*.toml"))
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        width = max(len(k) for k in info)
        for key, value in info.items():
            shown = ", ".join(map(str, value)) if isinstance(value, list) else value
            print(f"{key:<{width}}  {shown}")
    return 0


def _progress(items: list, desc: str, unit: str):
    """A progress bar on a terminal for more than one item (tqdm is imported only then)."""
    if len(items) < 2 or not sys.stderr.isatty():
        return items
    from tqdm import tqdm

    return tqdm(items, desc=desc, unit=unit, leave=False, file=sys.stderr)


def _make_folder(folder: Path) -> None:
    """Create an output folder (and its parents); one clear line when that is impossible."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise GlpipeError(f"{folder}: cannot create the output folder: {exc.strerror or exc}") from None


def _write_json(path, data) -> None:
    from .frame import atomic_write

    _make_folder(Path(path).parent)
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    atomic_write(path, lambda handle: handle.write(text.encode("utf-8")))


def _compare(args) -> int:
    import time

    from concurrent.futures import ThreadPoolExecutor

    from .compare import compare
    from .render import render
    from .report import thumb_names, write_report
    from .scene import load_scene

    if args.output and len(args.scenes) > 1:
        raise GlpipeError(f"-o/--output takes one scene, got {len(args.scenes)}: use --out-dir DIR for several")
    scenes = [load_scene(name) for name in args.scenes]  # every input checked before any work
    for folder in filter(None, (args.out_dir, args.report)):
        _make_folder(Path(folder))
    rows, results = [], {}
    stems = _unique_stems(args.scenes)

    def finish(name, stem, cpu, gpu, tolerance, seconds):
        """Compare one scene's renders, then draw and write its pictures (on the worker thread)."""
        t0 = time.perf_counter()
        result = compare(cpu, gpu, tolerance)
        metrics = result.metrics()
        metrics["seconds"] = {**seconds, "compare": time.perf_counter() - t0}
        targets = [args.output] if args.output else []
        if args.out_dir:
            targets.append(str(Path(args.out_dir) / f"{stem}.png"))
        if args.report:
            targets.append(str(Path(args.report) / f"{stem}.png"))
        t1 = time.perf_counter()
        _write_pictures(result, stem, targets, args.report)
        metrics["seconds"]["pictures"] = time.perf_counter() - t1
        return name, stem, metrics

    # the comparison and pictures of a scene are made on a second thread while the next scene
    # renders; at most one scene waits for it, so memory stays bounded
    with ThreadPoolExecutor(max_workers=1) as worker:
        pending = []
        for name, stem, scene in _progress(list(zip(args.scenes, stems, scenes)), "compare", "scene"):
            if args.size:
                scene = scene.with_size(args.size)
            t0 = time.perf_counter()
            gpu = render(scene, backend="gpu", gl=args.gl)
            t1 = time.perf_counter()
            cpu = render(scene, backend="cpu")
            t2 = time.perf_counter()
            tolerance = _tolerance(args, scene)
            if len(pending) >= 2:
                pending[-2].result()
            pending.append(worker.submit(finish, name, stem, cpu, gpu, tolerance, {"gpu": t1 - t0, "cpu": t2 - t1}))
        for job in pending:
            name, stem, metrics = job.result()  # a failed write raises here
            results[name] = metrics
            if args.report:
                rows.append({"name": stem, "scene": name, "metrics": metrics, "composite": f"{stem}.png",
                             "thumbs": thumb_names(stem)})
    _print_table(results)
    passed = all(m["passed"] for m in results.values())
    if args.json:
        _write_json(args.json, {"passed": passed, "scenes": results})
    if args.report:
        print(f"report: {write_report(args.report, rows)}")
    return 0 if passed else 1


def _write_pictures(result, stem: str, targets: list, report_dir) -> None:
    from .frame import write_png
    from .report import composite_image, panels, write_thumbs

    items = panels(result) if targets or report_dir else []
    if targets:
        picture = composite_image(result, stem, items)
        for target in targets:
            _make_folder(Path(target).parent)
            write_png(target, picture)
    if report_dir:
        write_thumbs(report_dir, stem, result, items)


def _unique_stems(names) -> list[str]:
    stems, seen = [], {}
    for name in names:
        stem = Path(name).stem
        seen[stem] = seen.get(stem, 0) + 1
        stems.append(stem if seen[stem] == 1 else f"{stem}-{seen[stem]}")
    return stems


def _print_table(results: dict) -> None:
    header = f"{'scene':<28} {'verdict':<7} {'max':>4} {'over':>6} {'cover':>5} {'max|dz|':>8} {'FLIP':>7} {'PSNR':>6}"
    print(header)
    for name, m in results.items():
        psnr = "inf" if m["psnr"] is None else f"{m['psnr']:.1f}"
        dz = "-" if m["depth_max_abs"] is None else f"{m['depth_max_abs']:.1e}"
        cover = "-" if m["coverage_mismatch"] is None else m["coverage_mismatch"]
        print(f"{Path(name).stem[:28]:<28} {'ok' if m['passed'] else 'FAILED':<7} {m['max_abs']:>4} {m['pixels_over_tol']:>6} "
              f"{cover:>5} {dz:>8} {m['flip_mean']:>7.2g} {psnr:>6}")
        for failure in m["failures"]:
            print(f"    {failure}")


def _diff(args) -> int:
    from .compare import compare, load_image
    from .frame import write_png

    a, b = load_image(args.a), load_image(args.b)
    if a.shape != b.shape:
        raise GlpipeError(f"{args.b}: is {b.shape[1]}x{b.shape[0]}, expected the size of {args.a} ({a.shape[1]}x{a.shape[0]})")
    result = compare(a, b, _tolerance(args), labels=(Path(args.a).name, Path(args.b).name))
    metrics = result.metrics()
    if args.output:
        _make_folder(Path(args.output).parent)
        write_png(args.output, result.composite(title=f"{Path(args.a).name} vs {Path(args.b).name}"))
    if args.json:
        _write_json(args.json, {"a": args.a, "b": args.b, **metrics})
    _print_table({f"{Path(args.a).name} vs {Path(args.b).name}": metrics})
    return 0 if result.passed else 1


def _play_once(args) -> None:
    from tqdm import tqdm

    from .frame import write_png
    from .playground import Playground, parse_uniform, write_animation

    if args.frames < 1 or args.fps <= 0:
        raise GlpipeError(f"--frames {args.frames} --fps {args.fps}: expected at least one frame and a positive rate")
    try:
        mouse = tuple(float(v) for v in args.mouse.split(","))
        mouse = (mouse + (0.0, 0.0, 0.0, 0.0))[:4] if 2 <= len(mouse) <= 4 else None
    except ValueError:
        mouse = None
    if mouse is None:
        raise GlpipeError(f"--mouse {args.mouse!r}: expected x,y[,z,w]")
    buffers = {name.upper(): getattr(args, f"buffer_{name}") for name in "abcd" if getattr(args, f"buffer_{name}")}
    pg = Playground(args.shader, size=args.size, channels=[getattr(args, f"channel{k}") for k in range(4)],
                    buffers=buffers, gl=args.gl)
    for text in args.uniform:
        name, value = parse_uniform(text)
        pg.uniforms[name] = value
    out = args.output
    _make_folder(Path(out).parent)
    if args.frames == 1 and "%" not in out:
        write_png(out, pg.render(time=args.time, fps=args.fps, mouse=mouse))
        return
    frames = tqdm(pg.frames(args.frames, args.fps, start=args.time, mouse=mouse), total=args.frames, desc="play",
                  unit="frame", disable=None, leave=False, file=sys.stderr)
    if "%" in out:
        for k, image in enumerate(frames):
            try:
                name = out % k
            except (TypeError, ValueError):
                raise GlpipeError(f"-o {out!r}: expected one printf field for the frame number, e.g. out_%04d.png") from None
            write_png(name, image)
    elif Path(out).suffix.lower() in (".gif", ".png", ".apng"):
        write_animation(out, list(frames), args.fps)
    else:
        raise GlpipeError(f"-o {out!r}: expected .png, .gif, .apng or a pattern like out_%04d.png")


def _play(args) -> int:
    if not args.watch:
        _play_once(args)
        return 0
    return _watch(args)


def _watch(args) -> int:
    """Render, then render again on every change of the shader files; errors are printed, not fatal."""
    import time

    from .gpu.program import include_files

    def watched():
        paths = [args.shader] + [getattr(args, f"buffer_{n}") for n in "abcd" if getattr(args, f"buffer_{n}")]
        files = []
        for p in paths:
            files += [f for f in include_files(p) if f not in files]
        return files

    def stamp(files):
        out = {}
        for f in files:
            try:
                out[f] = f.stat().st_mtime_ns
            except OSError:
                out[f] = None
        return out

    last = None
    try:
        while True:
            files = watched()
            now = stamp(files)
            if now != last:
                last = now
                try:
                    _play_once(args)
                    print(f"glpipe: wrote {args.output}", flush=True)
                except GlpipeError as exc:
                    for line in str(exc).splitlines():
                        print(f"glpipe: error: {line}", file=sys.stderr, flush=True)
                print(f"glpipe: watching {len(files)} file(s); Ctrl-C to stop", file=sys.stderr, flush=True)
            time.sleep(0.2)
    except KeyboardInterrupt:
        return 0


COMMANDS = {"render": _render, "compare": _compare, "diff": _diff, "play": _play, "info": _info}


def main(argv=None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except GlpipeError as exc:
        for line in str(exc).splitlines() or [type(exc).__name__]:
            print(f"glpipe: error: {line}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. `glpipe info | head`
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
