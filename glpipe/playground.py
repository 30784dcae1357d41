"""The shader playground: a fragment shader over the whole image, Shadertoy- and glslViewer-style.

Two forms of shader are accepted:

- Shadertoy's ``void mainImage(out vec4 fragColor, in vec2 fragCoord)``: glpipe adds the
  ``#version``, the Shadertoy uniforms and a ``main`` that calls it;
- a plain fragment shader with its own ``main`` (and, if it likes, its own ``#version``), which
  declares the uniforms it uses.

Uniforms are fed when declared: Shadertoy's iResolution, iTime, iTimeDelta, iFrame,
iFrameRate, iMouse, iDate, iChannel0..3 and iChannelResolution; glslViewer's u_time, u_delta,
u_frame, u_resolution, u_mouse and u_tex0..3; and any other through ``uniforms[name]``.
``fragCoord`` is gl_FragCoord: origin at the bottom-left pixel, centres at +0.5. Images come back
top row first, like every glpipe image.

Buffers A to D (Shadertoy's multi-pass) render to float textures before the image pass, in
that order; a channel bound to a buffer reads its newest image, so a buffer reading itself gets
its previous frame (feedback).
"""
from __future__ import annotations

import datetime
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import GlpipeError

VERTEX = """#version 330 core
// one triangle covering the viewport
void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    gl_Position = vec4(p, 0.0, 1.0);
}
"""
SHADERTOY_PRELUDE = """uniform vec3 iResolution;
uniform float iTime;
uniform float iTimeDelta;
uniform int iFrame;
uniform float iFrameRate;
uniform vec4 iMouse;
uniform vec4 iDate;
uniform vec3 iChannelResolution[4];
uniform {c0} iChannel0;
uniform {c1} iChannel1;
uniform {c2} iChannel2;
uniform {c3} iChannel3;
out vec4 glpipe_frag_color;
"""
SHADERTOY_EPILOGUE = """void main() {
    vec4 color = vec4(0.0, 0.0, 0.0, 1.0);
    mainImage(color, gl_FragCoord.xy);
    glpipe_frag_color = color;
}
"""
BUFFERS = ("A", "B", "C", "D")
_MAIN_IMAGE = re.compile(r"\bvoid\s+mainImage\s*\(")
_MAIN = re.compile(r"\bvoid\s+main\s*\(\s*(void)?\s*\)")


def is_shadertoy(source: str) -> bool:
    """A shader with ``mainImage`` and no ``main`` of its own gets the Shadertoy wrapper."""
    code = re.sub(r"//[^\n]*|/\*.*?\*/", "", source, flags=re.S)
    return bool(_MAIN_IMAGE.search(code)) and not _MAIN.search(code)


@dataclass
class Channel:
    """What an iChannel is bound to: an image, a cube map, or a buffer's newest frame."""

    kind: str           # "2d", "cube" or "buffer"
    texture: object = None
    resolution: tuple = (0.0, 0.0, 0.0)
    buffer: str | None = None


class Pass:
    """One fragment program drawn over the viewport (a buffer or the image)."""

    def __init__(self, ctx, path: Path, channel_kinds: list[str]):
        from .gpu.program import compile_program, preprocess, ShaderSource

        self.path = Path(path)
        try:
            text = self.path.read_text(encoding="utf-8")
        except OSError as exc:
            raise GlpipeError(f"{path}: cannot read shader: {exc.strerror or exc}") from None
        if is_shadertoy(text):
            samplers = {f"c{k}": "samplerCube" if kind == "cube" else "sampler2D" for k, kind in enumerate(channel_kinds)}
            fragment = preprocess(self.path, prelude=SHADERTOY_PRELUDE.format(**samplers), epilogue=SHADERTOY_EPILOGUE,
                                  default_version="#version 330 core")
        else:
            fragment = preprocess(self.path, default_version="#version 330 core")
        vertex = ShaderSource(VERTEX, (Path("<glpipe fullscreen triangle>"),))
        self.program = compile_program(ctx, {"vertex_shader": vertex, "fragment_shader": fragment})
        self.vao = ctx.vertex_array(self.program, [])
        self.files = [p for p in fragment.files if not str(p).startswith("<")]

    def set(self, name: str, value) -> bool:
        """Set a uniform if the program declares (and uses) it; returns whether it did."""
        if name not in self.program:
            return False
        uniform = self.program[name]
        if isinstance(value, np.ndarray) and value.ndim == 2:
            # the compiler may keep only the leading elements of an array that are used
            uniform.write(np.ascontiguousarray(value[: uniform.array_length], dtype="f4").tobytes())
        elif uniform.fmt.endswith("i") and not isinstance(value, (tuple, list)):
            uniform.value = int(value)
        else:
            uniform.value = value
        return True


