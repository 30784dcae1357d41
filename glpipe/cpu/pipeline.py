"""The reference pipeline: ``draw`` is the list of OpenGL's stages, in the spec's order.

Opaque objects are shaded deferred: every draw runs the stages up to the depth test into a
visibility buffer, and ``resolve`` then shades only the fragment each pixel keeps. The mesh
programs neither discard nor write gl_FragDepth, so this is exactly the image of shading every
fragment in submission order (GL allows the depth test before shading in that case).
Transparent objects come after, back to front (glpipe/order.py): depth-tested against the
opaque depth without writing it, shaded, and blended in primitive order (``blend``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import camera, painter
from ..frame import Frame
from ..lighting import light_arrays, material_terms
from ..environment import cubemap_from_frames, face_scenes, load_cubemap, load_volume
from ..order import draw_order
from ..textures import load_texture
from . import assembly, clipping, interpolation, raster, workers
from .fragment_ops import PainterBuffer, VisibilityBuffer
from .programs import MeshUniforms, mesh_fragment_shader, mesh_vertex_shader, sky_fragment_shader
from .shapes import draw_shapes
from .state import Framebuffer, GLState, RasterState, Viewport, depth_to_fixed, fixed_to_depth, float_to_unorm8
from .texture import Sampler


@dataclass
class DrawRecord:
    """What the shading passes need of one draw, after clipping, setup and culling."""

    shading: str
    uniforms: MeshUniforms
    triangles: raster.Triangles
    smooth: interpolation.Interpolants  # plane equations of the smooth varyings, packed
    layout: dict                        # varying name -> slice of the packed columns
    flat: dict                          # name -> (m, c) flat varyings (provoking vertex)
    first_primitive: int                # this draw's triangles are primitives first .. first + m - 1


def pack(varyings: dict, n: int):
    """name -> (n, c) arrays as one (n, sum c) float32 array, and name -> column slice."""
    layout, start = {}, 0
    for name, a in varyings.items():
        layout[name] = slice(start, start + a.shape[1])
        start += a.shape[1]
    packed = np.concatenate([a.astype(np.float32) for a in varyings.values()], axis=1) if varyings else np.zeros((n, 0), np.float32)
    return packed, layout


def draw(state: GLState, shading: str, attributes: dict, faces: np.ndarray, uniforms: MeshUniforms,
         first_primitive: int, depth_test) -> DrawRecord:
    """glDrawElements(GL_TRIANGLES, ...) with a mesh program, up to and including the depth test.

    ``depth_test(pixel, depth_fixed, primitive, record, frags, z)`` is the per-fragment operation
    that receives every fragment (the visibility buffer for opaque draws); z is the float depth.
    """
    size = (state.viewport.width, state.viewport.height)
    # 1. vertex shader (spec 11.1): gl_Position and the varyings of every vertex
    out = mesh_vertex_shader(shading, attributes, uniforms)
    smooth, layout = pack(out.smooth, len(out.gl_Position))
    flat_packed, flat_layout = pack(out.flat, len(out.gl_Position))
    # 2. primitive assembly (10.1): independent triangles
    clip, smooth, flat = assembly.assemble_triangles(faces, out.gl_Position, smooth, flat_packed)
    # 3. clipping against the view volume (13.7), attributes interpolated at new vertices
    clip, smooth, source = clipping.clip_triangles(clip, smooth, state.raster.perspective_correct)
    # flat varyings come from the provoking vertex (the last) of the original primitive (13.6)
    flat = flat[source, 2]
    # 4. perspective division and the viewport transform (13.8)
    window = raster.viewport_transform(clip.reshape(-1, 4), state.viewport).reshape(-1, 3, 3)
    # 5. triangle setup: snapping, facing and culling (14.6.1)
    tris = raster.setup_triangles(window, state.raster)
    interpolants = interpolation.setup(tris.window, smooth[tris.index], clip[tris.index, :, 3],
                                       state.raster.perspective_correct)
    record = DrawRecord(shading, uniforms, tris, interpolants, layout,
                        {name: flat[tris.index, s] for name, s in flat_layout.items()}, first_primitive)
    width = size[0]
    # 6. rasterization (14.6) -> 7. depth interpolation (14.6.3) -> 8. depth test (17.3.4)
    depth_plane = raster.planes(tris.window, tris.window[..., 2:3])
    for frags in raster.rasterize(tris, size):
        z = raster.evaluate_planes(depth_plane, frags.triangle, frags.x, frags.y)[:, 0]
        depth_test(frags.y * width + frags.x, depth_to_fixed(z), frags.triangle + first_primitive, record, frags, z)
    return record


def shade(rec: DrawRecord, tri: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The fragment shader (spec 15) at pixels (x, y) of triangles ``tri``: (k, 4) float32 RGBA.

    Fragments are independent, so they are shaded in chunks on all cores (workers.py)."""
    return workers.map_chunks(lambda rows: shade_fragments(rec, tri[rows], x[rows], y[rows]), len(tri))


