"""The shader playground: a fragment shader over the whole image, Shadertoy- and glslViewer-style.

Two forms of shader are accepted:

- Shadertoy's ``void mainImage(out vec4 fragColor, in vec2 fragCoord)``: glpipe adds the
  ``#version``, the Shadertoy uniforms and a ``main`` that calls it;
- a plain fragment shader with its own ``main`` (and, if it likes, its own ``#version``), which
  declares the uniforms it uses.

Uniforms are fed when declared: Shadertoy's iResolution, iTime (iGlobalTime), iTimeDelta,
iFrame, iFrameRate, iMouse, iDate, iChannelTime, iSampleRate, iChannel0..3 and
iChannelResolution; glslViewer's u_time, u_delta, u_frame, u_resolution, u_mouse,
u_tex0..N with u_texNResolution and u_buffer0..N; and any other through ``uniforms[name]``.
``fragCoord`` is gl_FragCoord: origin at the bottom-left pixel, centres at +0.5. Images come back
top row first, like every glpipe image.

Buffers A to D (Shadertoy's multi-pass) render to float textures before the image pass, in
that order; a channel bound to a buffer reads its newest image, so a buffer reading itself gets
its previous frame (feedback). glslViewer's buffers are the same file compiled once per
``BUFFER_N`` it tests, drawn before the main pass and read through ``u_bufferN``.

A Shadertoy project is a folder (``Image.glsl``, ``Buffer A.glsl`` .. ``Buffer D.glsl``,
``Common.glsl``, ``channels.toml`` naming each pass's inputs) or Shadertoy's JSON export.
"""
from __future__ import annotations

import datetime
import math
import re
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .errors import GlpipeError, ShaderError

class _Recording:
    """A moderngl context that remembers the GL objects made through it, to release them."""

    FACTORIES = ("program", "texture", "texture3d", "texture_cube", "framebuffer", "renderbuffer",
                 "depth_renderbuffer", "buffer", "vertex_array", "sampler", "query")

    def __init__(self, ctx):
        object.__setattr__(self, "_ctx", ctx)
        object.__setattr__(self, "_made", [])

    def __getattr__(self, name):
        value = getattr(self._ctx, name)
        if name in self.FACTORIES:
            def make(*args, **kwargs):
                obj = value(*args, **kwargs)
                self._made.append(obj)
                return obj
            return make
        return value

    def __setattr__(self, name, value):
        setattr(self._ctx, name, value)

    def release_made(self) -> None:
        while self._made:
            obj = self._made.pop()
            if hasattr(obj, "release"):
                obj.release()


BUFFERS = ("A", "B", "C", "D")
PIECE = 64           # pixels per side of the square a large pass is timed with (Playground._draw_in_pieces)
CALL_SECONDS = 0.25  # the longest a piece of a pass should take: Ctrl-C waits for it
PASS_NAMES = ("image", *BUFFERS)
CHANNELS_FILE = "channels.toml"
SAMPLE_RATE = 44100.0
DEFAULT_VERSION = "#version 330 core"
# Shadertoy compiles as WebGL 2 (GLSL ES 3.00): tried when desktop 3.30 rejects a shader
ES_FALLBACK = "#version 300 es"

_MAIN_IMAGE = re.compile(r"\bvoid\s+mainImage\s*\(")
_MAIN = re.compile(r"\bvoid\s+main\s*\(\s*(void)?\s*\)")
_COMMENTS = re.compile(r"//[^\n]*|/\*.*?\*/", re.S)
_VERSION_LINE = re.compile(r"^[ \t]*#[ \t]*version[ \t]+(\d+)[ \t]*(\w+)?", re.M)
_GLSLVIEWER_BUFFER = re.compile(r"\bBUFFER_(\d+)\b")
# Mesa: "0:12(5): error: ..." and "0:3(6): preprocessor error: ..."; NVIDIA: "0(12) : error C0000: ...";
# AMD/Intel: "ERROR: 0:12: ..."
_MESSAGES = (
    re.compile(r"^\s*(?P<src>\d+):(?P<line>\d+)\(\d+\):\s*(?:preprocessor\s+)?(?P<kind>error|warning)\s*:?\s*(?P<msg>.*)$", re.I),
    re.compile(r"^\s*(?P<src>\d+)\((?P<line>\d+)\)\s*:\s*(?P<kind>error|warning)\s*\w*:\s*(?P<msg>.*)$", re.I),
    re.compile(r"^\s*(?P<kind>ERROR|WARNING):\s*(?P<src>\d+):(?P<line>\d+):\s*(?P<msg>.*)$"),
)
_LINE_DIRECTIVE = re.compile(r"^#line (\d+) (\d+)$", re.M)   # as preprocess writes them
LINE_STRIDE = 100000
_FLAT_CHANNEL = re.compile(r"call to `texture\w*\(sampler2D, vec3")
_SIGNATURE = re.compile(r"^\w+ \w+\(.*\)$")
_QUOTED = re.compile(r"[`'\"](\w+)'")

FILTERS = ("mipmap", "linear", "nearest")
WRAPS = ("repeat", "clamp")   # Shadertoy's two
# Shadertoy's key codes for the names people write (letters and digits are their ASCII codes)
KEY_NAMES = {"backspace": 8, "tab": 9, "enter": 13, "shift": 16, "ctrl": 17, "alt": 18, "escape": 27, "space": 32,
             "pageup": 33, "pagedown": 34, "end": 35, "home": 36, "left": 37, "up": 38, "right": 39, "down": 40}


def strip_comments(source: str) -> str:
    # newlines inside block comments are kept so that line numbers still count
    return _COMMENTS.sub(lambda m: "\n" * m.group(0).count("\n"), source)


def is_shadertoy(source: str) -> bool:
    """A shader with ``mainImage`` and no ``main`` of its own gets the Shadertoy wrapper."""
    code = strip_comments(source)
    return bool(_MAIN_IMAGE.search(code)) and not _MAIN.search(code)


def version_of(source: str) -> tuple[int, bool] | None:
    """(number, is ES) of the shader's ``#version``, or None without one."""
    m = _VERSION_LINE.search(strip_comments(source))
    if not m:
        return None
    number = int(m.group(1))
    return number, number == 100 or (m.group(2) or "").lower() == "es"


def _parse_version(line: str) -> tuple[int, bool]:
    return version_of(line) or (330, False)


def translate_version(version_line: str, newest: int) -> str:
    """The user's #version as this context takes it: desktop versions above the context's become
    its own (4.60 -> 4.50 on Mesa 22), and "compatibility" becomes core (a core context has no
    other; Mesa still takes gl_FragColor and texture2D there). ES versions are kept: llvmpipe's
    core context compiles them when every stage has the same."""
    number, es = _parse_version(version_line)
    if es:
        return version_line
    profile = "" if number < 150 else " core"
    return f"#version {min(number, newest)}{profile}"


