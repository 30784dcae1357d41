"""The GPU executor: a plan's passes issued through moderngl, every draw setting all its state.

``GpuRenderer.render(scene)`` executes ``glpipe.plan.plan(scene)``. For each draw item it applies
the item's fixed-function state (a tracker skips the GL calls whose value is already set during
one render), binds its program, its textures each with a sampler object of the item's sampler
state, writes the uniforms whose bytes changed, and draws. GL objects live in one bounded cache
(resources.py) keyed by what they were made from; ``close()`` releases them all.
"""
from __future__ import annotations

import threading
import weakref

import numpy as np

from ..constants import glsl_defines
from ..errors import ContextError
from ..frame import Frame
from ..plan import FRAME, IDS, Draw, Pass, PassInput, Plan, RenderedCube, SamplerState, plan
from ..textures import Texture
from . import gl
from .context import GLContext, gl_context
from .program import build_program, shader_dir
from .resources import ResourceCache

ATTRIBUTE_FORMATS = {"a_position": "3f", "a_normal": "3f", "a_centroid": "3f", "a_uv": "2f", "a_tangent": "4f",
                     "a_color": "4f", "a_pixel": "2f"}
PROGRAM_BYTES = 64 << 10  # what a program is counted as in the cache's byte bound (a guess: drivers do not say)


