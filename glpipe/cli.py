"""``glpipe render | info`` — the command line.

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

    i = sub.add_parser("info", help="print the OpenGL context, driver and limits")
    i.add_argument("--gl", choices=("auto", "egl", "osmesa"))
    i.add_argument("--json", action="store_true", help="print JSON instead of lines")
    return parser




def _render(args) -> int:
    from .render import render
    from .scene import load_scene

    scene = load_scene(args.scene)
    frame = render(scene, backend=args.backend, size=args.size, gl=args.gl)
    for target in filter(None, (args.output, args.depth_out)):
        Path(target).parent.mkdir(parents=True, exist_ok=True)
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


COMMANDS = {"render": _render, "info": _info}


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