def vertex_shader(version_line: str) -> str:
    """The fullscreen triangle in the fragment shader's own GLSL version (ES stages must match)."""
    number, es = _parse_version(version_line)
    old = number < 130 or (es and number < 300)
    return (f"{version_line}\n" + ("precision highp float;\n" if es else "")
            + f"{'attribute' if old else 'in'} vec2 glpipe_corner;\n"
            "void main() {\n    gl_Position = vec4(glpipe_corner, 0.0, 1.0);\n}\n")


def shadertoy_prelude(version_line: str, kinds: list[str]) -> str:
    number, es = _parse_version(version_line)
    samplers = [{"cube": "samplerCube", "3d": "sampler3D"}.get(kind, "sampler2D") for kind in kinds]
    lines = ["precision highp float;", "precision highp int;"] if es else []
    if es and "3d" in kinds:
        lines.append("precision highp sampler3D;")      # ES gives sampler3D no default precision
    lines += ["uniform vec3 iResolution;", "uniform float iTime;", "uniform float iGlobalTime;",
              "uniform float iTimeDelta;", "uniform int iFrame;", "uniform float iFrameRate;",
              "uniform vec4 iMouse;", "uniform vec4 iDate;", "uniform float iSampleRate;",
              "uniform float iChannelTime[4];", "uniform vec3 iChannelResolution[4];"]
    lines += [f"uniform {s} iChannel{k};" for k, s in enumerate(samplers)]
    if not (number < 130 or (es and number < 300)):
        lines.append("out vec4 glpipe_frag_color;")
    return "\n".join(lines) + "\n"


def shadertoy_epilogue(version_line: str) -> str:
    number, es = _parse_version(version_line)
    target = "gl_FragColor" if number < 130 or (es and number < 300) else "glpipe_frag_color"
    return ("void main() {\n    vec4 color = vec4(0.0, 0.0, 0.0, 1.0);\n    mainImage(color, gl_FragCoord.xy);\n"
            f"    {target} = color;\n}}\n")


# --- what a channel reads ------------------------------------------------------------------------
@dataclass
class ChannelSpec:
    """A channel's source and its sampler settings (None: Shadertoy's default for the source)."""

    source: object = None   # None, an image path, a cube folder, an (H, W, 3|4) array, "A".."D", "keyboard"
    filter: str | None = None
    wrap: str | None = None
    vflip: bool | None = None


def parse_channel(spec, where: str = "channel") -> ChannelSpec:
    """``SOURCE[,filter=F][,wrap=W][,vflip=true|false]`` (a string), a dict, or a ChannelSpec."""
    if isinstance(spec, ChannelSpec):
        return spec
    if isinstance(spec, dict):
        unknown = set(spec) - {"source", "filter", "wrap", "vflip"}
        if unknown:
            raise GlpipeError(f"{where}: unknown key {sorted(unknown)[0]!r}: expected source, filter, wrap, vflip")
        out = ChannelSpec(spec.get("source"))
        options = {k: spec[k] for k in ("filter", "wrap", "vflip") if k in spec}
    elif isinstance(spec, str):
        parts = spec.split(",")
        # options are only the trailing key=value parts, so a comma in a file name survives
        options = {}
        while len(parts) > 1 and re.fullmatch(r"\s*(filter|wrap|vflip)\s*=.*", parts[-1]):
            key, _, value = parts.pop().partition("=")
            options[key.strip()] = value.strip()
        out = ChannelSpec(",".join(parts))
    else:
        return ChannelSpec(spec)
    for key, value in options.items():
        if key == "vflip":
            text = str(value).lower()
            if text not in ("true", "false", "1", "0"):
                raise GlpipeError(f"{where}: vflip={value!r}: expected true or false")
            out.vflip = text in ("true", "1")
        else:
            choices = FILTERS if key == "filter" else WRAPS
            if str(value).lower() not in choices:
                raise GlpipeError(f"{where}: {key}={value!r}: expected one of {', '.join(choices)}")
            setattr(out, key, str(value).lower())
    return out


def buffer_name(source) -> str | None:
    """"A", "buffer a", "Buffer A", "buffer-a" -> "A"; anything else None."""
    if not isinstance(source, str):
        return None
    text = re.sub(r"^buffer[\s_-]*", "", source.strip(), flags=re.I).upper()
    return text if text in BUFFERS else None


def key_code(text) -> int:
    """A key as Shadertoy numbers it: a code 0..255, a letter or digit, or a name (space, left, ...)."""
    t = str(text).strip()
    if isinstance(text, int) or (t.isdigit() and len(t) > 1):
        code = int(t)                      # a code; one character is that key ("5" is the 5 key)
    elif len(t) == 1 and t.isascii() and t.isalnum():
        code = ord(t.upper())
    elif t.lower() in KEY_NAMES:
        code = KEY_NAMES[t.lower()]
    else:
        raise GlpipeError(f"--key {text!r}: expected a key code 0..255, a letter or digit, or one of {', '.join(KEY_NAMES)}")
    if not 0 <= code <= 255:
        raise GlpipeError(f"--key {text!r}: expected a key code 0..255")
    return code


@dataclass
class Channel:
    """What a sampler is bound to: an image, a cube map, the keyboard, or a buffer's newest frame."""

    kind: str           # "2d", "cube", "3d", "keyboard" or "buffer"
    texture: object = None
    resolution: tuple = (0.0, 0.0, 0.0)
    buffer: str | None = None
    sampler: object = None
    mipmaps: bool = False


# --- the passes ----------------------------------------------------------------------------------
@dataclass
class PassSource:
    """One pass before compiling: its file, Common code, defines and what its channels read."""

    name: str                       # "image", "A".."D", or "0".. for glslViewer's buffers
    path: Path
    channels: list = field(default_factory=list)
    defines: dict = field(default_factory=dict)
    common: Path | None = None
    shown: dict = field(default_factory=dict)   # file -> how messages name it (JSON passes)


def _display(path: Path, shown: dict) -> str:
    from .gpu.program import display_path

    return shown.get(Path(path).resolve()) or display_path(path)


