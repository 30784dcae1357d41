"""Draw a scene with OpenGL: programs, meshes and framebuffers made once and reused.

A scene's draw list (program, vertex array and uniform bytes per object) is prepared once and
cached by the scene's value, so a steady-state frame is: clear, changed uniforms, draws, read-back.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import camera
from ..errors import ContextError
from ..frame import Frame
from ..lighting import light_arrays, material_terms
from .context import GLContext, gl_context
from .program import build_program, shader_dir

SHADING_DEFINES = {"flat": "SHADING_FLAT", "gouraud": "SHADING_GOURAUD", "phong": "SHADING_PHONG"}
PREPARED_SCENES = 16


@dataclass(frozen=True)
class ProgramKey:
    """What a mesh program is specialised on (each value becomes a #define)."""

    shading: str
    light_count: int
    point_mask: int
    attenuation: int
    blinn: bool

    def defines(self) -> dict:
        return {SHADING_DEFINES[self.shading]: 1, "LIGHT_COUNT": self.light_count,
                "POINT_LIGHT_MASK": self.point_mask, "ATTENUATION": self.attenuation,
                "BLINN": "true" if self.blinn else "false"}


@dataclass
class Draw:
    program: object
    vao: object
    uniforms: dict  # name -> bytes, already trimmed to what the program declares


class GpuRenderer:
    """Renders :class:`glpipe.Scene` objects on one GL context."""

    def __init__(self, context: GLContext):
        self.context = context
        self.ctx = context.ctx
        self._programs: dict[ProgramKey, object] = {}
        self._buffers: dict[tuple, tuple] = {}
        self._vaos: dict[tuple, tuple] = {}
        self._targets: dict[tuple[int, int], object] = {}
        self._prepared: dict = {}
        self._written: dict[int, dict] = {}  # program id -> uniform name -> last bytes

    # --- cached GL objects ---------------------------------------------------------------------
    def program(self, key: ProgramKey):
        if key not in self._programs:
            folder = shader_dir()
            self._programs[key] = build_program(self.ctx, folder / "mesh.vert", folder / "mesh.frag", key.defines())
        return self._programs[key]

    def buffers(self, mesh, flat: bool) -> dict:
        """GL buffers of a mesh's arrays (indexed, or unindexed for flat shading), uploaded once."""
        key = (id(mesh), flat)
        cached = self._buffers.get(key)
        if cached is None or cached[0] is not mesh:
            if flat:
                f = mesh.flat
                arrays = {"a_position": f.positions, "a_normal": f.normals, "a_centroid": f.centroids}
            else:
                arrays = {"a_position": mesh.positions, "a_normal": mesh.normals, "index": mesh.faces}
            buffers = {name: self.ctx.buffer(np.ascontiguousarray(a, dtype="u4" if name == "index" else "f4").tobytes())
                       for name, a in arrays.items()}
            # the mesh is kept in the cache so its id() cannot be reused by another mesh
            cached = self._buffers[key] = (mesh, buffers)
        return cached[1]

    def vertex_array(self, mesh, key: ProgramKey):
        """The VAO binding a mesh's buffers to one program."""
        cache_key = (id(mesh), key)
        cached = self._vaos.get(cache_key)
        if cached is None or cached[0] is not mesh:
            program = self.program(key)
            buffers = self.buffers(mesh, key.shading == "flat")
            content = [(buf, "3f", name) for name, buf in buffers.items() if name in program]
            vao = self.ctx.vertex_array(program, content, index_buffer=buffers.get("index"), index_element_size=4)
            cached = self._vaos[cache_key] = (mesh, vao)
        return cached[1]

    def target(self, size: tuple[int, int]):
        if size not in self._targets:
            limit = self.context.max_size
            if max(size) > limit:
                raise ContextError(
                    f"size {size[0]}x{size[1]} exceeds this OpenGL's limit of {limit} pixels per side "
                    f"(GL_MAX_RENDERBUFFER_SIZE / GL_MAX_VIEWPORT_DIMS)")
            ctx = self.ctx
            self._targets[size] = ctx.framebuffer([ctx.renderbuffer(size, 4)], ctx.depth_renderbuffer(size))
        return self._targets[size]

    # --- drawing -------------------------------------------------------------------------------
    def prepare(self, scene) -> list[Draw]:
        """The scene's draw list, built once per distinct scene value."""
        draws = self._prepared.get(scene)
        if draws is not None:
            return draws
        view, projection = camera.camera_matrices(scene.camera, scene.size)
        lights = light_arrays(scene)
        eye = np.asarray(scene.camera.eye, dtype="f4")
        draws = []
        for obj in scene.objects:
            key = ProgramKey(scene.shading_of(obj), lights.count, lights.point_mask, lights.attenuation, lights.blinn)
            program = self.program(key)
            model, mvp, normal = camera.object_matrices(obj, view, projection)
            terms = material_terms(lights, obj.material)
            values = {
                "u_mvp": mvp.T, "u_model": model.T, "u_normal_matrix": normal.T, "u_eye": eye,
                "u_light_vector": lights.vectors, "u_attenuation_coefficients": lights.coefficients,
                "u_ambient_term": terms.ambient, "u_light_diffuse": terms.diffuse, "u_light_specular": terms.specular,
                "u_shininess": np.float32(obj.material.shininess),
            }
            draws.append(Draw(program, self.vertex_array(obj.load_mesh(), key), _uniform_bytes(program, values)))
        if len(self._prepared) >= PREPARED_SCENES:
            self._prepared.pop(next(iter(self._prepared)))
        self._prepared[scene] = draws
        return draws

    def render(self, scene) -> Frame:
        """Draw every object of ``scene`` and read colour and depth back (top row first)."""
        import moderngl

        size = tuple(scene.size)
        ctx = self.ctx
        draws = self.prepare(scene)
        fbo = self.target(size)
        fbo.use()
        ctx.viewport = (0, 0, *size)
        fbo.clear(*scene.render.background, depth=1.0)
        culling = scene.render.cull != "none"
        ctx.enable_only(moderngl.DEPTH_TEST | (moderngl.CULL_FACE if culling else 0))
        ctx.depth_func = "<"
        ctx.front_face = "ccw"
        if culling:
            ctx.cull_face = scene.render.cull
        for draw in draws:
            written = self._written.setdefault(id(draw.program), {})
            for name, data in draw.uniforms.items():
                if written.get(name) != data:
                    draw.program[name].write(data)
                    written[name] = data
            draw.vao.render(moderngl.TRIANGLES)
        width, height = size
        color = np.frombuffer(fbo.read(components=4, alignment=1), dtype=np.uint8).reshape(height, width, 4)
        depth = np.frombuffer(fbo.read(components=1, attachment=-1, alignment=1, dtype="f4"),
                              dtype=np.float32).reshape(height, width)
        # GL's rows start at the bottom; a Frame's row 0 is the top of the picture
        return Frame(color[::-1], depth[::-1], "gpu")


def _uniform_bytes(program, values: dict) -> dict:
    """name -> bytes for the uniforms ``program`` declares, arrays cut to the declared length."""
    out = {}
    for name, value in values.items():
        if name not in program:  # the compiler drops uniforms a variant does not use
            continue
        uniform = program[name]
        array = np.asarray(value, dtype="f4")
        if array.ndim == 2 and uniform.array_length < len(array) and uniform.dimension != array.size:
            array = array[: uniform.array_length]  # the compiler may shorten a uniform array
        out[name] = np.ascontiguousarray(array).tobytes()
    return out


_renderers: dict[int, GpuRenderer] = {}


def get_renderer(kind: str | None = None) -> GpuRenderer:
    """The process-wide renderer on the context of ``kind`` (see ``gl_context``)."""
    context = gl_context(kind)
    key = id(context)
    if key not in _renderers:
        _renderers[key] = GpuRenderer(context)
    return _renderers[key]
