"""GLSL from files: ``#include "x.glsl"`` resolved recursively, ``#line`` so errors point home.

The loader emits ``#line N S`` around every included file, where S indexes a table of source
files. The driver's messages then carry (S, N), which map back to ``path:line`` of the user's file.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ..errors import ShaderError

_INCLUDE = re.compile(r'^\s*#\s*include\s+[<"]([^">]+)[">]\s*(//.*)?$')
_VERSION = re.compile(r"^\s*#\s*version\b")
# Mesa: "0:12(5): error: ..."   NVIDIA: "0(12) : error C0000: ..."   AMD/Intel: "ERROR: 0:12: ..."
_MESSAGE_FORMS = (
    re.compile(r"^\s*(?P<src>\d+):(?P<line>\d+)\(\d+\):\s*(?P<kind>error|warning)\s*:?\s*(?P<msg>.*)$", re.I),
    re.compile(r"^\s*(?P<src>\d+)\((?P<line>\d+)\)\s*:\s*(?P<kind>error|warning)\s*\w*:\s*(?P<msg>.*)$", re.I),
    re.compile(r"^\s*(?P<kind>ERROR|WARNING):\s*(?P<src>\d+):(?P<line>\d+):\s*(?P<msg>.*)$"),
)


def shader_dir() -> Path:
    """Folder of the GLSL files shipped with glpipe (``shaders/`` in the source tree)."""
    return Path(str(resources.files("glpipe.shaders")))


def display_path(path: Path) -> str:
    """How a shader file is named in messages: ``shaders/x.glsl`` for shipped ones, else relative."""
    path = Path(path)
    try:
        return str(Path("shaders") / path.resolve().relative_to(shader_dir().resolve()))
    except ValueError:
        pass
    try:
        return os.path.relpath(path)
    except ValueError:
        return str(path)


@dataclass(frozen=True)
class ShaderSource:
    """Preprocessed GLSL: ``text`` for the driver and ``files[S]`` for source-string number S."""

    text: str
    files: tuple[Path, ...]

    def map_log(self, log: str) -> list[str]:
        """Driver log lines rewritten as ``file:line: kind: message`` (other lines kept as they are)."""
        out = []
        for raw in log.splitlines():
            for form in _MESSAGE_FORMS:
                m = form.match(raw)
                if m:
                    src = int(m["src"])
                    name = display_path(self.files[src]) if src < len(self.files) else f"<source {src}>"
                    out.append(f"{name}:{m['line']}: {m['kind'].lower()}: {m['msg'].strip()}")
                    break
        return out


def preprocess(path, defines: dict | None = None, search_dirs=(), prelude: str = "", epilogue: str = "",
               default_version: str | None = None) -> ShaderSource:
    """Resolve includes in the GLSL file ``path``; ``defines`` and ``prelude`` go right after ``#version``.

    Includes are looked up beside the including file, then in ``search_dirs``, then in glpipe's
    shaders/, and must lie inside one of those (the main file's folder tree, the search folders,
    shaders/). An include cycle, a missing file or one outside raises ShaderError naming the file
    and line.
    A file without ``#version`` gets ``default_version`` (an error when None). ``prelude`` and
    ``epilogue`` are glpipe's own code around the user's (a wrapper); they carry source numbers
    of their own, so the user's lines keep their numbers in every message.
    """
    path = Path(path)
    files: list[Path] = []
    out: list[str] = []
    defines = defines or {}

    def index_of(p: Path) -> int:
        if p not in files:
            files.append(p)
        return files.index(p)

    def header(version_line: str) -> None:
        out.append(version_line)
        out.extend(f"#define {k} {v}" for k, v in defines.items())
        if prelude:
            out.append(f"#line 1 {index_of(Path('<glpipe prelude>'))}")
            out.extend(prelude.splitlines())

    def emit(p: Path, stack: tuple[Path, ...], where: str) -> None:
        text = read_source(p, where)
        src = index_of(p)
        lines = text.splitlines()
        commented = _comment_starts(lines)
        if not stack and not any(_VERSION.match(line) and not c for line, c in zip(lines, commented)):
            if default_version is None:
                raise ShaderError([f"{display_path(p)}:1: the main shader file must start with #version"])
            header(default_version)
            out.append(f"#line 1 {src}")
        elif stack:
            out.append(f"#line 1 {src}")
        for number, line in enumerate(lines, 1):
            if commented[number - 1]:
                # a directive inside /* ... */ is comment text; blanked when it is the whole line,
                # as moderngl looks for #include lines itself
                directive = (_VERSION.match(line) or _INCLUDE.match(line)) and "*/" not in line
                out.append("" if directive else line)
                continue
            if _VERSION.match(line):
                if stack:
                    raise ShaderError([f"{display_path(p)}:{number}: #version is only allowed in the main file"])
                header(line)
                out.append(f"#line {number + 1} {src}")
                continue
            m = _INCLUDE.match(line)
            if not m:
                out.append(line)
                continue
            here = f"{display_path(p)}:{number}"
            target = _find_include(m.group(1), p.parent, search_dirs)
            if target is None:
                raise ShaderError([f"{here}: #include \"{m.group(1)}\": file not found"])
            if not any(target.is_relative_to(root) for root in roots):
                raise ShaderError([f"{here}: #include \"{m.group(1)}\": outside the shader's folder, glpipe's shaders "
                                   "and the include paths: expected a file there (add its folder with --include-path)"])
            if target in stack or target == p:
                chain = " -> ".join(display_path(s) for s in (*stack, p, target))
                raise ShaderError([f"{here}: #include cycle: {chain}"])
            emit(target, (*stack, p), here)
            out.append(f"#line {number + 1} {src}")

    # an #include may read inside the main file's folder tree, the include paths and glpipe's own
    # shaders, nothing else: a shader from elsewhere cannot pull /etc/passwd into an error message
    roots = [path.resolve().parent, *(Path(d).resolve() for d in search_dirs), shader_dir().resolve()]
    emit(path.resolve(), (), display_path(path))
    if epilogue:
        out.append(f"#line 1 {index_of(Path('<glpipe epilogue>'))}")
        out.extend(epilogue.splitlines())
    return ShaderSource("\n".join(out) + "\n", tuple(files))


MAX_SHADER_BYTES = 4 << 20


def _comment_starts(lines) -> list[bool]:
    """For each line, whether it begins inside a /* ... */ comment."""
    inside, out = False, []
    for line in lines:
        out.append(inside)
        i = 0
        while i < len(line):
            if inside:
                end = line.find("*/", i)
                if end < 0:
                    break
                inside, i = False, end + 2
            else:
                block, rest = line.find("/*", i), line.find("//", i)
                if block < 0 or 0 <= rest < block:
                    break
                inside, i = True, block + 2
    return out


def read_source(path, where: str | None = None) -> str:
    """A GLSL file's text: UTF-8 with or without a byte-order mark (editors on Windows write one).

    Unreadable files and bytes that are not UTF-8 raise ShaderError naming the file and line.
    """
    from ..errors import GlpipeError
    from ..outputs import read_input

    path = Path(path)
    try:
        # a regular file of at most 4 MiB: /dev/zero or a FIFO would read forever
        data = read_input(path, "shader", MAX_SHADER_BYTES)
    except GlpipeError as exc:
        raise ShaderError([f"{where}: {exc}" if where else str(exc)]) from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise ShaderError([f"{display_path(path)}:{line}: byte 0x{data[exc.start]:02x} is not UTF-8: "
                           f"expected the shader saved as UTF-8 text"]) from None


def include_files(path, search_dirs=()) -> list[Path]:
    """The GLSL file ``path`` and every file it includes, recursively (for watching them)."""
    found: list[Path] = []

    def walk(p: Path) -> None:
        p = p.resolve()
        if p in found:
            return
        found.append(p)
        try:
            lines = read_source(p, display_path(p)).splitlines()
        except (OSError, ShaderError):
            return
        for line in lines:
            m = _INCLUDE.match(line)
            target = _find_include(m.group(1), p.parent, search_dirs) if m else None
            if target is not None:
                walk(target)

    walk(Path(path))
    return found


def _find_include(name: str, here: Path, search_dirs) -> Path | None:
    for folder in (here, *map(Path, search_dirs), shader_dir()):
        candidate = (folder / name).resolve()
        if candidate.is_file():
            return candidate
    return None


def build_program(ctx, vertex_path, fragment_path, defines: dict | None = None, search_dirs=()):
    """A moderngl Program from two GLSL files; compile/link errors raise ShaderError with user lines."""
    return compile_program(ctx, {"vertex_shader": preprocess(vertex_path, defines, search_dirs),
                                 "fragment_shader": preprocess(fragment_path, defines, search_dirs)})


def compile_program(ctx, sources: dict):
    """A moderngl Program from preprocessed sources (stage name -> ShaderSource)."""
    import moderngl

    try:
        return ctx.program(**{stage: src.text for stage, src in sources.items()})
    except moderngl.Error as exc:
        raise ShaderError(compile_messages(str(exc), sources)) from None


def compile_messages(log: str, sources: dict) -> list[str]:
    """moderngl's error text split per stage and mapped through each stage's file table."""
    current = None
    per_stage: dict[str, list[str]] = {}
    for line in log.splitlines():
        stripped = line.strip()
        if stripped in sources:
            current = stripped
            continue
        if current:
            per_stage.setdefault(current, []).append(line)
    messages = []
    for stage, lines in per_stage.items():
        messages += [m for m in sources[stage].map_log("\n".join(lines)) if ": error:" in m] or []
    if not messages:
        # a link error or a driver format we do not parse: keep the driver's words, on one line each
        main = display_path(next(iter(sources.values())).files[0])
        body = [ln.strip() for ln in log.splitlines() if ln.strip() and not set(ln.strip()) <= {"="}]
        messages = [f"{main}: {ln}" for ln in body[:20]]
    return messages