def shade_fragments(rec: DrawRecord, tri: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """One thread's share of :func:`shade`."""
    values = rec.smooth.at(tri, x, y)
    smooth = {name: values[:, s] for name, s in rec.layout.items()}
    flat = {name: a[tri] for name, a in rec.flat.items()}
    derivatives = None
    if "v_uv" in rec.layout:
        derivatives = rec.smooth.quad_derivatives(tri, x, y, rec.layout["v_uv"])
    return mesh_fragment_shader(rec.shading, smooth, flat, rec.uniforms, derivatives)


def resolve(vis: VisibilityBuffer, records: list[DrawRecord], framebuffer: Framebuffer) -> None:
    """Shade the fragment each pixel kept and write colour and depth."""
    pixels, primitives, depth = vis.winners()
    width = vis.size[0]
    color = framebuffer.color.reshape(-1, 4)
    framebuffer.depth.reshape(-1)[pixels] = depth
    for rec in records:
        mine = (primitives >= rec.first_primitive) & (primitives < rec.first_primitive + len(rec.triangles))
        if not mine.any():
            continue
        px, py = pixels[mine] % width, pixels[mine] // width
        color[pixels[mine]] = float_to_unorm8(shade(rec, primitives[mine] - rec.first_primitive, px, py))


def mul8(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """x y / 255 for 8-bit x and y, as 8-bit blending hardware rounds it: p = x y,
    (p + (p >> 8) + 128) >> 8 (measured on llvmpipe: every pixel of 12 blends of random colours
    and opacities over a random image)."""
    p = x * y
    return (p + (p >> 8) + 128) >> 8


def blend(framebuffer: Framebuffer, pixel: np.ndarray, order: np.ndarray, rgba: np.ndarray) -> None:
    """Blend fragments into the colour buffer in primitive order (spec 17.3.6).

    glBlendFuncSeparate(SRC_ALPHA, ONE_MINUS_SRC_ALPHA, ONE, ONE_MINUS_SRC_ALPHA): colour
    C = a_s C_s + (1 - a_s) C_d, alpha A = a_s + (1 - a_s) A_d. On an 8-bit colour buffer the
    blend runs in 8-bit fixed point: the fragment's colour and alpha are converted to 8 bits
    first (as a write converts them), the products are ``mul8``, and each result is stored as 8
    bits. Fragments of the same pixel are applied one layer at a time, earliest primitive first.
    """
    color = framebuffer.color.reshape(-1, 4)
    sort = np.lexsort((order, pixel))
    pixel, src = pixel[sort], float_to_unorm8(rgba[sort]).astype(np.int32)
    first = np.r_[True, pixel[1:] != pixel[:-1]]
    layer = np.arange(len(pixel)) - np.maximum.accumulate(np.where(first, np.arange(len(pixel)), 0))
    for k in range(int(layer.max()) + 1 if len(layer) else 0):
        sel = layer == k
        p, s = pixel[sel], src[sel]
        dst = color[p].astype(np.int32)
        a = s[:, 3:4]
        out = np.concatenate([mul8(s[:, :3], a) + mul8(dst[:, :3], 255 - a), a + mul8(dst[:, 3:4], 255 - a)], axis=1)
        color[p] = np.minimum(out, 255).astype(np.uint8)


MAX_LAYERS = 8  # the GPU peels at most this many layers of transparent fragments per pixel


def resolve_abuffer(framebuffer: Framebuffer, layers: list) -> None:
    """The A-buffer (glpipe/cpu/abuffer.py) resolved as the GPU's depth peeling resolves it.

    Per pixel the fragments are taken nearest first; a fragment at exactly the depth of the one
    taken before it is skipped (peeling keeps one fragment per depth: the first drawn); at most
    MAX_LAYERS are kept. Each is stored as 8 bits (a layer texture) and blended over the image
    farthest first, with the framebuffer's 8-bit results in between.
    """
    pixel = np.concatenate([l[0] for l in layers])
    z = np.concatenate([l[1] for l in layers]).astype(np.float32)
    order = np.concatenate([l[2] for l in layers])
    rgba = np.concatenate([l[3] for l in layers])
    sort = np.lexsort((order, z, pixel))
    pixel, z, rgba = pixel[sort], z[sort], rgba[sort]
    new_pixel = np.r_[True, pixel[1:] != pixel[:-1]]
    keep = new_pixel | np.r_[True, z[1:] != z[:-1]]
    pixel, rgba = pixel[keep], rgba[keep]
    new_pixel = np.r_[True, pixel[1:] != pixel[:-1]] if len(pixel) else np.zeros(0, bool)
    rank = np.arange(len(pixel)) - np.maximum.accumulate(np.where(new_pixel, np.arange(len(pixel)), 0))
    near = rank < MAX_LAYERS
    # the 8-bit layer textures are what blend converts each fragment to
    blend(framebuffer, pixel[near], -rank[near], rgba[near])


def _samplers(material) -> dict:
    made = {}
    for key in ("texture", "specular_map", "bump_map"):
        source = getattr(material, key)
        made[key] = None if source is None else Sampler(load_texture(source), material.texture_filter, material.texture_wrap)
    return made


def render_scene(scene) -> Frame:
    """Render a :class:`glpipe.Scene` with the reference pipeline; same contract as the GPU's."""
    size = tuple(scene.size)
    state = GLState(viewport=Viewport(0, 0, *size),
                    raster=RasterState(cull_enabled=scene.render.cull != "none", cull_face=scene.render.cull,
                                       perspective_correct=scene.render.perspective_correct))
    framebuffer = Framebuffer.cleared(size, scene.render.background)
    environment = None if scene.environment.cubemap is None else load_cubemap(scene.environment.cubemap)
    if environment is not None and scene.environment.background:
        # the environment behind the scene: every pixel, before any object (sky.frag)
        sky = sky_fragment_shader(camera.sky_matrix(scene.camera, size), size, environment)
        framebuffer.color.reshape(-1, 4)[:] = float_to_unorm8(sky)
    vis = VisibilityBuffer(size, int(framebuffer.depth.flat[0]))
    view, projection = camera.camera_matrices(scene.camera, size)
    lights = light_arrays(scene)
    eye = np.asarray(scene.camera.eye, dtype=np.float32)
    opaque_records, transparent, first = [], [], 0

    def opaque_test(pixel, depth, primitive, record, frags, z):
        vis.depth_test(state.depth, pixel, depth, primitive)

    def uniforms_of(index):
        obj = scene.objects[index]
        model, mvp, normal = camera.object_matrices(obj, view, projection)
        m = obj.material
        uniforms = MeshUniforms(mvp, model, normal, eye, lights, material_terms(lights, m), m.shininess,
                                np.asarray(m.uv_scale, dtype=np.float32), m.opacity, m.bump_scale, **_samplers(m),
                                solid=m.solid_texture, solid_scale=m.solid_scale, reflectivity=m.reflectivity)
        if m.volume is not None:
            uniforms.volume = load_volume(m.volume)
            uniforms.volume_min, uniforms.volume_size = obj.load_mesh().box
        if m.environment == "scene":
            # the dynamic cube map: six views from the object's centre, by this same renderer
            uniforms.environment = cubemap_from_frames([render_scene(face) for face in face_scenes(scene, index)])
        else:
            uniforms.environment = environment
        return uniforms

    if scene.render.hidden_surface == "bsp":
        # the painter's algorithm: the BSP tree's runs back to front, the depth test off
        vis = PainterBuffer(size)
        for run in painter.runs(scene):
            shading = scene.shading_of(scene.objects[run.object_index])
            faces = np.arange(len(run.attributes)).reshape(-1, 3)
            record = draw(state, shading, painter.run_attributes(run, shading), faces, uniforms_of(run.object_index),
                          first, opaque_test)
            opaque_records.append(record)
            first += len(record.triangles)
    for index in draw_order(scene) if scene.render.hidden_surface == "zbuffer" else ():
        obj = scene.objects[index]
        shading = scene.shading_of(obj)
        m = obj.material
        uniforms = uniforms_of(index)
        attributes, faces = mesh_attributes(obj.load_mesh(), shading, tangents=m.bump_map is not None)
        if not m.transparent:
            record = draw(state, shading, attributes, faces, uniforms, first, opaque_test)
            opaque_records.append(record)
            first += len(record.triangles)
        else:
            transparent.append((shading, attributes, faces, uniforms))
    resolve(vis, opaque_records, framebuffer)

    depth_buffer = framebuffer.depth.reshape(-1)
    layers = []  # transparency = "abuffer": every transparent fragment, (pixel, z, order, rgba)
    submitted = 0
    for shading, attributes, faces, uniforms in transparent:
        # depth-tested against what is drawn, without writing depth (glDepthMask(GL_FALSE))
        passed = []

        def transparent_test(pixel, depth, primitive, record, frags, z):
            keep = depth < depth_buffer[pixel]
            passed.append((frags.triangle[keep], frags.x[keep], frags.y[keep], primitive[keep], pixel[keep], z[keep]))

        record = draw(state, shading, attributes, faces, uniforms, 0, transparent_test)
        for tri, x, y, order, pixel, z in passed:
            rgba = shade(record, tri, x, y)
            if scene.render.transparency == "abuffer":
                layers.append((pixel, z, order + submitted, rgba))
            else:
                blend(framebuffer, pixel, order, rgba)
        submitted += len(record.triangles)
    if layers:
        resolve_abuffer(framebuffer, layers)
    # 2D shapes last, over everything, in their order (no depth test)
    draw_shapes(scene.shapes, framebuffer.color, size, scene.clip)
    # GL's rows start at the bottom; a Frame's row 0 is the top of the picture
    return Frame(framebuffer.color[::-1], fixed_to_depth(framebuffer.depth)[::-1], "cpu")


def mesh_attributes(mesh, shading: str, tangents: bool = False):
    """(attributes, faces) the mesh program reads (Mesh.program_inputs), faces always given."""
    attributes, faces = mesh.program_inputs(shading == "flat")
    if faces is None:
        return attributes, np.arange(len(attributes["a_position"])).reshape(-1, 3)
    if tangents:
        attributes = {**attributes, "a_tangent": mesh.tangents}
    return attributes, faces
