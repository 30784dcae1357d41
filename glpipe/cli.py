"""``glpipe render | compare | diff | play | info`` — the command line.

Exit codes: 0 success; 1 a comparison found a difference beyond tolerance; 2 bad input or
environment; 3 an internal error (a bug in glpipe: one line naming the file that holds the
traceback, or the traceback itself with --debug). Every error is one line on stderr.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from pathlib import Path

from .errors import GlpipeError


def _size(text: str) -> tuple[int, int]:
    from .keys import MAX_SIZE

    try:
        w, h = (int(v) for v in text.lower().split("x"))
        if w <= 0 or h <= 0:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH with positive integers (e.g. 512x512), got {text!r}") from None
    if max(w, h) > MAX_SIZE:
        # the same limit as render.size: a CPU framebuffer past it would not fit in memory
        raise argparse.ArgumentTypeError(f"expected at most {MAX_SIZE} pixels per side (glpipe's size limit), got {text!r}")
    return (w, h)


class _Version(argparse.Action):
    """--version, looked up only when asked (importlib.metadata costs 14 ms of every start)."""

    def __call__(self, parser, namespace, values, option_string=None):
        from importlib.metadata import PackageNotFoundError, version

        try:
            text = version("glpipe")
        except PackageNotFoundError:
            text = "(not installed)"
        print(f"glpipe {text}")
        parser.exit(0)


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line (no usage block): exit 2, like every bad input."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="glpipe", description="The raster pipeline on OpenGL and in numpy, and the diff.")
    parser.add_argument("--version", action=_Version, nargs=0, help="print glpipe's version and exit")
    parser.add_argument("--debug", action="store_true", help="on an internal error, print the traceback to stderr")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    r = sub.add_parser("render", help="render a scene to PNG")
    r.add_argument("scene", help="scene TOML file (or the name of a shipped scene, e.g. showcase)")
    r.add_argument("-o", "--output", required=True, help="image to write: .png, .jpg, .webp, .gif, .bmp or .tif; - for PNG on stdout")
    r.add_argument("--backend", choices=("gpu", "cpu"), default="gpu")
    r.add_argument("--size", type=_size, help="WxH, overrides the scene's render.size")
    r.add_argument("--depth-out", help="also write the depth buffer: .npy (H, W) float32, .png 16-bit, .tif float32")
    r.add_argument("--depth-kind", choices=("window", "linear", "distance"), default="window",
                   help="what --depth-out holds: window z in [0, 1] (1 = background; the default), linear: eye-space z "
                        "distance along the view axis, distance: from the eye (both in scene units, inf = background; "
                        ".npy or .tif)")
    r.add_argument("--ids-out", help="also write the object ids (object index + 1, 0 none): .npy uint32 or .png 16-bit")
    r.add_argument("--gl", choices=("auto", "egl", "osmesa"), help="OpenGL context kind (default: GLPIPE_GL or auto)")

    c = sub.add_parser("compare", help="render scenes with both backends and compare colour and depth")
    c.add_argument("scenes", nargs="+", help="scene TOML files (or shipped scene names)")
    _compare_options(c)

    s = sub.add_parser("sweep", help="scene variants over a grid of key values: written out, or compared")
    s.add_argument("base", help="the scene TOML file the variants start from")
    s.add_argument("--set", action="append", default=[], required=True, metavar="KEY=VALUES", dest="sets",
                   help="a key and its values: A:B:N (N values from A to B) or V1,V2,... (TOML values; bare words "
                        "are strings), e.g. camera.fov_y=20:80:7 or render.shading=flat,phong; objects[1].scale=... "
                        "names one object, objects.scale=... every one (repeatable: every combination is made)")
    _generated_options(s, "variants")

    z = sub.add_parser("fuzz", help="seeded random scenes from every declared key: written out, or compared")
    z.add_argument("--count", type=_non_negative(int), default=100, help="how many scenes (default 100)")
    z.add_argument("--seed", type=int, default=1, help="the run's seed: the same seed gives the same scenes")
    _generated_options(z, "scenes")

    d = sub.add_parser("diff", help="compare two images with the same metrics and panels")
    d.add_argument("a", help="reference image (PNG, JPEG, ...)")
    d.add_argument("b", help="image under test")
    d.add_argument("-o", "--output", help="composite PNG")
    d.add_argument("--json", help="write the metrics to this JSON file")
    _tolerance_options(d)

    p = sub.add_parser("play", help="render a fragment shader (Shadertoy or plain) to PNG, a sequence, GIF or APNG")
    p.add_argument("shader", help="fragment shader (Shadertoy's mainImage, or a plain shader with main()), a Shadertoy "
                   "project folder (Image.glsl, Buffer A.glsl, Common.glsl, channels.toml) or Shadertoy's JSON export")
    p.add_argument("-o", "--output", required=True,
                   help="OUT.png; with --frames: OUT_%%04d.png (a sequence), OUT.gif or OUT.png (animated), "
                        "OUT.mp4 or OUT.webm (video: pip install 'glpipe[video]')")
    p.add_argument("--size", type=_size, default=(512, 512), help="WxH (default 512x512)")
    p.add_argument("--time", type=float, default=0.0, help="iTime / u_time of the (first) frame, seconds")
    p.add_argument("--frames", type=int, default=1, help="number of frames")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second of a sequence (default 30)")
    p.add_argument("--mouse", default="0,0,0,0", help="iMouse as x,y[,z,w] in pixels")
    p.add_argument("--uniform", action="append", default=[], metavar="NAME=VALUE", help="any other uniform (repeatable)")
    for k in range(4):
        p.add_argument(f"--channel{k}", metavar="SOURCE[,filter=F,wrap=W,vflip=B]",
                       help=f"what iChannel{k} (and u_tex{k}) samples in every pass: IMAGE, CUBEDIR, VOLUME.npy, A..D or keyboard; "
                       "filter mipmap|linear|nearest, wrap repeat|clamp, vflip true|false")
    for name in "abcd":
        p.add_argument(f"--buffer-{name}", metavar="SHADER", help=f"buffer {name.upper()}, rendered to a float texture first")
    p.add_argument("--bind", action="append", default=[], metavar="PASS:K=SOURCE",
                   help="one pass's channel, e.g. A:0=A (buffer A reads itself) or image:1=photo.png (repeatable)")
    p.add_argument("--common", metavar="FILE", help="Shadertoy's Common code, put before every pass")
    p.add_argument("--tex", action="append", default=[], metavar="IMAGE",
                   help="glslViewer's u_tex0, u_tex1, ... in order (repeatable; default: the channels)")
    p.add_argument("-I", "--include-path", action="append", default=[], metavar="DIR",
                   help="folder searched for #include after the including file's (repeatable)")
    p.add_argument("--keep-alpha", action="store_true", help="keep a Shadertoy image's alpha (Shadertoy shows it opaque)")
    p.add_argument("--date", help="iDate of the first frame, ISO 8601 (default: now); later frames add their iTime")
    p.add_argument("--key", action="append", default=[], metavar="KEY",
                   help="a key held down in the keyboard texture: a code, a letter or digit, or space, left, ... (repeatable)")
    p.add_argument("--watch", action="store_true", help="render again whenever the shader or an included file changes")
    p.add_argument("--gl", choices=("auto", "egl", "osmesa"))

    i = sub.add_parser("info", help="print the OpenGL context, driver and limits")
    i.add_argument("--gl", choices=("auto", "egl", "osmesa"))
    i.add_argument("--json", action="store_true", help="print JSON instead of lines")
    for command in sub.choices.values():  # --debug after the command too (SUPPRESS: keeps one given before it)
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    return parser




def _compare_options(c) -> None:
    """The options of compare, which sweep and fuzz --compare take too."""
    where = c.add_mutually_exclusive_group()
    where.add_argument("-o", "--output", help="composite PNG (one scene only)")
    where.add_argument("--out-dir", help="folder for one composite PNG per scene (SCENE.png)")
    c.add_argument("--json", help="write the metrics of every scene to this JSON file")
    c.add_argument("--report", help="folder for an HTML report (index.html, images beside it)")
    c.add_argument("--size", type=_size, help="WxH, overrides every scene's render.size")
    c.add_argument("--gl", choices=("auto", "egl", "osmesa"))
    c.add_argument("--mode", choices=("spec", "tolerance"),
                   help="spec (the default): accept exactly what the OpenGL spec permits, pixel by pixel; "
                        "tolerance (the default when a --tol-* option is given): the scenes' [compare] thresholds")
    c.add_argument("--expect", metavar="FILE",
                   help="expected failures: a scene name a line, '#' and the reason after it; exit 0 when "
                        "exactly those fail (a listed scene that passes is an unexpected pass)")
    c.add_argument("--jobs", type=_jobs, metavar="N",
                   help="worker processes, each with its own GL context ('auto': one per core); the results are "
                        "those of one process")
    c.add_argument("--dask", metavar="ADDRESS",
                   help="run the scenes on a Dask cluster: its scheduler's address, or 'local' for a LocalCluster "
                        "of --jobs worker processes (needs pip install 'glpipe[dask]')")
    c.add_argument("--junit", metavar="FILE", help="JUnit XML for CI: one testcase per scene, its failures as the message")
    c.add_argument("--jsonl", metavar="FILE", help="one JSON line per scene, written as each scene finishes")
    c.add_argument("--resume", metavar="FILE",
                   help="a --jsonl file of an earlier run: the scenes it records (same file contents, same options) "
                        "are not run again, their results are taken from it")
    _tolerance_options(c)


def _generated_options(parser, what: str) -> None:
    parser.add_argument("--write", metavar="DIR", help=f"write the {what} as TOML files into DIR")
    parser.add_argument("--compare", action="store_true",
                        help=f"compare the {what} (all of compare's options apply)")
    _compare_options(parser)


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
    from .outputs import Outputs
    from .render import render

    from .frame import check_suffixes

    to_stdout = args.output == "-"  # PNG bytes on stdout, for a pipe
    output = None if to_stdout else args.output
    check_suffixes(output, args.depth_out, args.ids_out, args.depth_kind)
    from .scene import load_scene

    scene = load_scene(args.scene)  # refuses non-files and files over 16 MiB before reading
    with Outputs() as out, _stages(f"render ({args.backend})", ("rendering", "encoding")) as stage:
        for target in filter(None, (output, args.depth_out, args.ids_out)):
            out.folder(Path(target).parent)
        out.check(output, args.depth_out, args.ids_out)  # refused before the render, not after it
        frame = render(scene, backend=args.backend, size=args.size, gl=args.gl, ids=args.ids_out is not None)
        stage()
        if to_stdout:
            from .frame import encode_image

            png = encode_image(frame.color, ".png")
            if args.depth_out or args.ids_out:
                frame.save(None, args.depth_out, out, args.ids_out, args.depth_kind)
        else:
            frame.save(output, args.depth_out, out, args.ids_out, args.depth_kind)
        stage()
    if to_stdout:  # after the files are in place: the whole picture, or nothing
        sys.stdout.buffer.write(png)
        sys.stdout.buffer.flush()
    return 0


@contextlib.contextmanager
def _stages(desc: str, names: tuple[str, ...]):
    """A progress bar on a terminal for one job in ``names`` stages, shown once the job has run
    GLPIPE_PROGRESS_DELAY seconds (2 by default), its clock ticking through the long stages;
    yields ``stage()``, called as each stage ends. Nothing at all off a terminal."""
    try:
        delay = float(os.environ.get("GLPIPE_PROGRESS_DELAY", "2"))
    except ValueError:
        raise GlpipeError(f"GLPIPE_PROGRESS_DELAY={os.environ['GLPIPE_PROGRESS_DELAY']!r}: expected seconds") from None
    if not sys.stderr.isatty() or not delay == delay or delay == float("inf"):
        yield lambda: None
        return
    import threading

    from tqdm import tqdm

    bar = tqdm(total=len(names), desc=desc, delay=max(delay, 0.0), leave=False, file=sys.stderr, mininterval=0,
               bar_format="{desc}{postfix} {n_fmt}/{total_fmt} [{elapsed}]", postfix=names[0])
    done = threading.Event()

    def tick():  # a render is one call: redraw the clock meanwhile (tqdm draws only on update)
        if done.wait(max(delay, 0.0)):
            return
        while True:
            bar.refresh()
            if done.wait(0.5):
                return

    ticker = threading.Thread(target=tick, daemon=True)
    ticker.start()

    def stage() -> None:
        bar.set_postfix_str(names[min(bar.n + 1, len(names) - 1)], refresh=False)
        bar.update(1)

    try:
        yield stage
    finally:
        done.set()
        ticker.join()
        bar.close()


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


def _progress_bar(total: int, desc: str, unit: str):
    """A progress bar on a terminal for more than one item (tqdm is imported only then), or None."""
    if total < 2 or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, leave=False, file=sys.stderr)


def _make_folder(folder: Path) -> None:
    """Create an output folder (and its parents); one clear line when that is impossible."""
    from .outputs import make_folder

    make_folder(folder)


def _write_json(path, data, outputs) -> None:
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    outputs.write_bytes(path, text.encode("utf-8"))


def _compare(args) -> int:
    from .scene import load_scene

    with _dask_started(args) as dask, _workers_started(args, len(args.scenes)) as pool:
        # each scene loads as its job is made: a serial run makes them all before it renders,
        # workers start on the first while the rest load (_compare_scenes writes nothing until
        # every scene has loaded)
        scenes = (load_scene(name) for name in args.scenes)
        return _compare_scenes(args, list(args.scenes), scenes, dask=dask, pool=pool)


@contextlib.contextmanager
def _workers_started(args, count: int):
    """With --jobs N > 1 and more than one scene to compare (and no --dask): the batch's
    WorkerPool, started at once, so that its processes import the renderers and make their GL
    contexts while the scenes load (or are made); stopped when the command is done. Else None."""
    workers = args.jobs or 1
    if args.dask or workers <= 1 or count <= 1 or not getattr(args, "compare", True):
        yield None
        return
    from .batch import WorkerPool

    with WorkerPool(min(workers, count), args.gl) as pool:
        yield pool


@contextlib.contextmanager
def _dask_started(args):
    """With --dask (and scenes to compare): a future of the cluster's Client, started on a thread
    at once, so that a LocalCluster's worker processes start while the scenes load; the client
    (and the LocalCluster) are closed when the command is done. Without --dask: None."""
    if not args.dask or not getattr(args, "compare", True):
        yield None
        return
    import importlib.util
    from concurrent.futures import ThreadPoolExecutor

    from .batch import _distributed, close_dask_client, dask_client, start_fork_server

    if args.dask == "local" and importlib.util.find_spec("distributed") is not None:
        start_fork_server()  # the workers' imports, on the other core while distributed's run here
    # imported here, before the scenes load: the worker processes start only after it, and on
    # another thread it would share the interpreter with the loading and take twice as long
    _distributed()
    starter = ThreadPoolExecutor(1, thread_name_prefix="glpipe-dask-start")
    started = starter.submit(dask_client, args.dask, args.jobs or os.cpu_count() or 1)
    starter.shutdown(wait=False)
    try:
        yield started
    finally:
        try:
            client = started.result()
        except Exception:  # noqa: BLE001  raised where the client was asked for, or the command failed first
            client = None
        if client is not None:
            close_dask_client(client, local=args.dask == "local")


def _compare_scenes(args, names: list[str], scenes, texts: list | None = None, dask=None,
                    pool=None) -> int:
    """Compare ``scenes`` (in the order of ``names``, as given; ``texts`` the TOML of scenes that
    are not files) serially, on --jobs worker processes (``pool``: started already, from
    _workers_started) or on a --dask cluster (``dask``: the future of its Client, from
    _dask_started), then write the pictures, --json, --junit and the --report; --jsonl is
    written as each scene finishes. ``scenes`` may load as they are taken (a generator): each
    job is made as the batch takes it, so that workers start on the first while the rest load,
    and nothing is written until every scene has loaded (one that cannot is exit 2, as before)."""
    from .batch import SceneJob, job_key
    from .outputs import Outputs
    from .report import check_composite_size, thumb_names, write_junit, write_report

    if args.output and len(names) > 1:
        raise GlpipeError(f"-o/--output takes one scene, got {len(names)}: use --out-dir DIR for several")
    from .tolerances import KEYS

    if args.mode is None:
        args.mode = "tolerance" if any(getattr(args, f"tol_{k}") is not None for k in KEYS) else "spec"
    expected = _read_expectations(args.expect) if args.expect else None
    resumed_records = _read_resume(args.resume) if args.resume else {}
    stems = _unique_stems(names)
    composites = bool(args.output or args.out_dir or args.report)
    texts = texts or [None] * len(names)
    with Outputs() as out:
        for folder in filter(None, (args.out_dir, args.report)):
            out.folder(Path(folder))
        for folder in {Path(p).parent for p in (args.output, args.json, args.junit, args.jsonl) if p}:
            out.folder(folder)
        out.check(args.output, args.json, args.junit, args.jsonl,
                  str(Path(args.report) / "index.html") if args.report else None)
        for stem in stems:  # every picture's target refused now if it is a folder, a device, ...
            if args.out_dir:
                out.check(str(Path(args.out_dir) / f"{stem}.png"))
            if args.report:
                out.check(*(str(Path(args.report) / f) for f in [f"{stem}.png", *thumb_names(stem)]))

        def targets(stem):
            found = [args.output] if args.output else []
            if args.out_dir:
                found.append(str(Path(args.out_dir) / f"{stem}.png"))
            if args.report:
                found.append(str(Path(args.report) / f"{stem}.png"))
            return list({os.path.normpath(os.path.abspath(t)): t for t in found}.values())  # --out-dir D --report D

        suffixes = tuple(sorted({Path(t).suffix.lower() for t in targets(stems[0])})) if stems else ()
        jobs: list = []  # every job made so far, in order
        keys: dict[int, str] = {}
        resumed: dict[int, dict] = {}
        metrics_of: dict[int, dict] = {}
        bar = _progress_bar(len(names), "compare", "scene")
        stream = None  # --jsonl: opened once every scene has loaded (a scene that cannot loses nothing)
        early: list = []  # the records of scenes that finished before then

        def make_jobs():
            """Each scene's job as the batch takes it (its scene loads now); the resumed ones are
            not run. After the last: --jsonl opens, with the resumed records and those held."""
            nonlocal stream, bar
            for k, (name, stem, scene, text) in enumerate(zip(names, stems, scenes, texts)):
                if composites:
                    check_composite_size(*(args.size or scene.render.size), name)
                job = SceneJob(k, name, stem, _tolerance(args, scene), args.mode, args.size, args.gl, suffixes,
                               bool(args.report), scene, text=text)
                jobs.append(job)
                if args.jsonl or args.resume:
                    keys[k] = job_key(job)
                record = resumed_records.get((name, keys.get(k)))
                if record is None:
                    yield job
                    continue
                resumed[k] = record
                metrics_of[k] = record["metrics"]
                if bar is not None:
                    bar.total -= 1
                    bar.refresh()
                    if bar.total < 2:  # as _progress_bar would have made none
                        bar.close()
                        bar = None
            stream = _JsonLines(args.jsonl, append=bool(args.resume) and _same_file(args.jsonl, args.resume))
            for index, record in sorted(resumed.items()):
                if not stream.appending:  # a new --jsonl file holds the whole run
                    stream.write(record)
            for record in early:
                stream.write(record)
            early.clear()

        try:
            def on_result(outcome):
                metrics_of[outcome.index] = outcome.metrics
                for target in targets(outcome.stem) if outcome.composite else ():
                    out.write_bytes(target, outcome.composite[Path(target).suffix.lower()])
                for name, data in outcome.thumbs.items():
                    out.write_bytes(Path(args.report) / name, data)
                record = {"scene": outcome.name, "stem": outcome.stem, "key": keys.get(outcome.index),
                          "metrics": outcome.metrics}
                if stream is None:
                    early.append(record)
                else:
                    stream.write(record)
                if bar is not None:
                    bar.update()
                    if bar.n == bar.total:
                        bar.refresh()  # the last count shown too (tqdm draws at most every 0.1 s)

            # at least this many: the scenes with no record (a record may be of other settings)
            coming = len(names) - len({name for name, _ in resumed_records} & set(names))
            _run_jobs(args, _Coming(make_jobs(), coming, args.size[0] * args.size[1] * coming if args.size else None),
                      on_result, dask, pool)
        finally:
            if stream is not None:
                stream.close()
            if bar is not None:
                bar.close()
        results = {}
        for job in jobs:
            results[job.name] = metrics_of[job.index]
        passed = all(m["passed"] for m in results.values())
        summary = {"passed": passed, "mode": args.mode, "scenes": results}
        if expected is not None:
            passed = _apply_expectations(results, stems, expected, summary)
        if args.json:
            _write_json(args.json, summary, out)
        if args.junit:
            write_junit(args.junit, results, out)
        if args.report:
            report = Path(args.report)
            written = {Path(p).name for p in out.written() if Path(p).parent == report}
            for job in jobs:  # a resumed scene's pictures, where the earlier run left them
                if job.index in resumed:
                    written.update(f for f in [f"{job.stem}.png", *thumb_names(job.stem)] if (report / f).is_file())
            rows = [{"name": job.stem, "scene": job.name, "metrics": metrics_of[job.index],
                     "composite": f"{job.stem}.png", "thumbs": thumb_names(job.stem)} for job in jobs]
            index = write_report(report, rows, out, written)  # the page last: renamed after its images
    _print_table(results)
    if args.report:
        print(f"report: {index}")
    crashed = [(name, m["error"]) for name, m in results.items() if m.get("error")]
    for name, error in crashed:
        print(f"glpipe: error: {name}: {error}", file=sys.stderr)
    if crashed:
        return INTERNAL_ERROR
    return 0 if passed else 1


class _Coming:
    """Jobs still to be made (a generator), with at least how many there will be (``len`` is not
    known until the last is made; operator.length_hint says it: run_dask sizes its tasks by it)
    and, with --size, at least their frames' pixels (``pixels_hint``: the workers' kernels may
    come on at once)."""

    def __init__(self, jobs, count: int, pixels: int | None = None):
        self.jobs, self.count, self.pixels_hint = jobs, max(0, count), pixels

    def __iter__(self):
        return self.jobs

    def __length_hint__(self) -> int:
        return self.count


def _run_jobs(args, jobs, on_result, dask=None, pool=None) -> None:
    """The jobs serially, on --jobs worker processes (those of ``pool`` when started already),
    or on the --dask cluster (``dask``: the future of its Client; _dask_started closes it)."""
    from .batch import run_dask, run_processes, run_serial

    workers = args.jobs or 1
    if args.dask:
        if dask is None:
            with _dask_started(args) as started:
                return _run_jobs(args, jobs, on_result, started)
        run_dask(jobs, dask, on_result, local=args.dask == "local")  # the scenes load while it starts
    elif pool is not None:
        run_processes(jobs, workers, on_result, pool=pool)
    elif workers > 1 and len(jobs := list(jobs)) > 1:
        run_processes(jobs, workers, on_result)
    else:
        run_serial(jobs, on_result)


def _jobs(text: str) -> int:
    if text == "auto":
        return os.cpu_count() or 1
    try:
        value = int(text)
        if value < 1:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1 or 'auto', got {text!r}") from None
    return value


def _same_file(a, b) -> bool:
    if not a or not b:
        return False
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


class _JsonLines:
    """--jsonl: one JSON object a line, flushed as each scene finishes, so a run that is stopped
    keeps what it did (the one output written as it goes rather than at the end). Appending to
    the file being resumed first drops a last line left half-written."""

    def __init__(self, path, append: bool):
        self.handle = None
        self.appending = append
        if not path:
            return
        from .outputs import check_target

        real = check_target(path)
        try:
            if append and real.exists():
                data = real.read_bytes()
                self.handle = open(real, "r+b")
                self.handle.truncate(data.rfind(b"\n") + 1)
                self.handle.seek(0, os.SEEK_END)
            else:
                self.handle = open(real, "wb")
        except OSError as exc:
            raise GlpipeError(f"{path}: cannot write: {exc.strerror or exc}") from None

    def write(self, record: dict) -> None:
        if self.handle is not None:
            self.handle.write(json.dumps(record, allow_nan=False).encode("utf-8") + b"\n")
            self.handle.flush()

    def close(self) -> None:
        if self.handle is not None:
            self.handle.close()


def _read_resume(path) -> dict:
    """(scene name, key) -> record, from a --jsonl file; a half-written last line is left out,
    and so is a scene recorded with an error (it runs again)."""
    from .errors import SceneError
    from .outputs import read_input

    if not os.path.lexists(path):
        return {}  # nothing done yet: `--jsonl F --resume F` works from the first run on
    data = read_input(path, "--resume file", 1 << 30, SceneError)
    lines = data.split(b"\n")
    done = {}
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
            key = (record["scene"], record["key"])
            metrics = record["metrics"]
            if not isinstance(metrics, dict) or "passed" not in metrics:
                raise ValueError
        except (ValueError, KeyError, TypeError):
            if number == len(lines):  # the last line, cut short by a stopped run
                continue
            raise SceneError(f"{path}:{number}: expected a line of glpipe compare --jsonl "
                             '({"scene": ..., "key": ..., "metrics": ...})') from None
        if not metrics.get("error"):
            done[key] = record
    return done


def _read_expectations(path) -> dict:
    """scene name -> reason, from a baseline file: a name a line, '#' and the reason after it."""
    from .errors import SceneError
    from .outputs import read_input

    data = read_input(path, "expected failures file", 1 << 20, SceneError)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise SceneError(f"{path}: expected UTF-8 text (a scene name a line, '#' and the reason)") from None
    out = {}
    for number, line in enumerate(text.splitlines(), 1):
        name, _, reason = line.partition("#")
        name = name.strip()
        if not name:
            continue
        if any(c.isspace() for c in name):
            raise SceneError(f"{path}:{number}: expected one scene name before '#', got {name!r}")
        out[name[:-5] if name.endswith(".toml") else name] = reason.strip()
    return out


def _expected_entry(name: str, expected: dict):
    """The baseline entry naming scene ``name``: its stem, or a path it ends with (validation/sky)."""
    path = Path(name).with_suffix("").as_posix()
    for entry in expected:
        if entry == Path(name).stem if "/" not in entry else path == entry or path.endswith("/" + entry):
            return entry
    return None


def _apply_expectations(results: dict, stems: list, expected: dict, summary: dict) -> bool:
    """Mark expected failures; True when exactly the listed scenes (of those run) failed."""
    unexpected_failures, unexpected_passes = [], []
    for stem, (name, metrics) in zip(stems, results.items()):
        entry = _expected_entry(name, expected)
        listed = entry is not None
        metrics["expected_failure"] = listed
        if listed:
            metrics["expected_reason"] = expected[entry]
            if metrics["passed"]:
                unexpected_passes.append(name)
        elif not metrics["passed"]:
            unexpected_failures.append(name)
    summary["unexpected_failures"], summary["unexpected_passes"] = unexpected_failures, unexpected_passes
    for name in unexpected_passes:
        print(f"glpipe: unexpected pass: {name} is listed as an expected failure", file=sys.stderr)
    return not unexpected_failures and not unexpected_passes


def _unique_stems(names) -> list[str]:
    """A file stem per scene such that no two scenes' files (STEM.png, STEM.a.png, ...) collide,
    on a case-insensitive file system too."""
    from .report import thumb_names

    stems, used = [], set()
    for name in names:
        base = Path(name).stem
        stem, k = base, 1
        while any(f.casefold() in used for f in [f"{stem}.png", *thumb_names(stem)]):
            k += 1
            stem = f"{base}-{k}"
        used.update(f.casefold() for f in [f"{stem}.png", *thumb_names(stem)])
        stems.append(stem)
    return stems


def _print_table(results: dict) -> None:
    header = f"{'scene':<28} {'verdict':<7} {'max':>4} {'over':>6} {'cover':>5} {'max|dz|':>8} {'FLIP':>7} {'PSNR':>6}"
    print(header)
    for name, m in results.items():
        if m.get("error"):
            print(f"{Path(name).stem[:28]:<28} {'ERROR':<7}")
            print(f"    {m['error']}")
            continue
        psnr = "inf" if m["psnr"] is None else f"{m['psnr']:.1f}"
        dz = "-" if m["depth_max_abs"] is None else f"{m['depth_max_abs']:.1e}"
        cover = "-" if m["coverage_mismatch"] is None else m["coverage_mismatch"]
        verdict = "ok" if m["passed"] else ("expected" if m.get("expected_failure") else "FAILED")
        print(f"{Path(name).stem[:28]:<28} {verdict:<7} {m['max_abs']:>4} {m['pixels_over_tol']:>6} "
              f"{cover:>5} {dz:>8} {m['flip_mean']:>7.2g} {psnr:>6}")
        for failure in m["failures"]:
            print(f"    {failure}")


# the most variants or fuzz scenes one command makes (each is a scene file and a comparison)
MAX_GENERATED = 100_000


def _sweep(args) -> int:
    """Variants of a base scene over the --set grid: written (--write DIR), compared (--compare)."""
    import tomllib

    from .outputs import read_input
    from .scene import load_scene, parse_scene, resolve_scene_path
    from .sweep import parse_set, rebase_files, to_toml, variants

    if not args.write and not args.compare:
        raise GlpipeError("sweep: expected --write DIR (write the variants), --compare (compare them), or both")
    import math

    sets = [parse_set(text) for text in args.sets]
    count = math.prod(len(values) for _, values in sets)
    if count > MAX_GENERATED:
        raise GlpipeError(f"--set: {count} combinations, expected at most {MAX_GENERATED}")
    with _workers_started(args, count) as pool:  # started while the scenes are made
        base = resolve_scene_path(args.base)
        load_scene(base)  # the base's own errors name the base, not a variant
        data = tomllib.loads(read_input(base, "scene file", 16 << 20).decode("utf-8"))
        folder = Path(args.write) if args.write else base.parent
        names, scenes, texts = [], [], []
        for name, variant in variants(data, sets, base.stem):
            text = to_toml(rebase_files(variant, base.parent, folder) if args.write else variant)
            path = folder / f"{name}.toml"
            scenes.append(parse_scene(text, path))  # a value the loader refuses: exit 2 naming the variant
            names.append(str(path) if args.write else path.name)  # NAME.toml: a dot in a value stays in the stem
            texts.append(text.encode("utf-8"))
        if args.write:
            _write_generated(folder, names, texts)
        if not args.compare:
            return 0
        return _compare_scenes(args, names, scenes, texts, pool=pool)


def _fuzz(args) -> int:
    """Seeded random scenes (glpipe.fuzz, benchmarks/fuzz_scenes.py's generator): written
    (--write DIR), compared (--compare); the scenes the loader refuses are counted, not compared."""
    import tempfile

    from .errors import SceneError
    from .fuzz import VOLUME_FILE, _write_volume, make_scene, scene_name, scene_seed, to_toml
    from .scene import parse_scene

    if not args.write and not args.compare:
        raise GlpipeError("fuzz: expected --write DIR (write the scenes), --compare (compare them), or both")
    if args.count > MAX_GENERATED:
        raise GlpipeError(f"--count: expected at most {MAX_GENERATED}, got {args.count}")
    # the workers start while the scenes are made
    with tempfile.TemporaryDirectory(prefix="glpipe-fuzz-") as scratch, _workers_started(args, args.count) as pool:
        folder = Path(args.write) if args.write else Path(scratch)
        _make_folder(folder)
        _write_volume_file(folder, VOLUME_FILE, _write_volume)  # the scenes' volume texture, beside them
        names, scenes, texts, refused = [], [], [], 0
        for index in range(args.count):
            name = scene_name(args.seed, index)
            text = to_toml(make_scene(scene_seed(args.seed, index))[0], f"glpipe fuzz --seed {args.seed}, scene {index}")
            path = folder / f"{name}.toml"
            try:
                scene = parse_scene(text, path)
            except SceneError:
                refused += 1
                continue
            names.append(str(path) if args.write else path.name)
            scenes.append(scene)
            texts.append(text.encode("utf-8"))
        if args.write:
            _write_generated(folder, names, texts)
        print(f"glpipe fuzz: {args.count} scenes (seed {args.seed}): {len(scenes)} accepted, {refused} refused by the "
              "loader (its rules, not findings)", file=sys.stderr)
        if not args.compare or not scenes:
            return 0
        return _compare_scenes(args, names, scenes, texts, pool=pool)


def _write_volume_file(folder: Path, name: str, write) -> None:
    """The fuzz scenes' volume file, written whole (through a scratch folder and a rename)."""
    import tempfile

    from .outputs import write_bytes

    with tempfile.TemporaryDirectory(dir=folder, prefix=".glpipe-") as scratch:
        write(Path(scratch))
        write_bytes(folder / name, (Path(scratch) / name).read_bytes())


def _write_generated(folder: Path, paths: list, texts: list) -> None:
    """Generated scene files (their paths in ``folder``), all or none."""
    from .outputs import Outputs

    with Outputs() as out:
        out.folder(folder)
        for path, text in zip(paths, texts):
            out.write_bytes(path, text)
    print(f"wrote {len(paths)} scene(s) to {folder}", file=sys.stderr)


def _diff(args) -> int:
    from .compare import compare, load_image
    from .frame import write_png
    from .outputs import Outputs
    from .report import check_composite_size
    from .textures import open_image

    sizes = []
    for name in (args.a, args.b):  # the headers first: a size refused before a pixel is decoded
        with open_image(name, "image", GlpipeError) as image:
            sizes.append(image.size)
    if sizes[0] != sizes[1]:
        raise GlpipeError(f"{args.b}: is {sizes[1][0]}x{sizes[1][1]}, expected the size of {args.a} "
                          f"({sizes[0][0]}x{sizes[0][1]})")
    if args.output:
        check_composite_size(*sizes[0], args.a)
    a, b = load_image(args.a), load_image(args.b)
    if a.shape != b.shape:
        raise GlpipeError(f"{args.b}: is {b.shape[1]}x{b.shape[0]}, expected the size of {args.a} ({a.shape[1]}x{a.shape[0]})")
    with Outputs() as out:
        for target in filter(None, (args.output, args.json)):
            out.folder(Path(target).parent)
        out.check(args.output, args.json)
        result = compare(a, b, _tolerance(args), labels=(Path(args.a).name, Path(args.b).name))
        metrics = result.metrics()
        if args.output:
            write_png(args.output, result.composite(title=f"{Path(args.a).name} vs {Path(args.b).name}"), out)
        if args.json:
            _write_json(args.json, {"a": args.a, "b": args.b, **metrics}, out)
    _print_table({f"{Path(args.a).name} vs {Path(args.b).name}": metrics})
    return 0 if result.passed else 1


def _play_once(args) -> None:
    import datetime

    from .playground import Playground, check_rate

    check_rate(args.frames, args.fps)
    try:
        mouse = tuple(float(v) for v in args.mouse.split(","))
        mouse = (mouse + (0.0, 0.0, 0.0, 0.0))[:4] if 2 <= len(mouse) <= 4 else None
    except ValueError:
        mouse = None
    if mouse is None:
        raise GlpipeError(f"--mouse {args.mouse!r}: expected x,y[,z,w]")
    date = None
    if args.date:
        try:
            date = datetime.datetime.fromisoformat(args.date)
        except ValueError:
            raise GlpipeError(f"--date {args.date!r}: expected an ISO 8601 date, e.g. 2024-05-01T12:30:00") from None
    binds: dict = {}
    for text in args.bind:
        pass_name, sep, source = text.partition("=")
        name, colon, k = pass_name.partition(":")
        if not (sep and colon and k.strip() in "0123" and len(k.strip()) == 1 and source):
            raise GlpipeError(f"--bind {text!r}: expected PASS:K=SOURCE with PASS image or A..D and K 0..3, e.g. A:0=A")
        binds.setdefault(name.strip(), [None] * 4)[int(k)] = source
    buffers = {name.upper(): getattr(args, f"buffer_{name}") for name in "abcd" if getattr(args, f"buffer_{name}")}
    pg = Playground(args.shader, size=args.size, channels=[getattr(args, f"channel{k}") for k in range(4)],
                    buffers=buffers, gl=args.gl, pass_channels=binds, common=args.common, textures=args.tex,
                    include_paths=args.include_path, keep_alpha=args.keep_alpha, start_date=date, keys=args.key)
    with pg:  # its GL objects released when done: --watch makes a new playground per save
        _play_with(pg, args, mouse)


def _play_with(pg, args, mouse) -> None:
    from tqdm import tqdm

    from .frame import write_png
    from .playground import VIDEO_CODECS, parse_uniform, video_encoder, write_animation

    for text in args.uniform:
        name, value = parse_uniform(text)
        pg.uniforms[name] = value
    out = args.output
    _make_folder(Path(out).parent)
    if args.frames == 1 and "%" not in out:
        write_png(out, pg.render(time=args.time, fps=args.fps, mouse=mouse))
        return
    animated = "%" not in out
    if animated and Path(out).suffix.lower() not in (".gif", ".png", ".apng", ".mp4", ".webm"):
        raise GlpipeError(f"-o {out!r}: expected .png, .gif, .apng, .mp4, .webm or a pattern like out_%04d.png")
    if animated and Path(out).suffix.lower() in VIDEO_CODECS:
        video_encoder(out)  # refused before any frame is rendered
    # an animation is rendered, then encoded: the bar counts both
    bar = tqdm(total=args.frames * (2 if animated else 1), desc="play", unit="frame", disable=None, leave=False,
               file=sys.stderr)
    with bar:
        images = []
        for k, image in enumerate(pg.frames(args.frames, args.fps, start=args.time, mouse=mouse)):
            if animated:
                images.append(image)
            else:
                try:
                    name = out % k
                except (TypeError, ValueError):
                    raise GlpipeError(f"-o {out!r}: expected one printf field for the frame number, e.g. out_%04d.png") from None
                write_png(name, image)
            bar.update()
        if animated:
            bar.set_description("encode")
            write_animation(out, images, args.fps, progress=bar.update)


def _play(args) -> int:
    if not args.watch:
        _play_once(args)
        return 0
    return _watch(args)


def _watch(args) -> int:
    """Render, then render again on every change of the shader files; errors are printed, not fatal."""
    import time

    from .playground import watch_files

    def watched():
        buffers = [getattr(args, f"buffer_{n}") for n in "abcd" if getattr(args, f"buffer_{n}")]
        return watch_files(args.shader, buffers, args.common, args.include_path)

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


COMMANDS = {"render": _render, "compare": _compare, "sweep": _sweep, "fuzz": _fuzz, "diff": _diff, "play": _play,
            "info": _info}


def main(argv=None) -> int:
    # the CLI does no large linear algebra: a one-thread OpenBLAS spares every start creating and
    # joining its thread pool (~30 ms); set before numpy is first imported, a user's setting wins
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from .outputs import install_signal_handlers, interrupted

    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except GlpipeError as exc:  # raised by an option's own type check
        print(f"glpipe: error: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}", file=sys.stderr)
        return exc.exit_code
    except Exception as exc:  # argparse turns only its own errors into exit 2; anything else is a bug
        return _internal_error(exc, "--debug" in (sys.argv[1:] if argv is None else argv))
    install_signal_handlers()  # SIGTERM / SIGINT remove the temporary files of writes in flight
    _one_line_warnings()
    try:
        code = _interruptible(COMMANDS[args.command], args)
        return 130 if interrupted() and args.command != "play" else code
    except GlpipeError as exc:
        if interrupted():  # a Ctrl-C a library swallowed, then an error it caused: the Ctrl-C is the news
            return 130
        for line in str(exc).splitlines() or [type(exc).__name__]:
            print(f"glpipe: error: {line}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. `glpipe info | head`
        sys.stderr.close()
        return 0
    except Exception as exc:  # a bug in glpipe: exit 3, never 1 (which means "a comparison failed")
        return _internal_error(exc, getattr(args, "debug", False))


INTERNAL_ERROR = 3


def _one_line_warnings() -> None:
    """glpipe's own warnings (GlpipeWarning) as one line on stderr each, ``glpipe: warning: ...``."""
    import warnings

    from .errors import GlpipeWarning

    shown = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, GlpipeWarning):
            print(f"glpipe: warning: {message}", file=sys.stderr, flush=True)
        else:
            shown(message, category, filename, lineno, file, line)

    warnings.showwarning = show


def run() -> None:
    """The `glpipe` command: :func:`main`, then the process ends at once. Every output is written
    and closed by then, and Python's own finalization (tearing down numpy, moderngl and the GL
    driver, ~40 ms) would only delay the exit."""
    code = main()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (BrokenPipeError, ValueError):  # a reader gone (`glpipe info | head`), or a stream already closed
        pass
    os._exit(code)


def _interruptible(command, args) -> int:
    """Run ``command(args)`` on a worker thread while the main thread waits in short steps, so
    Ctrl-C is handled within a fraction of a second even while the worker is inside a long C call
    (a GL draw, a numpy loop) that Python's signal handling cannot interrupt."""
    import threading

    outcome = {}

    def work():
        try:
            outcome["code"] = command(args)
        except BaseException as exc:  # handed to the main thread, which reports it
            outcome["error"] = exc

    worker = threading.Thread(target=work, name="glpipe-command", daemon=True)
    worker.start()
    try:
        while worker.is_alive():
            worker.join(0.05)
    except KeyboardInterrupt:
        # the signal handler removed the temporary files; the folders the command made go too,
        # and nothing more is written: the process ends now, whatever the worker is doing
        from .outputs import abandon

        abandon()
        watching = args.command == "play" and getattr(args, "watch", False)
        if not watching:
            print("glpipe: interrupted", file=sys.stderr)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0 if watching else 130)
    if "error" in outcome:
        raise outcome["error"]
    return outcome["code"]


def _internal_error(exc: BaseException, debug: bool) -> int:
    """One line naming the error and the file holding its traceback (or the traceback, --debug)."""
    import tempfile
    import traceback

    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    what = f"{type(exc).__name__}: {str(exc).strip().splitlines()[0]}" if str(exc).strip() else type(exc).__name__
    if len(what) > 200:
        what = what[:197] + "..."
    if debug:
        sys.stderr.write(text)
        print(f"glpipe: internal error: {what}", file=sys.stderr)
        return INTERNAL_ERROR
    try:
        fd, path = tempfile.mkstemp(prefix="glpipe-crash-", suffix=".txt")
        with os.fdopen(fd, "w", encoding="utf-8", errors="replace") as handle:
            handle.write(f"glpipe {' '.join(sys.argv[1:])}\n\n{text}")
        where = f"details in {path}"
    except OSError as err:
        where = f"no details saved: {err.strerror or err}; run with --debug for the traceback"
    print(f"glpipe: internal error: {what} ({where})", file=sys.stderr)
    return INTERNAL_ERROR


if __name__ == "__main__":
    run()
