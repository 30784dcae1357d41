"""The reference pipeline: ``draw`` is the list of OpenGL's stages, in the spec's order.

Fragment shading is deferred: every draw runs the stages up to the depth test into a
visibility buffer, and ``resolve`` then shades only the fragment each pixel keeps. The mesh
programs neither discard nor write gl_FragDepth, so this is exactly the image of shading every
fragment in submission order (GL allows the depth test before shading in that case), and it
shades each pixel once.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import camera
from ..frame import Frame
from ..lighting import light_arrays, material_terms
from . import assembly, clipping, interpolation, raster
from .fragment_ops import VisibilityBuffer
from .programs import MeshUniforms, mesh_fragment_shader, mesh_vertex_shader
from .state import Framebuffer, GLState, RasterState, Viewport, depth_to_fixed, fixed_to_depth, float_to_unorm8


@dataclass
class DrawRecord:
    """What ``resolve`` needs of one draw to shade the pixels it won."""

    shading: str
    uniforms: MeshUniforms
    triangles: raster.Triangles   # after clipping, setup and culling
    smooth: interpolation.Interpolants  # the smooth varyings' plane equations
    flat: np.ndarray              # (m, j) float32 flat varyings (provoking vertex)
    first_primitive: int          # this draw's triangles are primitives first .. first + m - 1


def draw(vis: VisibilityBuffer, state: GLState, shading: str, attributes: dict, faces: np.ndarray,
         uniforms: MeshUniforms, first_primitive: int) -> DrawRecord:
    """glDrawElements(GL_TRIANGLES, ...) with a mesh program, up to and including the depth test."""
    size = (state.viewport.width, state.viewport.height)
    # 1. vertex shader (spec 11.1): gl_Position and the varyings of every vertex
    out = mesh_vertex_shader(shading, attributes, uniforms)
    # 2. primitive assembly (10.1): independent triangles
    clip, smooth, flat = assembly.assemble_triangles(faces, out.gl_Position, out.smooth, out.flat)
    # 3. clipping against the view volume (13.7), attributes interpolated at new vertices
    clip, smooth, source = clipping.clip_triangles(clip, smooth)
    # flat varyings come from the provoking vertex (the last) of the original primitive (13.6)
    flat = flat[source, 2]
    # 4. perspective division and the viewport transform (13.8)
    window = raster.viewport_transform(clip.reshape(-1, 4), state.viewport).reshape(-1, 3, 3)
    # 5. triangle setup: snapping, facing and culling (14.6.1)
    tris = raster.setup_triangles(window, state.raster)
    interpolants = interpolation.setup(tris.window, smooth[tris.index], clip[tris.index, :, 3],
                                       state.raster.perspective_correct)
    record = DrawRecord(shading, uniforms, tris, interpolants, flat[tris.index], first_primitive)
    width = size[0]
    # 6. rasterization (14.6) -> 7. depth interpolation (14.6.3) -> 8. depth test (17.3.4)
    depth_plane = raster.planes(tris.window, tris.window[..., 2:3])
    for frags in raster.rasterize(tris, size):
        z = raster.evaluate_planes(depth_plane, frags.triangle, frags.x, frags.y)[:, 0]
        vis.depth_test(state.depth, frags.y * width + frags.x, depth_to_fixed(z), frags.triangle + first_primitive)
    return record


def resolve(vis: VisibilityBuffer, records: list[DrawRecord], framebuffer: Framebuffer) -> None:
    """Shade the fragment each pixel kept (fragment shader, spec 15) and write colour and depth."""
    pixels, primitives, depth = vis.winners()
    width = vis.size[0]
    color = framebuffer.color.reshape(-1, 4)
    framebuffer.depth.reshape(-1)[pixels] = depth
    for rec in records:
        mine = (primitives >= rec.first_primitive) & (primitives < rec.first_primitive + len(rec.triangles))
        if not mine.any():
            continue
        tri = primitives[mine] - rec.first_primitive
        px, py = pixels[mine] % width, pixels[mine] // width
        smooth = rec.smooth.at(tri, px, py)
        rgba = mesh_fragment_shader(rec.shading, smooth, rec.flat[tri], rec.uniforms)
        color[pixels[mine]] = float_to_unorm8(rgba)


def render_scene(scene) -> Frame:
    """Render a :class:`glpipe.Scene` with the reference pipeline; same contract as the GPU's."""
    size = tuple(scene.size)
    state = GLState(viewport=Viewport(0, 0, *size),
                    raster=RasterState(cull_enabled=scene.render.cull != "none", cull_face=scene.render.cull))
    framebuffer = Framebuffer.cleared(size, scene.render.background)
    vis = VisibilityBuffer(size, int(framebuffer.depth.flat[0]))
    view, projection = camera.camera_matrices(scene.camera, size)
    lights = light_arrays(scene)
    eye = np.asarray(scene.camera.eye, dtype=np.float32)
    records, first = [], 0
    for obj in scene.objects:
        shading = scene.shading_of(obj)
        model, mvp, normal = camera.object_matrices(obj, view, projection)
        uniforms = MeshUniforms(mvp, model, normal, eye, lights, material_terms(lights, obj.material),
                                obj.material.shininess)
        mesh = obj.load_mesh()
        if shading == "flat":
            f = mesh.flat
            attributes = {"a_position": f.positions, "a_normal": f.normals, "a_centroid": f.centroids}
            faces = np.arange(len(f.positions)).reshape(-1, 3)
        else:
            attributes = {"a_position": mesh.positions, "a_normal": mesh.normals}
            faces = mesh.faces
        record = draw(vis, state, shading, attributes, faces, uniforms, first)
        records.append(record)
        first += len(record.triangles)
    resolve(vis, records, framebuffer)
    # GL's rows start at the bottom; a Frame's row 0 is the top of the picture
    return Frame(framebuffer.color[::-1], fixed_to_depth(framebuffer.depth)[::-1], "cpu")