class Pass:
    """One fragment program drawn over the viewport (a buffer or the image)."""

    def __init__(self, ctx, source: PassSource, channel_kinds: list[str], search_dirs=(), corner=None):
        from .gpu.program import read_source

        self.name = source.name
        self.path = Path(source.path)
        self.shown = dict(source.shown)
        main_name = _display(self.path, self.shown)
        text = read_source(self.path, main_name)
        self.shadertoy = is_shadertoy(text)
        own_version = version_of(text) is not None
        if self.shadertoy and not own_version:
            try:
                self.program, self.fragment = self._compile(ctx, source, channel_kinds, search_dirs, DEFAULT_VERSION)
            except ShaderError as first:
                if getattr(first, "stage", None) == "preprocess":
                    raise
                try:
                    self.program, self.fragment = self._compile(ctx, source, channel_kinds, search_dirs, ES_FALLBACK)
                except ShaderError:
                    raise first from None
        else:
            line = None
            if own_version:
                code = strip_comments(text)
                line = code[_VERSION_LINE.search(code).start():].splitlines()[0].strip()
            self.program, self.fragment = self._compile(ctx, source, channel_kinds, search_dirs, line or DEFAULT_VERSION,
                                                        own_version)
        self.vao = ctx.vertex_array(self.program, [(corner, "2f", "glpipe_corner")])
        shown = {str(v) for v in self.shown.values()}
        self.files = [p for p in self.fragment.files if not str(p).startswith("<") and str(p) not in shown]

    def _compile(self, ctx, source: PassSource, kinds, search_dirs, version_line, has_version=False):
        from .gpu.program import preprocess, ShaderSource

        defines = dict(source.defines)
        with tempfile.TemporaryDirectory(prefix="glpipe-") as folder:
            try:
                if self.shadertoy:
                    defines.setdefault("HW_PERFORMANCE", 1)
                    prelude, epilogue = shadertoy_prelude(version_line, kinds), shadertoy_epilogue(version_line)
                    if has_version:
                        # the user's #version must open the program: Common goes in with the prelude
                        if source.common is not None:
                            from .gpu.program import read_source

                            prelude += read_source(source.common) + "\n"
                        fragment = preprocess(self.path, defines, search_dirs, prelude=prelude, epilogue=epilogue,
                                              default_version=version_line)
                    else:
                        # a driver file includes Common then the pass, so each keeps its own file and lines
                        driver = Path(folder) / "driver.glsl"
                        files = [source.common] if source.common is not None else []
                        driver.write_text("".join(f'#include "{Path(f).resolve()}"\n' for f in (*files, self.path)))
                        folders = [Path(f).resolve().parent for f in (*files, self.path)]
                        fragment = preprocess(driver, defines, (*folders, *search_dirs), prelude=prelude,
                                              epilogue=epilogue, default_version=version_line)
                        fragment = ShaderSource(fragment.text, tuple(Path("<glpipe driver>") if p == driver.resolve() else p
                                                                     for p in fragment.files))
                else:
                    fragment = preprocess(self.path, defines, search_dirs, default_version=version_line)
            except ShaderError as exc:
                exc.stage = "preprocess"
                raise
        # Mesa's messages do not always carry the right source-string number (measured: the first
        # error after an #include names string 0), but their line numbers are right: so each file's
        # lines are numbered from file_index * LINE_STRIDE, and the line alone says where it is
        text = _LINE_DIRECTIVE.sub(lambda m: f"#line {int(m[2]) * LINE_STRIDE + int(m[1])} {m[2]}", fragment.text)
        # the version the driver sees; the line count is unchanged, so messages keep their lines
        version_line = translate_version(version_line, max(330, getattr(ctx, "version_code", 330)))
        text = re.sub(r"^[ \t]*#[ \t]*version\b[^\n]*", version_line, text, count=1, flags=re.M)
        fragment = ShaderSource(text, tuple(Path(self.shown.get(Path(p), p)) if Path(p) in self.shown else p
                                            for p in fragment.files))
        return self._link(ctx, vertex_shader(version_line), fragment), fragment

    def _link(self, ctx, vertex: str, fragment):
        import moderngl

        try:
            return ctx.program(vertex_shader=vertex, fragment_shader=fragment.text)
        except moderngl.Error as exc:
            raise ShaderError(self._messages(str(exc), fragment)) from None

    def _messages(self, log: str, fragment) -> list[str]:
        """The driver's log as ``file:line: error: message`` at the user's lines, link errors too."""
        from .gpu.program import display_path

        main = _display(self.path, self.shown)
        stage, out, listing = None, [], False
        for raw in log.splitlines():
            text = raw.strip()
            if text in ("vertex_shader", "fragment_shader", "Program"):
                stage = text
                continue
            if not text or set(text) <= {"="} or text.startswith("GLSL "):
                continue
            m = next((m for m in map(lambda form: form.match(raw), _MESSAGES) if m), None)
            if stage == "fragment_shader" and m:
                if m["kind"].lower() != "error":
                    continue
                src, line = divmod(int(m["line"]), LINE_STRIDE)
                file = fragment.files[src] if src < len(fragment.files) else None
                msg = m["msg"].strip()
                if _SIGNATURE.match(msg) and listing:
                    continue        # Mesa lists every overload of a builtin, one message each
                listing = msg.endswith("candidates are:")
                msg = re.sub(r";?\s*candidates are:$", "", msg)
                if self.shadertoy and _FLAT_CHANNEL.search(msg):
                    # a Shadertoy channel is typed by what it is bound to: this one needs a 3D source
                    msg += " (a channel read with a 3D direction needs a cube map or a volume: --channelK CUBEDIR or VOLUME.npy)"
                if file is None or str(file).startswith("<"):
                    out.append(f"{main}: error: {msg} (in glpipe's {self._wrapper_word()})")
                else:
                    out.append(f"{display_path(file)}:{line}: error: {msg}")
            elif stage == "fragment_shader":
                if text.lower().startswith("error"):
                    out.append(f"{main}: {text}")
            elif stage == "vertex_shader":
                out.append(f"{main}: error: glpipe's vertex shader for this #version: {text}")
            else:
                # a link error carries no line: point at the first line naming the function it quotes
                msg = re.sub(r"^error:\s*", "", text, flags=re.I)
                out.append(f"{self._where(fragment, msg) or main}: error: {msg}")
        return out[:20] or [f"{main}: error: the shader does not compile (the driver gave no message)"]

    def _wrapper_word(self) -> str:
        return "Shadertoy wrapper" if self.shadertoy else "wrapper"

    def _where(self, fragment, message: str) -> str | None:
        from .gpu.program import display_path, read_source

        m = _QUOTED.search(message)
        if not m or m.group(1) in ("main", "mainImage"):
            return None
        word = re.compile(rf"\b{re.escape(m.group(1))}\b")
        for p in fragment.files:
            if str(p).startswith("<"):
                continue
            real = next((k for k, v in self.shown.items() if str(v) == str(p)), p)
            try:
                lines = strip_comments(read_source(real)).splitlines()
            except (OSError, ShaderError):
                continue
            for number, line in enumerate(lines, 1):
                if word.search(line):
                    return f"{self.shown.get(Path(real)) or display_path(real)}:{number}"
        return None

    def set(self, name: str, value) -> bool:
        """Set a uniform if the program declares (and uses) it; returns whether it did."""
        if name not in self.program:
            return False
        uniform = self.program[name]
        if isinstance(value, np.ndarray) and value.ndim == 2:
            # a float array (one row per element): the compiler may keep only the leading elements used
            uniform.write(np.ascontiguousarray(value[: uniform.array_length], dtype="f4").tobytes())
        elif uniform.fmt.endswith("i") and not isinstance(value, (tuple, list)):
            uniform.value = int(value)
        else:
            uniform.value = value
        return True


# --- projects: a folder or Shadertoy's JSON export -----------------------------------------------
@dataclass
class Project:
    """What ``Playground`` draws: the image pass, buffers in order, per-pass channels."""

    image: PassSource
    buffers: list = field(default_factory=list)
    temp: object = None          # keeps a JSON export's pass files alive


def _pass_key(name: str) -> str | None:
    text = name.strip().lower()
    if text == "image":
        return "image"
    return buffer_name(text)


