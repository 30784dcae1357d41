"""Draw a scene with OpenGL: programs, meshes, textures and framebuffers made once and reused.

A scene's draw list (program, vertex array, textures and uniform bytes per object, in
glpipe/order.py's order) is prepared once and cached by the scene's value, so a steady-state
frame is: clear, changed uniforms, draws, read-back.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import camera, painter
from ..errors import ContextError
from ..frame import Frame
from ..lighting import light_arrays, material_terms
from ..environment import cubemap_from_frames, face_scenes, load_cubemap, load_volume
from ..expressions import parse
from ..scene import SOLID_TEXTURES
from ..shapes import circle_expression, explicit_points, parametric_points, pixel_index_view
from ..triangulate import is_simple, triangulate_ear_clipping, triangulate_fan
from ..order import draw_order
from ..textures import load_texture
from .context import GLContext, gl_context
from .program import build_program, shader_dir

SHADING_DEFINES = {"flat": "SHADING_FLAT", "gouraud": "SHADING_GOURAUD", "phong": "SHADING_PHONG"}
PREPARED_SCENES = 16
TEXTURE_UNITS = {"texture": 0, "specular_map": 1, "bump_map": 2}
VOLUME_UNIT, ENVIRONMENT_UNIT, OPAQUE_DEPTH_UNIT, PEELED_DEPTH_UNIT = 3, 4, 5, 6
MAX_LAYERS = 8  # depth-peeling passes at most (the reference keeps as many layers)
SOLID_IDS = {name: k + 1 for k, name in enumerate(SOLID_TEXTURES)}  # the SOLID_* values of solid.glsl
GL_TEXTURE_CUBE_MAP_SEAMLESS = 0x884F
ATTRIBUTE_FORMATS = {"a_position": "3f", "a_normal": "3f", "a_centroid": "3f", "a_uv": "2f", "a_tangent": "4f"}
GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T = 0x2802, 0x2803
GL_WRAP = {"repeat": 0x2901, "clamp": 0x812F, "mirror": 0x8370}  # REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT


@dataclass(frozen=True)
class ProgramKey:
    """What a mesh program is specialised on (each value becomes a #define)."""

    shading: str
    light_count: int
    point_mask: int
    attenuation: int
    blinn: bool
    texture: bool = False
    specular_map: bool = False
    bump: bool = False
    perspective: bool = True
    solid: int = 0
    volume: bool = False
    reflection: bool = False
    peel: bool = False

    def defines(self) -> dict:
        return {SHADING_DEFINES[self.shading]: 1, "LIGHT_COUNT": self.light_count,
                "POINT_LIGHT_MASK": self.point_mask, "ATTENUATION": self.attenuation,
                "BLINN": "true" if self.blinn else "false", "HAS_TEXTURE": int(self.texture),
                "HAS_SPECULAR_MAP": int(self.specular_map), "HAS_BUMP": int(self.bump),
                "PERSPECTIVE_CORRECT": int(self.perspective), "SOLID": self.solid,
                "HAS_VOLUME": int(self.volume), "HAS_REFLECTION": int(self.reflection), "PEEL": int(self.peel)}


@dataclass
class Draw:
    program: object
    vao: object
    uniforms: dict        # name -> bytes, already trimmed to what the program declares
    textures: list        # (unit, texture, sampler)
    transparent: bool
    mode: int = 0x0004    # GL_TRIANGLES
    vertices: int = -1
    peel: bool = False    # drawn by the depth-peeling passes (transparency = "abuffer")
    before: object = None  # a pass to run first, given the target framebuffer (winding counts)


class GpuRenderer:
    """Renders :class:`glpipe.Scene` objects on one GL context."""

    def __init__(self, context: GLContext):
        self.context = context
        self.ctx = context.ctx
        self._programs: dict[ProgramKey, object] = {}
        self._buffers: dict[tuple, tuple] = {}
        self._vaos: dict[tuple, tuple] = {}
        self._targets: dict[tuple[int, int], object] = {}
        self._textures: dict = {}
        self._samplers: dict = {}
        self._prepared: dict = {}
        self._written: dict[int, dict] = {}  # program id -> uniform name -> last bytes
        self._volumes: dict = {}
        self._cubemaps: dict = {}
        self._sky = None
        self._shape_programs: dict = {}
        enable = context.function("glEnable", None, ("uint",))
        if enable:
            enable(GL_TEXTURE_CUBE_MAP_SEAMLESS)  # filtering across cube faces, as the reference does

    # --- cached GL objects ---------------------------------------------------------------------
    def program(self, key: ProgramKey):
        if key not in self._programs:
            folder = shader_dir()
            self._programs[key] = build_program(self.ctx, folder / "mesh.vert", folder / "mesh.frag", key.defines())
        return self._programs[key]

    def buffers(self, mesh, flat: bool) -> dict:
        """GL buffers of a mesh's arrays (indexed, or unindexed for flat shading), uploaded once each."""
        key = (id(mesh), flat)
        cached = self._buffers.get(key)
        if cached is None or cached[0] is not mesh:
            # the mesh is kept in the cache so its id() cannot be reused by another mesh
            cached = self._buffers[key] = (mesh, {})
        made = cached[1]
        if not made:
            arrays, faces = mesh.program_inputs(flat)
            for name, a in arrays.items():
                made[name] = self.ctx.buffer(np.ascontiguousarray(a, dtype="f4").tobytes())
            if faces is not None:
                made["index"] = self.ctx.buffer(np.ascontiguousarray(faces, dtype="u4").tobytes())
        return made

    def vertex_array(self, mesh, key: ProgramKey):
        """The VAO binding a mesh's buffers to one program."""
        cache_key = (id(mesh), key)
        cached = self._vaos.get(cache_key)
        if cached is None or cached[0] is not mesh:
            program = self.program(key)
            buffers = self.buffers(mesh, key.shading == "flat")
            if "a_tangent" in program and "a_tangent" not in buffers:
                buffers["a_tangent"] = self.ctx.buffer(np.ascontiguousarray(mesh.tangents, dtype="f4").tobytes())
            content = [(buf, ATTRIBUTE_FORMATS[name], name) for name, buf in buffers.items() if name in program]
            vao = self.ctx.vertex_array(program, content, index_buffer=buffers.get("index"), index_element_size=4)
            cached = self._vaos[cache_key] = (mesh, vao)
        return cached[1]

    def texture(self, source):
        """A GL texture holding every level of glpipe's mipmap chain (the CPU samples the same)."""
        if source not in self._textures:
            tex = load_texture(source)
            gl_tex = self.ctx.texture(tex.size, 4, tex.levels[0].tobytes())
            if len(tex.levels) > 1:
                gl_tex.build_mipmaps(0, len(tex.levels) - 1)  # allocates the levels; replaced below
                for k, level in enumerate(tex.levels[1:], 1):
                    gl_tex.write(level.tobytes(), level=k)
            self._textures[source] = (tex, gl_tex)
        return self._textures[source][1]

    def volume_texture(self, path):
        """A 3D texture of a volume file, linear and clamped to the edge (the reference samples the same)."""
        if path not in self._volumes:
            volume = load_volume(path)
            d, h, w = volume.data.shape[:3]
            tex = self.ctx.texture3d((w, h, d), 4, volume.data.tobytes())
            tex.filter = (0x2601, 0x2601)  # GL_LINEAR
            tex.repeat_x = tex.repeat_y = tex.repeat_z = False
            self._volumes[path] = tex
        return self._volumes[path]

    def cube_texture(self, cubemap, key=None):
        """A cube-map texture of six faces, bilinear (seamless across faces: see __init__)."""
        key = key if key is not None else cubemap
        if key not in self._cubemaps:
            size = cubemap.size
            tex = self.ctx.texture_cube((size, size), 4, b"".join(np.ascontiguousarray(f).tobytes() for f in cubemap.faces))
            tex.filter = (0x2601, 0x2601)  # GL_LINEAR
            self._cubemaps[key] = tex
        return self._cubemaps[key]

    def shape_program(self):
        if "shape" not in self._shape_programs:
            folder = shader_dir()
            self._shape_programs["shape"] = build_program(self.ctx, folder / "shape.vert", folder / "shape.frag")
        return self._shape_programs["shape"]

    def curve_program(self, glsl: str, partition: bool = False, distance: bool = False):
        """The implicit-curve program for one expression (GLSL text), compiled once."""
        key = (glsl, partition, distance)
        if key not in self._shape_programs:
            folder = shader_dir()
            program = build_program(self.ctx, folder / "sky.vert", folder / "implicit_curve.frag",
                                    {"CURVE(x, y)": glsl, "PARTITION": int(partition), "DISTANCE": int(distance)})
            self._shape_programs[key] = (program, self.ctx.vertex_array(program, []))
        return self._shape_programs[key]

    def shape_draws(self, scene) -> list[Draw]:
        """The GPU counterparts of the scene's [[shapes]]: GL_LINES for lines, the reference's
        ear-clipped triangles for polygons, a fragment shader's sign changes for curves and circles."""
        draws = []
        size = np.asarray(scene.size, dtype="f4")
        for shape in scene.shapes:
            color = np.asarray(shape.color, dtype="f4")
            if shape.type in ("circle", "curve", "partition"):
                text = circle_expression(shape) if shape.type == "circle" else shape.expression
                view = pixel_index_view(scene.size) if shape.type == "circle" else shape.view
                program, vao = self.curve_program(parse(text, allowed=("x", "y")).glsl, shape.type == "partition",
                                                  shape.type == "curve" and shape.method == "distance")
                values = {"u_view": np.asarray(view, dtype="f4"), "u_size": size, "u_color": color,
                          "u_positive_color": np.asarray(shape.positive_color, "f4"),
                          "u_negative_color": np.asarray(shape.negative_color, "f4")}
                draws.append(Draw(program, vao, _uniform_bytes(program, values), [], False, 0x0004, 3))
                continue
            program = self.shape_program()
            points = np.asarray(shape.points, dtype="f4")
            if shape.type in ("explicit", "parametric"):
                # the curve's samples (the reference's own) joined by GL_LINE_STRIP
                if shape.type == "explicit":
                    samples = explicit_points(parse(shape.expression, allowed=("x",)), shape.view, scene.size)
                else:
                    samples = parametric_points(parse(shape.expression_x, allowed=("t",)),
                                                parse(shape.expression_y, allowed=("t",)), shape.t_range, shape.view, scene.size)
                samples = samples[np.isfinite(samples).all(axis=1)].astype("f4")
                vao = self.ctx.vertex_array(program, [(self.ctx.buffer(np.ascontiguousarray(samples).tobytes()), "2f", "a_pixel")])
                draws.append(Draw(program, vao, _uniform_bytes(program, {"u_size": size, "u_color": color}), [], False,
                                  0x0003, len(samples)))  # GL_LINE_STRIP
                continue
            if shape.type == "polygon" and not is_simple(points):
                draws.append(self.winding_fill(points, shape, size))
                continue
            if shape.type == "polygon":
                vertices, mode = points[triangulate_ear_clipping(points)].reshape(-1, 2), 0x0004  # GL_TRIANGLES
            else:
                # segment ends at the centres of their pixels; GL_LINES draws each by GL's line rule
                vertices = np.stack([points[:-1], points[1:]], axis=1).reshape(-1, 2) + np.float32(0.5)
                mode = 0x0001  # GL_LINES
            vao = self.ctx.vertex_array(program, [(self.ctx.buffer(np.ascontiguousarray(vertices, "f4").tobytes()), "2f", "a_pixel")])
            draws.append(Draw(program, vao, _uniform_bytes(program, {"u_size": size, "u_color": color}), [], False, mode,
                              len(vertices)))
        return draws

    def winding_fill(self, points: np.ndarray, shape, size) -> Draw:
        """A self-intersecting polygon: its winding numbers counted by a triangle fan into a float
        texture, then the pixels the fill rule keeps. The Draw's ``before`` hook does the count."""
        ctx = self.ctx
        key = ("winding", tuple(int(v) for v in size))
        if key not in self._targets:
            texture = ctx.texture(tuple(int(v) for v in size), 1, dtype="f4")
            texture.filter = (0x2600, 0x2600)
            self._targets[key] = (texture, ctx.framebuffer([texture]))
        texture, target = self._targets[key]
        folder = shader_dir()
        if "winding" not in self._shape_programs:
            self._shape_programs["winding"] = build_program(ctx, folder / "shape.vert", folder / "winding.frag")
        count_program = self._shape_programs["winding"]
        even_odd = shape.fill == "even-odd"
        if ("fill", even_odd) not in self._shape_programs:
            program = build_program(ctx, folder / "sky.vert", folder / "fill.frag", {"EVEN_ODD": int(even_odd)})
            self._shape_programs[("fill", even_odd)] = (program, ctx.vertex_array(program, []))
        fill_program, fill_vao = self._shape_programs[("fill", even_odd)]
        fan = points[triangulate_fan(points)].reshape(-1, 2)
        fan_vao = ctx.vertex_array(count_program, [(ctx.buffer(np.ascontiguousarray(fan, "f4").tobytes()), "2f", "a_pixel")])

        def count(fbo):
            import moderngl

            scissor = ctx.scissor
            count_program["u_size"].value = tuple(float(v) for v in size)  # shared by scenes of any size
            target.use()
            ctx.scissor = None
            target.clear(0.0, 0.0, 0.0, 0.0)
            ctx.enable_only(moderngl.BLEND)
            ctx.blend_func = (moderngl.ONE, moderngl.ONE)
            fan_vao.render(moderngl.TRIANGLES)
            ctx.disable(moderngl.BLEND)
            fbo.use()
            ctx.scissor = scissor
            texture.use(location=0)

        return Draw(fill_program, fill_vao, _uniform_bytes(fill_program, {"u_winding": np.int32(0),
                                                                             "u_color": np.asarray(shape.color, "f4")}),
                    [], False, 0x0004, 3, before=count)

    def sky_program(self):
        if self._sky is None:
            folder = shader_dir()
            program = build_program(self.ctx, folder / "sky.vert", folder / "sky.frag")
            self._sky = (program, self.ctx.vertex_array(program, []))
        return self._sky

    def sampler(self, filter_mode: str, wrap: str):
        key = (filter_mode, wrap)
        if key not in self._samplers:
            import moderngl

            minify = {"nearest": moderngl.NEAREST, "linear": moderngl.LINEAR, "mipmap": moderngl.LINEAR_MIPMAP_LINEAR}[filter_mode]
            magnify = moderngl.NEAREST if filter_mode == "nearest" else moderngl.LINEAR
            sampler = self.ctx.sampler(filter=(minify, magnify), anisotropy=1.0)
            # moderngl knows repeat and clamp; GL's wrap modes are set directly, mirror included
            set_parameter = self.context.function("glSamplerParameteri", None, ("uint", "int", "int"))
            for axis in (GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T):
                set_parameter(getattr(sampler, "glo", None) or sampler._glo, axis, GL_WRAP[wrap])
            self._samplers[key] = sampler
        return self._samplers[key]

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
    def prepare(self, scene) -> tuple:
        """(sky draw or None, the objects' draws, the shapes' draws): built once per scene value."""
        prepared = self._prepared.get(scene)
        if prepared is not None:
            return prepared
        view, projection = camera.camera_matrices(scene.camera, scene.size)
        lights = light_arrays(scene)
        eye = np.asarray(scene.camera.eye, dtype="f4")
        environment = None if scene.environment.cubemap is None else load_cubemap(scene.environment.cubemap)
        draws = []
        parts = {}
        bsp_mode = scene.render.hidden_surface == "bsp"
        for index in (range(len(scene.objects)) if bsp_mode else draw_order(scene)):
            obj = scene.objects[index]
            m = obj.material
            mesh = obj.load_mesh()
            reflects = m.reflectivity > 0 and (m.environment == "scene" or environment is not None)
            peel = m.transparent and scene.render.transparency == "abuffer"
            key = ProgramKey(scene.shading_of(obj), lights.count, lights.point_mask, lights.attenuation, lights.blinn,
                             m.texture is not None, m.specular_map is not None, m.bump_map is not None,
                             scene.render.perspective_correct, SOLID_IDS.get(m.solid_texture, 0), m.volume is not None,
                             reflects, peel)
            program = self.program(key)
            model, mvp, normal = camera.object_matrices(obj, view, projection)
            terms = material_terms(lights, m)
            values = {
                "u_mvp": mvp.T, "u_model": model.T, "u_normal_matrix": normal.T, "u_eye": eye,
                "u_light_vector": lights.vectors, "u_attenuation_coefficients": lights.coefficients,
                "u_ambient_term": terms.ambient, "u_light_diffuse": terms.diffuse, "u_light_specular": terms.specular,
                "u_shininess": np.float32(m.shininess), "u_uv_scale": np.asarray(m.uv_scale, "f4"),
                "u_opacity": np.float32(m.opacity), "u_bump_scale": np.float32(m.bump_scale),
                "u_solid_scale": np.float32(m.solid_scale), "u_reflectivity": np.float32(m.reflectivity),
            }
            textures = []
            for name, unit in TEXTURE_UNITS.items():
                source = getattr(m, name)
                if source is None:
                    continue
                gl_tex = self.texture(source)
                values[f"u_{name}"] = np.int32(unit)
                if name == "bump_map":
                    values["u_bump_texel"] = (1.0 / np.asarray(gl_tex.size, dtype="f4")).astype("f4")
                textures.append((unit, gl_tex, self.sampler(m.texture_filter, m.texture_wrap)))
            if m.volume is not None:
                values["u_volume"] = np.int32(VOLUME_UNIT)
                values["u_volume_min"], values["u_volume_size"] = mesh.box
                textures.append((VOLUME_UNIT, self.volume_texture(m.volume), None))
            if reflects:
                if m.environment == "scene":
                    # the dynamic cube map: six views from the object's centre, by this same renderer
                    faces = cubemap_from_frames([self.render(face) for face in face_scenes(scene, index)])
                    cube = self.cube_texture(faces, key=("scene", scene, index))
                else:
                    cube = self.cube_texture(environment)
                values["u_environment"] = np.int32(ENVIRONMENT_UNIT)
                textures.append((ENVIRONMENT_UNIT, cube, None))
            parts[index] = (key, program, _uniform_bytes(program, values), textures)
            if peel:
                values["u_opaque_depth"], values["u_peeled_depth"] = np.int32(OPAQUE_DEPTH_UNIT), np.int32(PEELED_DEPTH_UNIT)
                parts[index] = (key, program, _uniform_bytes(program, values), textures)
            if not bsp_mode:
                draws.append(Draw(program, self.vertex_array(mesh, key), parts[index][2], textures,
                                  m.transparent and not peel, peel=peel))
        if bsp_mode:
            # the painter's algorithm: the BSP tree's runs back to front (drawn with the depth test off)
            for run in painter.runs(scene):
                key, program, uniforms, textures = parts[run.object_index]
                attributes = painter.run_attributes(run, key.shading)
                content = [(self.ctx.buffer(np.ascontiguousarray(a, "f4").tobytes()), ATTRIBUTE_FORMATS[name], name)
                           for name, a in attributes.items() if name in program]
                draws.append(Draw(program, self.ctx.vertex_array(program, content), uniforms, textures, False))
        sky = None
        if environment is not None and scene.environment.background:
            program, vao = self.sky_program()
            sky = Draw(program, vao, _uniform_bytes(program, {
                "u_inverse_view_projection": camera.sky_matrix(scene.camera, scene.size).T,
                "u_viewport": np.asarray(scene.size, dtype="f4"), "u_environment": np.int32(ENVIRONMENT_UNIT)}),
                [(ENVIRONMENT_UNIT, self.cube_texture(environment), None)], False)
        if len(self._prepared) >= PREPARED_SCENES:
            self._prepared.pop(next(iter(self._prepared)))
        self._prepared[scene] = (sky, draws, self.shape_draws(scene))
        return self._prepared[scene]

    def render(self, scene) -> Frame:
        """Draw every object of ``scene`` and read colour and depth back (top row first)."""
        import moderngl

        size = tuple(scene.size)
        ctx = self.ctx
        sky, draws, shapes = self.prepare(scene)
        fbo = self.target(size)
        fbo.use()
        ctx.viewport = (0, 0, *size)
        fbo.clear(*scene.render.background, depth=1.0)
        if sky is not None:
            # the environment behind the scene: every pixel first, no depth test, no depth write
            ctx.enable_only(0)
            fbo.depth_mask = False
            self._draw(sky, vertices=3)
            fbo.depth_mask = True
        culling = scene.render.cull != "none"
        # the painter's algorithm draws with the depth test off: the order decides
        depth_test = moderngl.DEPTH_TEST if scene.render.hidden_surface == "zbuffer" else 0
        ctx.enable_only(depth_test | (moderngl.CULL_FACE if culling else 0))
        ctx.depth_func = "<"
        ctx.front_face = "ccw"
        if culling:
            ctx.cull_face = scene.render.cull
        blending = False
        for draw in draws:
            if draw.peel:
                continue
            if draw.transparent and not blending:
                # transparent objects, back to front: blended, depth-tested, not writing depth
                ctx.blend_func = (moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA)
                ctx.enable(moderngl.BLEND)
                fbo.depth_mask = False
                blending = True
            self._draw(draw)
        if blending:
            ctx.disable(moderngl.BLEND)
            fbo.depth_mask = True
        peeled = [d for d in draws if d.peel]
        if peeled:
            self._depth_peel(peeled, fbo, size, culling)
        if shapes:
            # 2D shapes last, over everything, in their order: no depth test, no culling; the
            # [clip] window is the scissor, GL's own clipping to a rectangle
            ctx.enable_only(0)
            fbo.depth_mask = False
            window = scene.clip.window
            if window is not None:
                ctx.scissor = (window[0], window[1], window[2] - window[0], window[3] - window[1])
            for draw in shapes:
                if draw.before is not None:
                    draw.before(fbo)
                self._draw(draw)
            ctx.scissor = None
            fbo.depth_mask = True
        # sampler objects override a texture's own state: leave none bound for other code
        ctx.clear_samplers(0, ENVIRONMENT_UNIT + 1)
        width, height = size
        color = np.frombuffer(fbo.read(components=4, alignment=1), dtype=np.uint8).reshape(height, width, 4)
        depth = np.frombuffer(fbo.read(components=1, attachment=-1, alignment=1, dtype="f4"),
                              dtype=np.float32).reshape(height, width)
        # GL's rows start at the bottom; a Frame's row 0 is the top of the picture
        return Frame(color[::-1], depth[::-1], "gpu")

    def _depth_peel(self, draws, fbo, size, culling) -> None:
        """Transparency as an A-buffer: peel the transparent fragments layer by layer, nearest
        first (each pass keeps the nearest fragment behind the previous layer and in front of the
        opaque surface), then blend the layers over the image farthest first."""
        import moderngl

        ctx = self.ctx
        width, height = size
        opaque = np.frombuffer(fbo.read(components=1, attachment=-1, alignment=1, dtype="f4"), dtype=np.float32)
        textures = self._peel_textures(size)
        textures["opaque"].write(opaque.tobytes())
        layers = []
        for k in range(MAX_LAYERS):
            layer, target = textures["layers"][k], textures["targets"][k]
            target.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
            # then the layer's depth output alone, to beyond every z: "nothing here" for the next pass
            textures["clear_depth"][k % 2].clear(2.0, 2.0, 2.0, 2.0)
            target.use()
            ctx.viewport = (0, 0, width, height)
            ctx.enable_only(moderngl.DEPTH_TEST | (moderngl.CULL_FACE if culling else 0))
            # the draws bind units up to ENVIRONMENT_UNIT only, so these stay for the whole pass
            ctx.clear_samplers(OPAQUE_DEPTH_UNIT, PEELED_DEPTH_UNIT + 1)
            textures["opaque"].use(location=OPAQUE_DEPTH_UNIT)
            (textures["none"] if k == 0 else textures["depths"][(k - 1) % 2]).use(location=PEELED_DEPTH_UNIT)
            query = ctx.query(samples=True)
            with query:
                for draw in draws:
                    self._draw(draw)
            if query.samples == 0:
                break
            layers.append(layer)
        fbo.use()
        ctx.viewport = (0, 0, width, height)
        ctx.enable_only(moderngl.BLEND)
        ctx.blend_func = (moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA)
        fbo.depth_mask = False
        program, vao = self._layer_program()
        for layer in reversed(layers):
            layer.use(location=0)
            program["u_layer"].value = 0
            vao.render(moderngl.TRIANGLES, vertices=3)
        fbo.depth_mask = True
        ctx.disable(moderngl.BLEND)

    def _peel_textures(self, size) -> dict:
        key = ("peel", size)
        if key not in self._targets:
            ctx = self.ctx

            def float_texture():
                tex = ctx.texture(size, 1, dtype="f4")
                tex.filter = (0x2600, 0x2600)  # GL_NEAREST: depths are read per pixel, never filtered
                return tex

            depths = [float_texture(), float_texture()]
            none = float_texture()
            none.write(np.full(size[0] * size[1], -1.0, dtype=np.float32).tobytes())
            layers = [ctx.texture(size, 4) for _ in range(MAX_LAYERS)]
            depth_buffer = ctx.depth_renderbuffer(size)
            self._targets[key] = {
                "opaque": float_texture(), "none": none, "depths": depths, "layers": layers,
                "clear_depth": [ctx.framebuffer([d]) for d in depths],
                "targets": [ctx.framebuffer([layers[k], depths[k % 2]], depth_buffer) for k in range(MAX_LAYERS)],
            }
        return self._targets[key]

    def _layer_program(self):
        if "layer" not in self._shape_programs:
            folder = shader_dir()
            program = build_program(self.ctx, folder / "sky.vert", folder / "layer.frag")
            self._shape_programs["layer"] = (program, self.ctx.vertex_array(program, []))
        return self._shape_programs["layer"]

    def _draw(self, draw: Draw, vertices: int = -1) -> None:
        """Changed uniforms, the textures, and the draw call."""
        written = self._written.setdefault(id(draw.program), {})
        for name, data in draw.uniforms.items():
            if written.get(name) != data:
                draw.program[name].write(data)
                written[name] = data
        for unit, gl_tex, sampler in draw.textures:
            gl_tex.use(location=unit)
            if sampler is not None:
                sampler.use(location=unit)
            else:
                self.ctx.clear_samplers(unit, unit + 1)  # the texture's own filter and wrap apply
        draw.vao.render(draw.mode, vertices=draw.vertices if vertices < 0 else vertices)


def _uniform_bytes(program, values: dict) -> dict:
    """name -> bytes for the uniforms ``program`` declares, arrays cut to the declared length."""
    out = {}
    for name, value in values.items():
        if name not in program:  # the compiler drops uniforms a variant does not use
            continue
        uniform = program[name]
        array = np.asarray(value)
        array = array.astype("i4" if array.dtype.kind in "iu" else "f4")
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