class Playground:
    """Render a fragment shader headless.

    >>> pg = Playground("wave.frag", size=(256, 256))
    >>> pg.uniforms["u_speed"] = 2.0
    >>> image = pg.render(time=1.5)          # (H, W, 4) uint8, top row first

    channels : up to four of: an image path, a cube-map folder (px/nx/py/ny/pz/nz images),
               a (H, W, 3|4) uint8 array, or "A".."D" for a buffer; None leaves a channel empty
    buffers  : {"A": "buffer_a.frag", ...}, rendered in order A..D before the image
    """

    def __init__(self, shader, size=(512, 512), channels=None, buffers=None, gl: str | None = None):
        from .gpu.context import gl_context

        self.context = gl_context(gl)
        self.ctx = self.context.ctx
        self.size = tuple(int(v) for v in size)
        if max(self.size) > self.context.max_size or min(self.size) <= 0:
            raise GlpipeError(f"size {self.size[0]}x{self.size[1]}: expected 1..{self.context.max_size} pixels per side")
        self.shader = Path(shader)
        self.uniforms: dict = {}
        self.channels = [self._channel(c) for c in (list(channels or []) + [None] * 4)[:4]]
        buffers = {k.upper(): v for k, v in (buffers or {}).items()}
        unknown = set(buffers) - set(BUFFERS)
        if unknown:
            raise GlpipeError(f"buffers: expected names among A, B, C, D, got {', '.join(sorted(unknown))}")
        for channel in self.channels:
            if channel.kind == "buffer" and channel.buffer not in buffers:
                raise GlpipeError(f"a channel reads buffer {channel.buffer}, but no --buffer-{channel.buffer.lower()} is given")
        kinds = [c.kind for c in self.channels]
        self.buffer_passes = {name: Pass(self.ctx, buffers[name], kinds) for name in BUFFERS if name in buffers}
        self.image_pass = Pass(self.ctx, self.shader, kinds)
        # two float textures per buffer: the newest image, and the one being drawn
        self.buffer_targets = {name: [self._float_target(), self._float_target()] for name in self.buffer_passes}
        self.newest = {name: 0 for name in self.buffer_passes}
        self.image_target = self.ctx.framebuffer([self.ctx.texture(self.size, 4)])
        self.frame = 0
        self.last_time = None

    # --- set-up ----------------------------------------------------------------------------------
    def _float_target(self):
        texture = self.ctx.texture(self.size, 4, dtype="f4")
        fbo = self.ctx.framebuffer([texture])
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        return fbo

    def _channel(self, spec) -> Channel:
        if spec is None:
            return Channel("2d")
        if isinstance(spec, str) and spec.upper().replace("BUFFER-", "").replace("BUFFER_", "") in BUFFERS and not Path(spec).exists():
            return Channel("buffer", buffer=spec.upper()[-1], resolution=(*map(float, self.size), 1.0))
        if isinstance(spec, np.ndarray):
            return self._image_channel(spec)
        path = Path(spec)
        if path.is_dir():
            return self._cube_channel(path)
        from .compare import load_image

        return self._image_channel(load_image(path))

    def _image_channel(self, rgba: np.ndarray) -> Channel:
        rgba = np.asarray(rgba, dtype=np.uint8)
        if rgba.shape[-1] == 3:
            rgba = np.concatenate([rgba, np.full(rgba.shape[:2] + (1,), 255, np.uint8)], axis=2)
        h, w = rgba.shape[:2]
        # texture row 0 is t = 0, the bottom of the picture
        texture = self.ctx.texture((w, h), 4, np.ascontiguousarray(rgba[::-1]).tobytes())
        texture.build_mipmaps()
        texture.filter = (0x2703, 0x2601)  # LINEAR_MIPMAP_LINEAR, LINEAR
        return Channel("2d", texture, (float(w), float(h), 1.0))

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
        texture.filter = (0x2601, 0x2601)
        return Channel("cube", texture, (float(size[1]), float(size[0]), 1.0))

    # --- rendering --------------------------------------------------------------------------------
    def _feed(self, p: Pass, time: float, delta: float, fps: float, mouse, date) -> None:
        w, h = self.size
        values = {
            "iResolution": (float(w), float(h), 1.0), "iTime": float(time), "iTimeDelta": float(delta),
            "iFrame": self.frame, "iFrameRate": float(fps), "iMouse": tuple(float(v) for v in mouse),
            "iDate": date, "iChannelResolution": np.array([c.resolution for c in self.channels], dtype="f4"),
            "u_time": float(time), "u_delta": float(delta), "u_frame": self.frame, "u_resolution": (float(w), float(h)),
            "u_mouse": (float(mouse[0]), float(mouse[1])),
        }
        for name, value in values.items():
            p.set(name, value)
        for k, channel in enumerate(self.channels):
            texture = channel.texture
            if channel.kind == "buffer":
                texture = self.buffer_targets[channel.buffer][self.newest[channel.buffer]].color_attachments[0]
            if texture is not None:
                texture.use(location=k)
            p.set(f"iChannel{k}", k)
            p.set(f"u_tex{k}", k)
        for name, value in self.uniforms.items():
            p.set(name, value)

    def render(self, time: float = 0.0, frame: int | None = None, mouse=(0.0, 0.0, 0.0, 0.0), fps: float = 60.0,
               date: datetime.datetime | None = None, as_pil: bool = False):
        """One frame: the buffers, then the image. Returns (H, W, 4) uint8, top row first (or a PIL image)."""
        if frame is not None:
            self.frame = frame
        delta = 0.0 if self.last_time is None else time - self.last_time
        now = date or datetime.datetime.now()
        stamp = (float(now.year), float(now.month - 1), float(now.day),
                 now.hour * 3600.0 + now.minute * 60.0 + now.second + now.microsecond / 1e6)
        self.ctx.disable(0x0B71 | 0x0B44)  # DEPTH_TEST | CULL_FACE: a fullscreen pass wants neither
        self.ctx.clear_samplers(0, 4)      # channels use their textures' own filtering
        for name, p in self.buffer_passes.items():
            target = 1 - self.newest[name]
            fbo = self.buffer_targets[name][target]
            fbo.use()
            self.ctx.viewport = (0, 0, *self.size)
            self._feed(p, time, delta, fps, mouse, stamp)
            p.vao.render(vertices=3)
            self.newest[name] = target
        self.image_target.use()
        self.ctx.viewport = (0, 0, *self.size)
        self.image_target.clear(0.0, 0.0, 0.0, 1.0)
        self._feed(self.image_pass, time, delta, fps, mouse, stamp)
        self.image_pass.vao.render(vertices=3)
        w, h = self.size
        image = np.frombuffer(self.image_target.read(components=4, alignment=1), np.uint8).reshape(h, w, 4)[::-1].copy()
        self.frame += 1
        self.last_time = time
        if as_pil:
            from PIL import Image

            return Image.fromarray(image)
        return image

    def frames(self, count: int, fps: float, start: float = 0.0, **kwargs):
        """Yield ``count`` images at times start + k / fps, frame numbers 0.. (iFrame, u_frame)."""
        for k in range(count):
            yield self.render(time=start + k / fps, frame=k, fps=fps, **kwargs)

    @property
    def files(self) -> list[Path]:
        """Every shader file this playground reads (includes too): what --watch watches."""
        out = []
        for p in (*self.buffer_passes.values(), self.image_pass):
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


def write_animation(path, images: list, fps: float) -> None:
    """Animated GIF or APNG (by the suffix) of (H, W, 4) uint8 frames, written atomically."""
    from PIL import Image

    from .frame import atomic_write

    path = Path(path)
    frames = [Image.fromarray(im).convert("RGB" if path.suffix.lower() == ".gif" else "RGBA") for im in images]
    duration = int(round(1000.0 / fps))
    kind = "GIF" if path.suffix.lower() == ".gif" else "PNG"
    atomic_write(path, lambda handle: frames[0].save(handle, format=kind, save_all=True, append_images=frames[1:],
                                                      duration=duration, loop=0))