def load_folder(folder: Path) -> Project:
    """Image.glsl, Buffer A..D.glsl, Common.glsl and channels.toml (each pass's iChannel0..3)."""
    folder = Path(folder)
    files = {p.stem.lower(): p for p in sorted(folder.iterdir()) if p.suffix.lower() in (".glsl", ".frag", ".fs")}
    if "image" not in files:
        raise GlpipeError(f"{folder}: a Shadertoy project folder needs Image.glsl (and may have Buffer A.glsl .. "
                          "Buffer D.glsl, Common.glsl, channels.toml)")
    for stem in files:
        if stem in ("sound", "cube a") or stem.startswith("cube"):
            raise GlpipeError(f"{files[stem]}: {'sound' if stem == 'sound' else 'cube-map'} passes are not supported "
                              "(supported: Image, Buffer A .. Buffer D, Common)")
    common = files.get("common")
    channels: dict[str, list] = {}
    table_path = folder / CHANNELS_FILE
    if table_path.exists():
        import tomllib

        try:
            table = tomllib.loads(table_path.read_text(encoding="utf-8-sig"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise GlpipeError(f"{table_path}: {exc}") from None
        for pass_name, inputs in table.items():
            key = _pass_key(pass_name)
            if key is None or not isinstance(inputs, dict):
                raise GlpipeError(f"{table_path}: [{pass_name}]: expected a table named Image or Buffer A .. Buffer D")
            row = [None] * 4
            for channel, spec in inputs.items():
                m = re.fullmatch(r"iChannel([0-3])", channel)
                if not m:
                    raise GlpipeError(f"{table_path}: [{pass_name}] {channel}: expected iChannel0 .. iChannel3")
                where = f"{table_path}: [{pass_name}] {channel}"
                parsed = parse_channel(spec if isinstance(spec, (dict, str)) else str(spec), where)
                row[int(m.group(1))] = _resolve_source(parsed, folder, where)
            channels[key] = row
    buffers = []
    for name in BUFFERS:
        path = files.get(f"buffer {name.lower()}") or files.get(f"buffer_{name.lower()}") or files.get(f"buffer{name.lower()}")
        if path is not None:
            buffers.append(PassSource(name, path, channels.get(name, [None] * 4), common=common))
        elif name in channels:
            raise GlpipeError(f"{table_path}: [Buffer {name}]: no 'Buffer {name}.glsl' in {folder}")
    image = PassSource("image", files["image"], channels.get("image", [None] * 4), common=common)
    return Project(image, buffers)


def _resolve_source(spec: ChannelSpec, folder: Path, where: str) -> ChannelSpec:
    source = spec.source
    if source is None or buffer_name(source) or (isinstance(source, str) and source.lower() == "keyboard"):
        return spec
    path = Path(source)
    path = path if path.is_absolute() else folder / path
    if not path.exists():
        raise GlpipeError(f"{where}: {source!r} not found: expected an image, a cube-map folder, Buffer A..D or keyboard")
    return replace(spec, source=str(path))


def load_json(path: Path) -> Project:
    """Shadertoy's JSON export: its passes' code in a temporary folder, named as the JSON's passes."""
    import json

    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8-sig"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise GlpipeError(f"{path}: cannot read a Shadertoy JSON export: {exc}") from None
    if isinstance(data, list) and data:
        data = data[0]
    if isinstance(data, dict) and "Shader" in data:
        data = data["Shader"]
    passes = data.get("renderpass") if isinstance(data, dict) else None
    if not isinstance(passes, list) or not passes:
        raise GlpipeError(f"{path}: expected Shadertoy's export with a 'renderpass' list")
    temp = tempfile.TemporaryDirectory(prefix="glpipe-json-")
    folder = Path(temp.name)
    outputs: dict[str, str] = {}    # output id -> buffer letter
    named = []
    for k, rp in enumerate(passes):
        kind = str(rp.get("type", "")).lower()
        name = str(rp.get("name") or kind or f"pass {k}")
        if kind == "buffer":
            letter = buffer_name(name) or BUFFERS[sum(1 for _, t, _ in named if t == "buffer")]
            for out in rp.get("outputs") or []:
                outputs[str(out.get("id"))] = letter
            name = f"Buffer {letter}"
        elif kind not in ("image", "common"):
            raise GlpipeError(f"{path}: renderpass {k} ({name}): {kind or 'untyped'} passes are not supported "
                              "(supported: image, buffer, common)")
        named.append((k, kind, name))
    files, shown = {}, {}
    for k, kind, name in named:
        file = folder / f"{name}.glsl"
        code = passes[k].get("code")
        if not isinstance(code, str):
            raise GlpipeError(f"{path}: renderpass {k} ({name}): expected its code as a string")
        file.write_text(code, encoding="utf-8")
        files[name] = file
        shown[file.resolve()] = f"{path} ({name})"
    common = None
    for k, kind, name in named:
        if kind == "common":
            common = files[name]
    project_passes = {}
    for k, kind, name in named:
        if kind == "common":
            continue
        row = [None] * 4
        for item in passes[k].get("inputs") or []:
            channel = int(item.get("channel", 0))
            where = f"{path}: {name} iChannel{channel}"
            row[channel] = _json_input(item, outputs, path.parent, where)
        project_passes[name] = PassSource("image" if kind == "image" else buffer_name(name), files[name], row,
                                          common=common, shown=shown)
    image = next((p for p in project_passes.values() if p.name == "image"), None)
    if image is None:
        raise GlpipeError(f"{path}: expected an image renderpass")
    buffers = sorted((p for p in project_passes.values() if p.name != "image"), key=lambda p: p.name)
    return Project(image, buffers, temp)


def _json_input(item: dict, outputs: dict, folder: Path, where: str) -> ChannelSpec:
    ctype = str(item.get("ctype") or item.get("type") or "").lower()
    sampler = item.get("sampler") or {}
    spec = ChannelSpec()
    if sampler.get("filter") in FILTERS:
        spec.filter = sampler["filter"]
    if sampler.get("wrap") in WRAPS:
        spec.wrap = sampler["wrap"]
    if "vflip" in sampler:
        spec.vflip = str(sampler["vflip"]).lower() == "true"
    if ctype == "buffer":
        letter = outputs.get(str(item.get("id")))
        if letter is None:
            raise GlpipeError(f"{where}: reads buffer output {item.get('id')!r}, which no renderpass writes")
        spec.source = letter
    elif ctype == "keyboard":
        spec.source = "keyboard"
    elif ctype in ("texture", "cubemap", "volume"):
        src = str(item.get("filepath") or item.get("src") or "")
        stem = Path(src).name
        candidates = [folder / stem, folder / "media" / stem]
        if ctype == "cubemap":
            candidates = [folder / Path(stem).stem, folder / "media" / Path(stem).stem]
        elif ctype == "volume":
            # Shadertoy's volumes are its own binary format: glpipe reads the same data as .npy
            candidates = [folder / (Path(stem).stem + ".npy"), folder / "media" / (Path(stem).stem + ".npy")]
        found = next((c for c in candidates if c.exists()), None)
        if found is None:
            raise GlpipeError(f"{where}: {ctype} {src!r} not found: expected {candidates[0].name} beside the JSON"
                              + {"cubemap": " (a folder of px nx py ny pz nz images)",
                                 "volume": " (a (D, H, W[, C]) array)"}.get(ctype, ""))
        spec.source = str(found)
    else:
        raise GlpipeError(f"{where}: {ctype or 'untyped'} inputs are not supported (supported: texture, cubemap, "
                          "volume, buffer, keyboard)")
    return spec


def watch_files(shader, buffers=(), common=None, include_paths=()) -> list[Path]:
    """Every file a playground made from these arguments reads: what --watch watches."""
    from .gpu.program import include_files

    paths = []
    shader = Path(shader)
    if shader.is_dir():
        paths += [p for p in sorted(shader.iterdir()) if p.suffix.lower() in (".glsl", ".frag", ".fs", ".toml")]
    elif shader.suffix.lower() == ".json":
        paths.append(shader)
    else:
        paths += include_files(shader, include_paths)
    for p in [*buffers, *([common] if common else [])]:
        paths += include_files(p, include_paths)
    out = []
    for p in paths:
        p = Path(p).resolve()
        if p not in out:
            out.append(p)
    return out


# --- the playground ------------------------------------------------------------------------------
class Playground:
    """Render a fragment shader headless.

    >>> pg = Playground("wave.frag", size=(256, 256))
    >>> pg.uniforms["u_speed"] = 2.0
    >>> image = pg.render(time=1.5)          # (H, W, 4) uint8, top row first

    shader   : a fragment shader, a Shadertoy project folder, or Shadertoy's JSON export
    channels : up to four of: an image path, a cube-map folder (px/nx/py/ny/pz/nz images),
               a (H, W, 3|4) uint8 array, "A".."D" for a buffer, "keyboard", a ChannelSpec or
               "SOURCE,filter=nearest,wrap=clamp,vflip=false"; None leaves a channel empty.
               They apply to every pass that ``pass_channels`` does not set.
    buffers  : {"A": "buffer_a.frag", ...}, rendered in order A..D before the image
    pass_channels : {"image": [...], "A": [...]}, one pass's channels (None entries: ``channels``)
    common   : Shadertoy's Common code, put before every pass
    textures : glslViewer's u_tex0..N (images); by default u_texK samples channel K
    include_paths : folders searched for ``#include`` after the including file's
    keep_alpha : keep a Shadertoy image's alpha (Shadertoy shows it opaque)
    start_date : iDate of time 0 (default: now); frame k's iDate is start_date + its iTime
    keys     : keys held down for the keyboard texture (codes, letters or names)
    """

    def __init__(self, shader, size=(512, 512), channels=None, buffers=None, gl: str | None = None,
                 pass_channels=None, common=None, textures=None, include_paths=(), keep_alpha: bool = False,
                 start_date: datetime.datetime | None = None, keys=()):
        from .gpu.context import gl_context

        self.context = gl_context(gl)
        self.ctx = _Recording(self.context.ctx)  # every GL object made through it is released by close()
        self.size = tuple(int(v) for v in size)
        if max(self.size) > self.context.max_size or min(self.size) <= 0:
            raise GlpipeError(f"size {self.size[0]}x{self.size[1]}: expected 1..{self.context.max_size} pixels per side")
        self.shader = Path(shader)
        self.uniforms: dict = {}
        self.keep_alpha = keep_alpha
        self.start_date = start_date or datetime.datetime.now()
        self.keys = sorted({key_code(k) for k in keys})
        self.include_paths = [Path(p) for p in include_paths]
        for folder in self.include_paths:
            if not folder.is_dir():
                raise GlpipeError(f"--include-path {folder}: not a folder")
        project = self._project(shader, buffers, common)
        self._project_temp = project.temp
        defaults = [parse_channel(c, f"channel{k}") for k, c in enumerate((list(channels or []) + [None] * 4)[:4])]
        overrides = {}
        sources = [*project.buffers, project.image]
        for key, row in (pass_channels or {}).items():
            name = _pass_key(str(key))
            if name not in [s.name for s in sources]:
                raise GlpipeError(f"--bind {key}: expected the pass image or a buffer that is given (A..D)")
            overrides[name] = row
        self._images: dict = {}
        self._samplers: dict = {}
        self._empty = None
        self.keyboard = None
        self.corner = self.ctx.buffer(np.array([-1.0, -1.0, 3.0, -1.0, -1.0, 3.0], dtype="f4").tobytes())
        given = {s.name for s in sources}
        self.bindings: dict[str, list[Channel]] = {}
        for s in sources:
            row = [parse_channel(c, f"{s.name} channel{k}") if c is not None else None for k, c in enumerate(s.channels)]
            extra = [parse_channel(c, f"{s.name} channel{k}") if c is not None else None
                     for k, c in enumerate((list(overrides.get(s.name) or []) + [None] * 4)[:4])]
            row = [extra[k] or (row[k] if k < len(row) else None) or defaults[k] for k in range(4)]
            channels_here = []
            for k, spec in enumerate(row):
                channel = self._channel(spec)
                if channel.kind == "buffer" and channel.buffer not in given:
                    pass_name = "the image" if s.name == "image" else f"buffer {s.name}"
                    raise GlpipeError(f"{pass_name}'s iChannel{k} reads buffer {channel.buffer}, but no "
                                      f"--buffer-{channel.buffer.lower()} is given")
                channels_here.append(channel)
            self.bindings[s.name] = channels_here
        self.textures = [self._channel(parse_channel(t, f"u_tex{k}")) for k, t in enumerate(textures or [])]
        # glslViewer multipass: the main file compiled once per BUFFER_N it mentions
        text = strip_comments(self._read(project.image.path))
        self.glslviewer_buffers = sorted({int(n) for n in _GLSLVIEWER_BUFFER.findall(text)})
        for n in self.glslviewer_buffers:
            sources.insert(len(sources) - 1, PassSource(str(n), project.image.path, [], {f"BUFFER_{n}": 1},
                                                        shown=project.image.shown))
            self.bindings[str(n)] = self.bindings["image"]
        self.passes = {}
        for s in sources:
            self.passes[s.name] = Pass(self.ctx, s, [c.kind for c in self.bindings[s.name]], self.include_paths, self.corner)
        self.buffer_passes = {name: p for name, p in self.passes.items() if name != "image"}
        self.image_pass = self.passes["image"]
        # two float textures per buffer: the newest image, and the one being drawn
        self.buffer_targets = {name: [self._float_target(), self._float_target()] for name in self.buffer_passes}
        self.newest = {name: 0 for name in self.buffer_passes}
        self.mipmapped = {c.buffer for row in self.bindings.values() for c in row if c.kind == "buffer" and c.mipmaps}
        self.image_target = self.ctx.framebuffer([self.ctx.texture(self.size, 4)])
        self.frame = 0
        self.last_time = None

    # --- set-up ----------------------------------------------------------------------------------
    @staticmethod
    def _read(path) -> str:
        from .gpu.program import read_source

        return read_source(path)

    def _project(self, shader, buffers, common) -> Project:
        shader = Path(shader)
        buffers = {k.upper(): v for k, v in (buffers or {}).items()}
        unknown = set(buffers) - set(BUFFERS)
        if unknown:
            raise GlpipeError(f"buffers: expected names among A, B, C, D, got {', '.join(sorted(unknown))}")
        if shader.is_dir():
            project = load_folder(shader)
        elif shader.suffix.lower() == ".json":
            project = load_json(shader)
        else:
            if not shader.exists():
                raise GlpipeError(f"{shader}: no such shader file")
            project = Project(PassSource("image", shader))
        if common is not None:
            if not Path(common).is_file():
                raise GlpipeError(f"--common {common}: no such file")
            for s in (project.image, *project.buffers):
                s.common = Path(common)
        have = {s.name for s in project.buffers}
        for name in BUFFERS:
            if name in buffers:
                if name in have:
                    raise GlpipeError(f"buffer {name} is given twice: by {shader} and by --buffer-{name.lower()}")
                if not Path(buffers[name]).is_file():
                    raise GlpipeError(f"--buffer-{name.lower()} {buffers[name]}: no such shader file")
                project.buffers.append(PassSource(name, Path(buffers[name]), common=project.image.common))
        project.buffers.sort(key=lambda s: s.name)
        return project

    def _float_target(self):
        texture = self.ctx.texture(self.size, 4, dtype="f4")
        fbo = self.ctx.framebuffer([texture])
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        return fbo

    def _sampler(self, filter_: str, wrap: str, kind: str):
        key = (filter_, wrap, kind)
        if key not in self._samplers:
            import moderngl

            mins = {"mipmap": moderngl.LINEAR_MIPMAP_LINEAR, "linear": moderngl.LINEAR, "nearest": moderngl.NEAREST}
            mag = moderngl.NEAREST if filter_ == "nearest" else moderngl.LINEAR
            repeat = wrap != "clamp" and kind != "cube"
            self._samplers[key] = self.ctx.sampler(filter=(mins[filter_], mag), repeat_x=repeat, repeat_y=repeat,
                                                   repeat_z=repeat)
        return self._samplers[key]

    def _channel(self, spec: ChannelSpec) -> Channel:
        source = spec.source
        defaults = {"filter": "mipmap", "wrap": "repeat", "vflip": True}
        if source is None or (isinstance(source, str) and source == ""):
            # an empty channel reads black, as on Shadertoy, not whatever texture the unit last held
            if self._empty is None:
                self._empty = self.ctx.texture((1, 1), 4, bytes(4))
            channel = Channel("2d", self._empty)
        elif isinstance(source, str) and source.lower() == "keyboard":
            channel = self._keyboard()
            defaults = {"filter": "nearest", "wrap": "clamp", "vflip": False}
        elif buffer_name(source) and not Path(source).exists():
            channel = Channel("buffer", buffer=buffer_name(source), resolution=(*map(float, self.size), 1.0))
            defaults = {"filter": "linear", "wrap": "clamp", "vflip": True}
        elif isinstance(source, np.ndarray):
            channel = self._image_channel(source, spec.vflip is not False)
        else:
            path = Path(source)
            if path.is_dir():
                channel = self._cube_channel(path)
                defaults = {"filter": "linear", "wrap": "clamp", "vflip": False}
            elif path.suffix.lower() == ".npy":
                channel = self._volume_channel(path)
                defaults = {"filter": "linear", "wrap": "repeat", "vflip": False}
            else:
                vflip = spec.vflip is not False
                if (path, vflip) not in self._images:
                    from .compare import load_image

                    self._images[(path, vflip)] = self._image_channel(load_image(path), vflip)
                channel = self._images[(path, vflip)]
        filter_ = spec.filter or defaults["filter"]
        wrap = spec.wrap or defaults["wrap"]
        return replace(channel, sampler=self._sampler(filter_, wrap, channel.kind), mipmaps=filter_ == "mipmap")

    def _keyboard(self) -> Channel:
        if self.keyboard is None:
            # Shadertoy's keyboard: 256 x 3 texels, rows: held down, pressed this frame, toggled
            self.keyboard = self.ctx.texture((256, 3), 1, self._key_rows(0).tobytes())
        return Channel("keyboard", self.keyboard, (256.0, 3.0, 1.0))

    def _key_rows(self, frame: int) -> np.ndarray:
        rows = np.zeros((3, 256), np.uint8)
        for code in self.keys:
            rows[0, code] = 255
            rows[1, code] = 255 if frame == 0 else 0   # the press happens at the first frame
            rows[2, code] = 255
        return rows

    def _image_channel(self, rgba: np.ndarray, vflip: bool = True) -> Channel:
        rgba = np.asarray(rgba, dtype=np.uint8)
        if rgba.shape[-1] == 3:
            rgba = np.concatenate([rgba, np.full(rgba.shape[:2] + (1,), 255, np.uint8)], axis=2)
        h, w = rgba.shape[:2]
        # vflip (Shadertoy's default): texture row 0 is t = 0, the bottom of the picture
        texture = self.ctx.texture((w, h), 4, np.ascontiguousarray(rgba[::-1] if vflip else rgba).tobytes())
        texture.build_mipmaps()
        return Channel("2d", texture, (float(w), float(h), 1.0))

    def _volume_channel(self, path: Path) -> Channel:
        """A 3D texture from a .npy volume: (D, H, W) or (D, H, W, C), uint8 or float, C 1..4."""
        try:
            volume = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise GlpipeError(f"{path}: cannot read a .npy volume: {exc}") from None
        if volume.ndim == 3:
            volume = volume[..., None]
        if volume.ndim != 4 or not 1 <= volume.shape[3] <= 4 or volume.dtype.kind not in "uf":
            raise GlpipeError(f"{path}: expected a (D, H, W) or (D, H, W, 1..4) array of uint8 or floats, "
                              f"got {volume.dtype} {volume.shape}")
        dtype = "f1" if volume.dtype == np.uint8 else "f4"
        data = np.ascontiguousarray(volume, dtype=np.uint8 if dtype == "f1" else np.float32)
        d, h, w, c = data.shape
        texture = self.ctx.texture3d((w, h, d), c, data.tobytes(), dtype=dtype)
        texture.build_mipmaps()
        return Channel("3d", texture, (float(w), float(h), float(d)))

    def _cube_channel(self, folder: Path) -> Channel:
        from .compare import load_image

        faces = []
        for name in ("px", "nx", "py", "ny", "pz", "nz"):
            found = [p for p in folder.iterdir() if p.stem.lower() == name]
            if not found:
                raise GlpipeError(f"{folder}: cube map face {name} missing: expected px, nx, py, ny, pz, nz images")
            faces.append(load_image(found[0]))
        size = faces[0].shape[:2]
        if size[0] != size[1] or any(f.shape[:2] != size for f in faces):
            raise GlpipeError(f"{folder}: cube map faces must be square and all the same size, got "
                              + ", ".join(f"{f.shape[1]}x{f.shape[0]}" for f in faces))
        # cube faces are stored top row first (the cube map convention), as the images are
        texture = self.ctx.texture_cube((size[1], size[0]), 4, b"".join(np.ascontiguousarray(f).tobytes() for f in faces))
        texture.build_mipmaps()
        return Channel("cube", texture, (float(size[1]), float(size[0]), 1.0))

    # --- rendering --------------------------------------------------------------------------------
    def _buffer_texture(self, name: str):
        return self.buffer_targets[name][self.newest[name]].color_attachments[0]

    def _feed(self, p: Pass, time: float, delta: float, fps: float, mouse, stamp) -> None:
        w, h = self.size
        channels = self.bindings[p.name]
        values = {
            "iResolution": (float(w), float(h), 1.0), "iTime": float(time), "iGlobalTime": float(time),
            "iTimeDelta": float(delta), "iFrame": self.frame, "iFrameRate": float(fps),
            "iMouse": tuple(float(v) for v in mouse), "iDate": stamp, "iSampleRate": SAMPLE_RATE,
            "iChannelTime": np.full((4, 1), float(time), dtype="f4"),
            "iChannelResolution": np.array([c.resolution for c in channels], dtype="f4"),
            "u_time": float(time), "u_delta": float(delta), "u_frame": self.frame, "u_resolution": (float(w), float(h)),
            "u_mouse": (float(mouse[0]), float(mouse[1])),
        }
        for name, value in values.items():
            p.set(name, value)
        unit = 0

        def bind(uniform: str, channel: Channel) -> None:
            nonlocal unit
            if uniform not in p.program:
                return
            texture = self._buffer_texture(channel.buffer) if channel.kind == "buffer" else channel.texture
            if texture is not None:
                texture.use(location=unit)
                channel.sampler.use(location=unit)
            p.set(uniform, unit)
            unit += 1

        for k, channel in enumerate(channels):
            bind(f"iChannel{k}", channel)
        textures = self.textures or channels
        for k, channel in enumerate(textures):
            bind(f"u_tex{k}", channel)
            p.set(f"u_tex{k}Resolution", channel.resolution[:2])
        for n in self.glslviewer_buffers:
            bind(f"u_buffer{n}", Channel("buffer", buffer=str(n), sampler=self._sampler("linear", "clamp", "buffer")))
        for name, value in self.uniforms.items():
            p.set(name, value)

    def date_of(self, time: float) -> datetime.datetime:
        """iDate of a frame at ``time``: the start date plus iTime."""
        return self.start_date + datetime.timedelta(seconds=float(time))

    def render(self, time: float = 0.0, frame: int | None = None, mouse=(0.0, 0.0, 0.0, 0.0), fps: float = 60.0,
               date: datetime.datetime | None = None, as_pil: bool = False):
        """One frame: the buffers, then the image. Returns (H, W, 4) uint8, top row first (or a PIL image)."""
        if frame is not None:
            self.frame = frame
        delta = 0.0 if self.last_time is None else time - self.last_time
        now = date or self.date_of(time)
        # Shadertoy's iDate: year, month from 0, day from 1, seconds since midnight
        stamp = (float(now.year), float(now.month - 1), float(now.day),
                 now.hour * 3600.0 + now.minute * 60.0 + now.second + now.microsecond / 1e6)
        # a fullscreen pass wants no depth test, culling, blending, scissor or wireframe, whatever
        # ran before it (moderngl's own flags: GL's enums mean other bits to ctx.disable)
        self.ctx.disable(self.ctx.DEPTH_TEST | self.ctx.CULL_FACE | self.ctx.BLEND)
        self.ctx.scissor = None
        self.ctx.wireframe = False
        if self.keyboard is not None and self.keys:
            self.keyboard.write(self._key_rows(self.frame).tobytes())
        for name, p in self.buffer_passes.items():
            target = 1 - self.newest[name]
            fbo = self.buffer_targets[name][target]
            fbo.use()
            self.ctx.viewport = (0, 0, *self.size)
            self._feed(p, time, delta, fps, mouse, stamp)
            self._draw_in_pieces(p.vao)
            self.newest[name] = target
            if name in self.mipmapped:
                fbo.color_attachments[0].build_mipmaps()
        self.image_target.use()
        self.ctx.viewport = (0, 0, *self.size)
        self.image_target.clear(0.0, 0.0, 0.0, 1.0)
        self._feed(self.image_pass, time, delta, fps, mouse, stamp)
        self._draw_in_pieces(self.image_pass.vao)
        w, h = self.size
        image = np.frombuffer(self.image_target.read(components=4, alignment=1), np.uint8).reshape(h, w, 4)[::-1].copy()
        # sampler objects override a texture's own state: leave none bound for other code
        self.ctx.clear_samplers(0, 16)
        if self.image_pass.shadertoy and not self.keep_alpha:
            image[..., 3] = 255     # Shadertoy's canvas is opaque: alpha is not shown
        self.frame += 1
        self.last_time = time
        if as_pil:
            from PIL import Image

            return Image.fromarray(image)
        return image

    def close(self) -> None:
        """Release every GL object this playground made (``play --watch`` makes a new one per save)."""
        self.ctx.release_made()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _draw_in_pieces(self, vao) -> None:
        """The full-screen triangle, drawn under the scissor in pieces that each take at most about
        CALL_SECONDS, each finished before the next: a heavy shader's frame is then many short GL
        calls, and Ctrl-C is handled between them (a GL call holds Python's lock until it
        returns). One PIECE-pixel square is timed first; a light shader then draws the frame in
        one call. Pieces start at even pixels, so no 2x2 quad straddles two: derivatives, and so
        the picture, are unchanged."""
        import time

        w, h = self.size
        if w * h <= PIECE * PIECE:
            vao.render(vertices=3)
            return
        pieces = []
        start = time.perf_counter()
        self._piece(vao, 0, 0, PIECE, PIECE)
        per_pixel = (time.perf_counter() - start) / (min(PIECE, w) * min(PIECE, h))
        budget = max(PIECE * PIECE, int(CALL_SECONDS / max(per_pixel, 1e-12)))
        rows = budget // w // 2 * 2
        if rows >= h:
            pieces = [(0, 0, w, h)]
        elif rows >= PIECE:
            pieces = [(0, y, w, rows) for y in range(0, h, rows)]
        else:
            cols = max(PIECE, budget // PIECE // 2 * 2)
            pieces = [(x, y, cols, PIECE) for y in range(0, h, PIECE) for x in range(0, w, cols)]
        for x, y, pw, ph in pieces:
            self._piece(vao, x, y, pw, ph)
        self.ctx.scissor = None

    def _piece(self, vao, x: int, y: int, width: int, height: int) -> None:
        w, h = self.size
        self.ctx.scissor = (x, y, min(width, w - x), min(height, h - y))
        vao.render(vertices=3)
        self.ctx.finish()

    def frames(self, count: int, fps: float, start: float = 0.0, **kwargs):
        """Yield ``count`` images at times start + k / fps, frame numbers 0.. (iFrame, u_frame)."""
        for k in range(count):
            yield self.render(time=start + k / fps, frame=k, fps=fps, **kwargs)

    @property
    def files(self) -> list[Path]:
        """Every shader file this playground reads (includes too): what --watch watches."""
        out = []
        for p in self.passes.values():
            out += [f for f in p.files if f not in out]
        return out


def parse_uniform(text: str) -> tuple[str, object]:
    """``NAME=VALUE`` with VALUE one number or 2..4 numbers separated by commas."""
    name, sep, value = text.partition("=")
    if not sep or not re.fullmatch(r"[A-Za-z_]\w*", name.strip()):
        raise GlpipeError(f"--uniform {text!r}: expected NAME=VALUE, e.g. u_speed=2.5 or u_color=1,0.5,0")
    try:
        numbers = [float(v) for v in value.split(",")]
    except ValueError:
        raise GlpipeError(f"--uniform {text!r}: expected 1 to 4 numbers separated by commas") from None
    if not 1 <= len(numbers) <= 4:
        raise GlpipeError(f"--uniform {text!r}: expected 1 to 4 numbers separated by commas")
    return name.strip(), numbers[0] if len(numbers) == 1 else tuple(numbers)


def check_rate(frames, fps) -> None:
    """--frames and --fps as a sequence needs them: a whole count >= 1 and a finite rate > 0."""
    if not isinstance(frames, int) or frames < 1:
        raise GlpipeError(f"--frames {frames}: expected a whole number of frames, at least 1")
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise GlpipeError(f"--fps {fps}: expected a finite number of frames per second above 0")


def gif_delays(count: int, fps: float) -> list[int]:
    """Per-frame GIF delays in centiseconds whose running sum stays on k * 100 / fps (no drift)."""
    ends = [int(math.floor((k + 1) * 100.0 / fps + 0.5)) for k in range(count)]
    return [max(1, e - s) for s, e in zip([0] + ends[:-1], ends)]


def _palette(images: list):
    """One palette for the whole animation: median cut over a sample of its frames, shrunk (the
    palette needs the colours, not every pixel). Measured 20x faster than a palette per frame."""
    from PIL import Image

    sample = [im[:: max(1, im.shape[0] // 120), :: max(1, im.shape[1] // 120), :3]
              for im in images[:: max(1, len(images) // 16)]]
    width = max(s.shape[1] for s in sample)
    sample = [np.pad(s, ((0, 0), (0, width - s.shape[1]), (0, 0)), mode="edge") for s in sample]
    # 255 colours: index 255 stays free to mark pixels that did not change (transparent)
    return Image.fromarray(np.concatenate(sample, axis=0)).quantize(255, method=Image.Quantize.MEDIANCUT,
                                                                     dither=Image.Dither.NONE)


# video containers and the codec each is written with (the optional extra glpipe[video]: imageio-ffmpeg)
VIDEO_CODECS = {".mp4": "libx264", ".webm": "libvpx-vp9"}


def video_encoder(path):
    """The imageio_ffmpeg module, or a GlpipeError naming ``path`` and the extra to install."""
    try:
        import imageio_ffmpeg
    except ImportError:
        raise GlpipeError(f"{path}: video needs imageio-ffmpeg: pip install 'glpipe[video]'") from None
    return imageio_ffmpeg


def write_video(path, images: list, fps: float, tick) -> None:
    """An H.264 .mp4 or VP9 .webm of (H, W, 4) uint8 frames (alpha dropped), written atomically.
    Frames of an odd width or height get their last column or row repeated: the players' 4:2:0
    colour needs even sizes."""
    import tempfile

    from .outputs import write_bytes

    imageio_ffmpeg = video_encoder(path)
    height, width = images[0].shape[:2]
    even = (width + width % 2, height + height % 2)
    with tempfile.TemporaryDirectory(prefix="glpipe-video-") as folder:
        staged = Path(folder) / f"video{path.suffix.lower()}"
        writer = imageio_ffmpeg.write_frames(str(staged), even, fps=fps, codec=VIDEO_CODECS[path.suffix.lower()],
                                             pix_fmt_in="rgb24", pix_fmt_out="yuv420p", macro_block_size=1,
                                             quality=8, ffmpeg_log_level="error")
        writer.send(None)
        for image in images:
            rgb = np.pad(image[..., :3], ((0, even[1] - height), (0, even[0] - width), (0, 0)), mode="edge")
            writer.send(np.ascontiguousarray(rgb))
            tick()
        writer.close()
        write_bytes(path, staged.read_bytes())


def write_animation(path, images: list, fps: float, progress=None) -> None:
    """Animated GIF, APNG or video (.mp4, .webm: :func:`write_video`), by the suffix, of
    (H, W, 4) uint8 frames, written atomically.

    Every frame is written, identical or not (Pillow would merge repeats), with delays that add
    up to the requested timing. A GIF's frames share one global palette (no local tables: smaller
    files). ``progress()`` is called once per frame encoded.
    """
    from PIL import Image

    from .frame import atomic_write

    path = Path(path)
    tick = progress or (lambda: None)
    if path.suffix.lower() in VIDEO_CODECS:
        write_video(path, images, fps, tick)
        return
    if path.suffix.lower() != ".gif":
        frames = []
        for im in images:
            frames.append(Image.fromarray(im, "RGBA"))
            tick()
        # alternating disposal keeps Pillow from merging identical frames; each frame covers the
        # whole canvas with blend=source, so the disposal never shows
        disposal = [k % 2 for k in range(len(frames))]
        atomic_write(path, lambda handle: frames[0].save(handle, format="PNG", save_all=True, append_images=frames[1:],
                                                          duration=1000.0 / fps, loop=0, disposal=disposal,
                                                          blend=0, default_image=False))
        return
    from PIL import GifImagePlugin

    palette = _palette(images)
    delays = gif_delays(len(images), fps)
    chunks: list[bytes] = []
    colors = palette.getpalette()[: 3 * 255]
    colors += [0] * (768 - len(colors))
    previous = None
    for k, im in enumerate(images):
        index = np.asarray(Image.fromarray(np.ascontiguousarray(im[..., :3])).quantize(palette=palette,
                                                                                       dither=Image.Dither.NONE))
        offset, part = (0, 0), index
        if previous is not None:
            # only the changed rectangle is written, its unchanged pixels transparent: the frame
            # is still there (with its own delay) but costs a few bytes when nothing moved
            changed = index != previous
            rows, cols = np.flatnonzero(changed.any(axis=1)), np.flatnonzero(changed.any(axis=0))
            if len(rows):
                y0, y1, x0, x1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
                part = np.where(changed[y0:y1, x0:x1], index[y0:y1, x0:x1], 255).astype(np.uint8)
                offset = (int(x0), int(y0))
            else:
                part = np.full((1, 1), 255, np.uint8)
        previous = index
        frame = Image.fromarray(np.ascontiguousarray(part), "P")
        frame.putpalette(colors)
        if k == 0:
            header, _ = GifImagePlugin.getheader(frame, info={"loop": 0})
            chunks += header
        chunks += GifImagePlugin.getdata(frame, offset, duration=delays[k] * 10, disposal=1, transparency=255)
        tick()
    chunks.append(b";")
    atomic_write(path, lambda handle: handle.write(b"".join(chunks)))