class GpuRenderer:
    """Executes plans on one GL context. Use as a context manager, or call ``close()``."""

    def __init__(self, context: GLContext, max_entries: int = 512, max_bytes: int = 256 << 20):
        self.context = context
        self.ctx = context.ctx
        self.resources = ResourceCache(max_entries, max_bytes)
        self._uniform_bytes: "weakref.WeakKeyDictionary[Draw, dict]" = weakref.WeakKeyDictionary()
        self._state = {}
        self._set_wraps = context.function("glSamplerParameteri", None, ("uint", "int", "int"))
        enable = context.function("glEnable", None, ("uint",))
        if enable:
            enable(gl.TEXTURE_CUBE_MAP_SEAMLESS)  # filtering across cube faces, as the reference does

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        """Release every GL object this renderer made."""
        self.resources.clear()
        self._uniform_bytes = weakref.WeakKeyDictionary()

    # --- executing a plan ----------------------------------------------------------------------
    def render(self, scene, ids: bool = False) -> Frame:
        """Draw ``scene`` and read colour and depth back (top row first); ``ids``: the object ids too."""
        return self.execute(plan(scene, ids))

    def execute(self, the_plan: Plan) -> Frame:
        """Run every pass of ``the_plan``; the Frame holds its FRAME target.

        Called from a thread other than its context's, it runs on that thread's own renderer
        (a GL context is current in one thread only)."""
        if threading.get_ident() != self.context.thread:
            return get_renderer(self.context.kind).execute(the_plan)
        self._state = {}  # nothing is assumed about the context's state at the start
        self._units = 0   # texture units bound so far (their samplers are unbound at the end)
        rendered = {}     # offscreen target name -> its colour, GL rows
        offscreen = {}    # offscreen target name -> its Frame (what the compare's spec mode judges)
        try:
            passes = the_plan.passes
            for k, p in enumerate(passes):
                fbo = self._run_pass(p, rendered)
                last_of_target = k + 1 == len(passes) or passes[k + 1].target != p.target
                if last_of_target and p.target not in (FRAME, IDS):
                    rendered[p.target] = fbo.read(components=4, alignment=1)
                    offscreen[p.target] = self._read_frame(fbo, p.size, rendered[p.target])
                elif last_of_target and p.target == IDS:
                    rendered[IDS] = np.frombuffer(fbo.read(components=1, alignment=1, dtype="f4"), np.float32)
            width, height = the_plan.size
            frame = self._read_frame(self.target(tuple(the_plan.size)), the_plan.size)
        finally:
            # sampler objects override a texture's own state: leave none bound for other code
            if self._units:
                self.ctx.clear_samplers(0, self._units)
            if self._state.get("scissor") is not None:
                self.ctx.scissor = None  # nor a scissor (the playground and users draw after us)
            self.resources.trim()
        ids = rendered.get(IDS)
        if ids is not None:
            ids = ids.reshape(height, width)[::-1].astype(np.uint32)
        return Frame(frame.color, frame.depth, "gpu", ids, the_plan.projection, offscreen or None)

    @staticmethod
    def _read_frame(fbo, size, color=None) -> Frame:
        """A target's colour (already read, or read now) and depth as a Frame."""
        width, height = size
        color = fbo.read(components=4, alignment=1) if color is None else color
        depth = fbo.read(components=1, attachment=-1, alignment=1, dtype="f4")
        # GL's rows start at the bottom; a Frame's row 0 is the top of the picture
        return Frame(np.frombuffer(color, np.uint8).reshape(height, width, 4)[::-1],
                     np.frombuffer(depth, np.float32).reshape(height, width)[::-1], "gpu")

    def _run_pass(self, p: Pass, rendered: dict):
        fbo = self.target(tuple(p.size), p.format)
        self._use(fbo, p.size)
        if p.clear_color is not None or p.clear_depth is not None:
            if self._state.get("scissor", _UNSET) is not None:
                self.ctx.scissor = None  # a clear is scissored too
            self._state.pop("fixed", None)
            self._state["scissor"] = None
            fbo.color_mask = (True, True, True, True)
            fbo.depth_mask = True
            for name in ("color_mask", "depth_write"):
                self._forget(name)
            fbo.clear(*(p.clear_color or (0.0, 0.0, 0.0, 0.0)), depth=1.0 if p.clear_depth is None else p.clear_depth)
        inputs = {}
        if p.peel is not None:
            self._depth_peel(p, fbo, inputs, rendered)
            return fbo
        for draw in p.draws:
            if draw.prepass is not None:
                self._winding(draw.prepass, p.size, inputs, rendered)
                self._use(fbo, p.size)
            self.draw(draw, fbo, inputs, rendered)
        return fbo

    def _forget(self, name: str) -> None:
        """A piece of state was set outside ``_apply``: set it again at the next draw."""
        self._state.pop(name, None)
        self._state.pop("fixed", None)

    def _use(self, fbo, size) -> None:
        if self._state.get("target") is fbo:
            return  # the next pass draws where the last one did: nothing to bind
        fbo.use()
        self.ctx.viewport = (0, 0, *size)
        self._state["target"] = fbo
        # moderngl keeps the write masks per framebuffer and applies them on use()
        for name in ("color_mask", "depth_write", "fixed"):
            self._state.pop(name, None)

    def draw(self, draw: Draw, fbo, inputs: dict, rendered: dict) -> None:
        """One draw item: its state, program, textures and samplers, changed uniforms, the call."""
        self._apply(draw.state, fbo)
        program, written = self.program(draw.program)
        data = self._uniform_bytes.get(draw)
        if data is None:
            data = self._uniform_bytes[draw] = _uniform_bytes(program, draw.uniforms)
        for name, value in data.items():
            if written.get(name) != value:
                program[name].write(value)
                written[name] = value
        for binding in draw.textures:
            self.texture(binding.source, binding.kind, inputs, rendered).use(location=binding.unit)
            self.sampler(binding.sampler).use(location=binding.unit)
            self._units = max(self._units, binding.unit + 1)
        geometry = draw.geometry
        vao = self.vertex_array(geometry, draw.program)
        vao.render(gl.MODES[geometry.mode], vertices=-1 if geometry.indices is not None else geometry.count)

    def _apply(self, state, fbo) -> None:
        """Set every piece of fixed-function state the item names (skipping values already set)."""
        import moderngl

        if self._state.get("fixed") is state:
            return
        blend, cull, depth = state.blend, state.cull, state.depth
        wanted = {
            "enable": (moderngl.DEPTH_TEST if depth.test else 0) | (moderngl.CULL_FACE if cull.enabled else 0)
            | (moderngl.BLEND if blend.enabled else 0),
            "depth_func": gl.DEPTH_FUNCS[depth.func], "depth_write": depth.write,
            "cull_face": cull.face, "front_face": cull.front_face,
            "blend_func": (gl.BLEND_FACTORS[blend.src_rgb], gl.BLEND_FACTORS[blend.dst_rgb],
                           gl.BLEND_FACTORS[blend.src_alpha], gl.BLEND_FACTORS[blend.dst_alpha]),
            "blend_equation": gl.BLEND_EQUATIONS[blend.equation],
            "scissor": state.scissor, "color_mask": state.color_mask, "polygon_offset": state.polygon_offset,
        }
        ctx = self.ctx
        for name, value in wanted.items():
            if self._state.get(name, _UNSET) == value:
                continue
            if name == "enable":
                ctx.enable_only(value)
            elif name == "depth_write":
                fbo.depth_mask = value
            elif name == "color_mask":
                attachments = len(fbo.color_attachments)
                fbo.color_mask = value if attachments == 1 else (value,) * attachments
                # moderngl applies a framebuffer's colour mask when it is used (its depth mask at
                # once): used again, with its own viewport and scissor, as they were set
                fbo.use()
            else:
                setattr(ctx, name, value)
            self._state[name] = value
        self._state["fixed"] = state

    def _winding(self, count: Draw, size, inputs: dict, rendered: dict) -> None:
        """A self-intersecting polygon's winding numbers, counted by its fan into a float texture."""
        texture, target = self.resources.get(("winding", tuple(size)), lambda: self._float_target(size))
        self._use(target, size)
        self.ctx.scissor = None
        self._forget("scissor")
        target.clear(0.0, 0.0, 0.0, 0.0)
        self.draw(count, target, inputs, rendered)
        inputs["winding"] = texture

    def _float_target(self, size):
        texture = self.ctx.texture(tuple(size), 1, dtype="f4")
        return (texture, self.ctx.framebuffer([texture])), [texture], size[0] * size[1] * 4, ()

    def _depth_peel(self, p: Pass, fbo, inputs: dict, rendered: dict) -> None:
        """Transparency as an A-buffer: each pass keeps, per pixel, the nearest fragment behind
        the layer before it and in front of the opaque surface; then the layers are blended over
        the image farthest first. At most ``p.peel.layers`` layers; stops at an empty one."""
        size = tuple(p.size)
        width, height = size
        opaque = fbo.read(components=1, attachment=-1, alignment=1, dtype="f4")
        peel = self.resources.get(("peel", size, p.peel.layers), lambda: self._peel_textures(size, p.peel.layers))
        peel["opaque"].write(opaque)
        inputs["opaque_depth"] = peel["opaque"]
        layers = []
        for k in range(p.peel.layers):
            target = peel["targets"][k]
            target.depth_mask = True
            self.ctx.scissor = None
            self._forget("scissor")
            target.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
            # then the layer's depth output alone, to beyond every z: "nothing here" for the next pass
            peel["clear_depth"][k % 2].clear(2.0, 2.0, 2.0, 2.0)
            self._use(target, size)
            inputs["peeled_depth"] = peel["none"] if k == 0 else peel["depths"][(k - 1) % 2]
            with peel["query"]:
                for draw in p.draws:
                    self.draw(draw, target, inputs, rendered)
            if peel["query"].samples == 0:
                break
            layers.append(peel["layers"][k])
        self._use(fbo, size)
        for layer in reversed(layers):
            inputs["layer"] = layer
            self.draw(p.peel.composite, fbo, inputs, rendered)

    def _peel_textures(self, size, count: int):
        ctx = self.ctx

        def float_texture():
            return ctx.texture(size, 1, dtype="f4")

        depths = [float_texture(), float_texture()]
        none = float_texture()
        none.write(np.full(size[0] * size[1], -1.0, dtype=np.float32).tobytes())
        layers = [ctx.texture(size, 4) for _ in range(count)]
        depth_buffer = ctx.depth_renderbuffer(size)
        clear_depth = [ctx.framebuffer([d]) for d in depths]
        targets = [ctx.framebuffer([layers[k], depths[k % 2]], depth_buffer) for k in range(count)]
        value = {"opaque": float_texture(), "none": none, "depths": depths, "layers": layers,
                 "clear_depth": clear_depth, "targets": targets, "query": ctx.query(samples=True)}
        objects = targets + clear_depth + layers + depths + [none, value["opaque"], depth_buffer]
        return value, objects, size[0] * size[1] * (4 * 4 + 4 * count + 4), ()

    # --- GL objects, made once per description -------------------------------------------------
    def program(self, description):
        """(moderngl Program, name -> last written bytes) of a plan Program."""
        def make():
            folder = shader_dir()
            defines = {**glsl_defines(), **dict(description.defines)}
            program = build_program(self.ctx, folder / description.vertex, folder / description.fragment, defines)
            return (program, {}), [program], PROGRAM_BYTES, ()

        return self.resources.get(("program", description), make)

    def vertex_array(self, geometry, description):
        """The VAO binding a geometry's arrays to one program (uploaded once per geometry key: a
        mesh's arrays once, whatever plans draw them; dropped when the mesh is)."""
        owner, *rest = geometry.key if geometry.key is not None else (geometry,)
        key = ("vao", id(owner), *rest, description)

        def make():
            program, _ = self.program(description)
            ctx = self.ctx
            buffers = {name: ctx.buffer(np.ascontiguousarray(a, dtype="f4").tobytes())
                       for name, a in geometry.attributes.items() if name in program}
            content = [(buf, ATTRIBUTE_FORMATS[name], name) for name, buf in buffers.items()]
            index = None
            if geometry.indices is not None:
                index = ctx.buffer(np.ascontiguousarray(geometry.indices, dtype="u4").tobytes())
            vao = ctx.vertex_array(program, content, index_buffer=index, index_element_size=4)
            objects = [vao, *buffers.values()] + ([index] if index is not None else [])
            nbytes = sum(b.size for b in buffers.values()) + (index.size if index is not None else 0)
            return vao, objects, nbytes, [("program", description)]

        return self.resources.get(key, make, owner)

    def texture(self, source, kind: str, inputs: dict, rendered: dict):
        """The GL texture of a binding's source."""
        if isinstance(source, PassInput):
            return inputs[source.name]
        if isinstance(source, RenderedCube):
            return self._rendered_cube(source, rendered)
        return self.resources.get(("texture", kind, source), lambda: self._make_texture(source, kind))

    def _make_texture(self, source, kind: str):
        ctx = self.ctx
        limit_name = {"2d": "GL_MAX_TEXTURE_SIZE", "3d": "GL_MAX_3D_TEXTURE_SIZE", "cube": "GL_MAX_CUBE_MAP_TEXTURE_SIZE"}[kind]
        limit = int(ctx.info.get(limit_name) or 0)
        sides = source.size if kind == "2d" else (source.data.shape[:3] if kind == "3d" else (source.size,))
        if limit and max(sides) > limit:
            # past the limit a texture is incomplete and samples black: refuse it instead
            raise ContextError(f"{getattr(source, 'name', '') or 'a texture'}: {kind} texture of "
                               f"{'x'.join(str(v) for v in sides)} texels exceeds this OpenGL's {limit_name} of {limit}")
        if kind == "2d":
            assert isinstance(source, Texture)
            tex = ctx.texture(source.size, 4, source.levels[0].tobytes())
            if len(source.levels) > 1:
                tex.build_mipmaps(0, len(source.levels) - 1)  # allocates the levels; replaced below
                for k, level in enumerate(source.levels[1:], 1):
                    tex.write(level.tobytes(), level=k)
            return tex, [tex], sum(level.nbytes for level in source.levels), ()
        if kind == "3d":
            d, h, w = source.data.shape[:3]
            tex = ctx.texture3d((w, h, d), 4, source.data.tobytes())
            return tex, [tex], source.data.nbytes, ()
        size = source.size
        tex = ctx.texture_cube((size, size), 4, b"".join(np.ascontiguousarray(f).tobytes() for f in source.faces))
        return tex, [tex], 6 * size * size * 4, ()

    def _rendered_cube(self, source: RenderedCube, rendered: dict):
        """A cube map whose faces are targets rendered earlier in this plan (written every render)."""
        faces = [rendered[name] for name in source.targets]
        size = int(round((len(faces[0]) // 4) ** 0.5))

        def make():
            tex = self.ctx.texture_cube((size, size), 4)
            return tex, [tex], 6 * size * size * 4, ()

        tex = self.resources.get(("rendered cube", source.targets, size), make)
        for face, data in enumerate(faces):
            tex.write(face, data)
        return tex

    def sampler(self, state: SamplerState):
        """A sampler object with the whole of ``state``."""
        def make():
            sampler = self.ctx.sampler(filter=(gl.FILTERS[state.min_filter], gl.FILTERS[state.mag_filter]),
                                       anisotropy=state.max_anisotropy)
            handle = getattr(sampler, "glo", None) or sampler._glo
            for axis, wrap in ((gl.TEXTURE_WRAP_S, state.wrap_s), (gl.TEXTURE_WRAP_T, state.wrap_t),
                               (gl.TEXTURE_WRAP_R, state.wrap_r)):
                self._set_wraps(handle, axis, gl.WRAPS[wrap])
            return sampler, [sampler], 0, ()

        return self.resources.get(("sampler", state), make)

    def target(self, size: tuple[int, int], format: str = "rgba8"):
        """A colour (RGBA8, or one float for "r32f") + depth (24-bit) framebuffer of ``size``."""
        def make():
            limit = self.context.max_size
            if max(size) > limit:
                raise ContextError(
                    f"size {size[0]}x{size[1]} exceeds this OpenGL's limit of {limit} pixels per side "
                    f"(GL_MAX_RENDERBUFFER_SIZE / GL_MAX_VIEWPORT_DIMS)")
            if format == "r32f":
                color = self.ctx.renderbuffer(size, 1, dtype="f4")
            else:
                color = self.ctx.renderbuffer(size, 4)
            depth = self.ctx.depth_renderbuffer(size)
            fbo = self.ctx.framebuffer([color], depth)
            return fbo, [fbo, color, depth], size[0] * size[1] * 8, ()

        return self.resources.get(("target", tuple(size)) if format == "rgba8" else ("target", tuple(size), format), make)


_UNSET = object()


def _uniform_bytes(program, values: dict) -> dict:
    """name -> bytes for the uniforms ``program`` declares. Square matrices go column-major (GLSL's
    layout); arrays are cut to the declared length (the compiler may shorten them)."""
    out = {}
    for name, value in values.items():
        if name not in program:  # the compiler drops uniforms a variant does not use
            continue
        uniform = program[name]
        array = np.asarray(value)
        array = array.astype("i4" if array.dtype.kind in "iub" else "f4")
        if array.ndim == 2 and array.shape[0] == array.shape[1] and uniform.dimension == array.size:
            array = array.T
        elif array.ndim == 2 and uniform.array_length < len(array):
            array = array[: uniform.array_length]
        out[name] = np.ascontiguousarray(array).tobytes()
    return out


def get_renderer(kind: str | None = None) -> GpuRenderer:
    """This thread's renderer on its context of ``kind`` (see ``gl_context``): made once, kept
    with the context."""
    context = gl_context(kind)
    if context.renderer is None:
        context.renderer = GpuRenderer(context)
    return context.renderer
