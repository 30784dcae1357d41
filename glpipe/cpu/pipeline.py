"""The CPU executor: a plan's passes run by the reference's stage modules.

``draw`` is the list of OpenGL's stages, in the spec's order. ``execute`` runs a plan
(glpipe/plan.py) pass by pass, each draw item under its own fixed-function state:

- Consecutive draws that test and write depth without blending, and draws with the depth test
  off and no blending (the painter's), are shaded deferred: every draw runs the stages up to
  the depth test into a visibility buffer, and ``resolve`` then shades only the fragment each
  pixel keeps. The mesh programs neither discard nor write gl_FragDepth, so this is exactly the
  image of shading every fragment in submission order (GL allows the depth test before shading
  in that case).
- Blended draws are depth-tested without writing, shaded, and blended in primitive order.
- A peel pass keeps every fragment in an A-buffer and resolves it (fragment_ops.resolve_abuffer).
- The sky and the 2D shapes run their programs' twins (sky.frag; the seed's algorithms).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..constants import ALPHA_IDS
from ..environment import CubeMap
from ..frame import Frame
from ..plan import FRAME, IDS, PassInput, RenderedCube, plan
from ..spec import SKY
from . import assembly, clipping, interpolation, kernels, raster, workers
from .fragment_ops import (PRIMITIVE_MASK, PainterBuffer, VisibilityBuffer, blend, depth_test_no_write, resolve_abuffer,
                           write_color)
from .programs import (MeshUniforms, alpha_kept, mesh_alpha, mesh_fragment_shader, mesh_uniforms, mesh_vertex_shader,
                       sky_fragment_shader)
from .shapes import draw_shape
from .state import DEPTH_MAX, Framebuffer, GLState, RasterState, Viewport, depth_to_fixed, fixed_to_depth, float_to_unorm8
from .witness import Witness, mipmapped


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
    clipped_vertices: tuple = None      # ((n', 3) window coordinates, (m', 3) indices): every clipped triangle
    object_id: int | None = None        # id.frag's u_id: the draw writes this id, not a colour
    positions: np.ndarray = None        # (n, 3) a_position of the draw's vertices
    vertices: np.ndarray = None         # (m, 3) the vertices of each triangle's primitive (before clipping)

    @property
    def clipped(self) -> np.ndarray:
        """(m', 3, 3) window coordinates of every clipped triangle, culled ones too."""
        window, faces = self.clipped_vertices
        return window[faces]


def pack(varyings: dict, n: int):
    """name -> (n, c) arrays as one (n, sum c) float32 array, and name -> column slice."""
    layout, start = {}, 0
    for name, a in varyings.items():
        layout[name] = slice(start, start + a.shape[1])
        start += a.shape[1]
    packed = np.concatenate([a.astype(np.float32) for a in varyings.values()], axis=1) if varyings else np.zeros((n, 0), np.float32)
    return packed, layout


SHADINGS = {"SHADING_FLAT": "flat", "SHADING_GOURAUD": "gouraud", "SHADING_PHONG": "phong"}


def draw(state: GLState, item, uniforms: MeshUniforms, first_primitive: int, depth_test,
         visibility: VisibilityBuffer | None = None) -> DrawRecord:
    """glDrawElements(GL_TRIANGLES, ...) of a plan's mesh draw item, up to and including the
    depth test (glDrawArrays when its geometry has no indices).

    ``depth_test(pixel, depth_fixed, primitive, record, frags, z)`` is the per-fragment operation
    that receives every fragment (the visibility buffer for opaque draws); z is the float depth.
    ``visibility``: the VisibilityBuffer that ``depth_test`` fills, when it is one; the compiled
    kernels then run stages 6 to 8 as one loop (:func:`fused_visibility`).
    """
    size = (state.viewport.width, state.viewport.height)
    shading = next(SHADINGS[name] for name, _ in item.program.defines if name in SHADINGS)
    attributes = item.geometry.attributes
    # 1. vertex shader (spec 11.1): gl_Position and the varyings of every vertex
    out = mesh_vertex_shader(shading, attributes, uniforms)
    smooth, layout = pack(out.smooth, len(out.gl_Position))
    flat_packed, flat_layout = pack(out.flat, len(out.gl_Position))
    # 2. primitive assembly (10.1): independent triangles, as (m, 3) indices of their vertices
    faces = assembly.triangle_indices(item.geometry.indices, item.geometry.count)
    # 3. clipping against the view volume (13.7), attributes interpolated at new vertices (appended)
    faces_clipped, clip, smooth, source = clipping.clip_indexed(faces, out.gl_Position, smooth,
                                                                state.raster.perspective_correct)
    # flat varyings come from the provoking vertex (the last) of the original primitive (13.6)
    flat = np.take(flat_packed, faces[source, 2], axis=0)
    # 4. perspective division and the viewport transform (13.8), per vertex
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # of vertices no triangle uses too
        window = raster.viewport_transform(clip, state.viewport)
    # 5. triangle setup: snapping, facing and culling (14.6.1)
    tris = raster.setup_indexed(window, faces_clipped, state.raster)
    kept = np.take(faces_clipped, tris.index, axis=0)  # take: a faster gather than indexing
    interpolants = interpolation.setup_indexed(tris.window, kept, smooth, clip[:, 3], state.raster.perspective_correct)
    record = DrawRecord(shading, uniforms, tris, interpolants, layout,
                        {name: flat[tris.index, s] for name, s in flat_layout.items()}, first_primitive,
                        (window, faces_clipped),
                        int(item.uniforms["u_id"]) if item.program.fragment == "id.frag" else None,
                        attributes["a_position"], np.take(faces, np.take(source, tris.index), axis=0))
    width = size[0]
    # 6. rasterization (14.6) -> 7. depth interpolation (14.6.3) -> 8. depth test (17.3.4)
    depth_plane = raster.planes(tris.window, tris.window[..., 2:3])
    if visibility is not None and fused_visibility(visibility, state.depth, tris, depth_plane, first_primitive):
        return record
    for frags in raster.rasterize(tris, size):
        z = raster.evaluate_planes(depth_plane, frags.triangle, frags.x, frags.y)[:, 0]
        depth_test(frags.y * width + frags.x, depth_to_fixed(z), frags.triangle + first_primitive, record, frags, z)
    return record


# depth planes with every coefficient below this evaluate without overflow anywhere in a viewport
FUSED_PLANE_LIMIT = 1e30


def fused_visibility(vis: VisibilityBuffer, state, tris: raster.Triangles, depth_plane: np.ndarray,
                     first_primitive: int) -> bool:
    """Stages 6 to 8 for a visibility buffer as one compiled loop (kernels.py): the same spans,
    depths and kept keys as raster.rasterize, raster.evaluate_planes, depth_to_fixed and
    vis.depth_test. False (nothing done) without the kernels, or when a depth plane is not
    finite or so large that the float32 evaluation could overflow: then the stages run one by one."""
    if not kernels.enabled():
        return False
    if not state.test or state.func != vis.func or not state.write:
        raise NotImplementedError("a visibility buffer batches draws with the depth test on and depth writes on")
    if not (np.abs(depth_plane) < FUSED_PLANE_LIMIT).all():  # NaN fails the test too
        return False
    cleared = vis.depth.ndim == 0
    before = np.ascontiguousarray(np.atleast_1d(vis.depth), dtype=np.uint32)
    kernels.get().visibility_spans(tris.X, tris.Y, *vis.size, depth_plane, first_primitive, vis.key, before, cleared,
                                   vis.func == "lequal", DEPTH_MAX, int(PRIMITIVE_MASK) - 1)
    return True


def shade(rec: DrawRecord, tri: np.ndarray, x: np.ndarray, y: np.ndarray, lod=None, nudge=0.0) -> np.ndarray:
    """The fragment shader (spec 15) at pixels (x, y) of triangles ``tri``: (k, 4) float32 RGBA.
    ``lod``: another level of detail (see programs.mesh_fragment_shader); ``nudge``: every
    smooth varying v moved to v + nudge * (|v| + 1) (spec mode: its interpolation precision).

    Fragments are independent, so they are shaded in chunks on all cores (workers.py)."""
    return workers.map_chunks(lambda rows: shade_fragments(rec, tri[rows], x[rows], y[rows], lod, nudge=nudge),
                              len(tri))


def shade_fragments(rec: DrawRecord, tri: np.ndarray, x: np.ndarray, y: np.ndarray, lod=None,
                    program=mesh_fragment_shader, nudge=0.0) -> np.ndarray:
    """One thread's share of :func:`shade`; ``program``: the fragment stage's twin that runs
    (``programs.mesh_alpha``: only the alpha its alpha test compares)."""
    values = rec.smooth.at(tri, x, y)
    if nudge:
        values = (values + np.float32(nudge) * (np.abs(values) + np.float32(1))).astype(np.float32)
    smooth = {name: values[:, s] for name, s in rec.layout.items()}
    flat = {name: np.take(a, tri, axis=0) for name, a in rec.flat.items()}
    derivatives = None
    if "v_uv" in rec.layout:
        derivatives = rec.smooth.quad_derivatives(tri, x, y, rec.layout["v_uv"])
    return program(rec.shading, smooth, flat, rec.uniforms, derivatives, lod)


def fragment_alpha(rec: DrawRecord, tri: np.ndarray, x: np.ndarray, y: np.ndarray, lod=None) -> np.ndarray:
    """(k,) float32: mesh.frag's alpha before its alpha test at pixels (x, y) of triangles ``tri``."""
    return shade_fragments(rec, tri, x, y, lod, program=mesh_alpha)


def alpha_tested(depth_test, witness: Witness | None = None):
    """``depth_test`` (a ``draw`` callback) behind mesh.frag's alpha test: the fragments the
    shader discards never reach the depth test, so they neither win a pixel nor write depth."""
    def test(pixel, depth_fixed, primitive, rec, frags, z):
        alpha = fragment_alpha(rec, frags.triangle, frags.x, frags.y)
        if witness is not None:
            witness.alpha_tested(rec, frags, alpha, z)
        kept = alpha_kept(alpha, rec.uniforms)
        if kept.all():
            return depth_test(pixel, depth_fixed, primitive, rec, frags, z)
        frags = raster.Fragments(frags.triangle[kept], frags.x[kept], frags.y[kept])
        return depth_test(pixel[kept], depth_fixed[kept], primitive[kept], rec, frags, z[kept])
    return test


# pixels of the visibility buffer resolved per task: at most that many fragments to shade, whose
# temporaries stay in the cache (measured: 16k to 32k pixels alike; 64k slower, 8k more overhead)
RESOLVE_PIXELS = 2 * workers.CHUNK


def resolve(vis, records: list[DrawRecord], framebuffer: Framebuffer, witness=None) -> None:
    """Shade the fragment each pixel kept and write colour (and depth, when the test writes it).

    Pixels are independent, so the buffer is resolved span by span of RESOLVE_PIXELS pixels on
    all cores (workers.py), each span from its winners to its writes (arrays of a chunk's size,
    which stay in the cache); with a ``witness``, all pixels at once, in one thread."""
    if witness is not None:
        resolve_span(vis, records, framebuffer, slice(None), witness)
        return
    workers.run_chunks(lambda span: resolve_span(vis, records, framebuffer, span), vis.size[0] * vis.size[1],
                       RESOLVE_PIXELS)


def resolve_span(vis, records: list[DrawRecord], framebuffer: Framebuffer, span: slice, witness=None) -> None:
    """:func:`resolve` of the flat pixels ``span``."""
    pixels, primitives, depth = vis.winners(span)
    if not len(pixels):
        return
    width = vis.size[0]
    color = framebuffer.color.reshape(-1, 4)
    if vis.writes_depth:
        framebuffer.depth.reshape(-1)[pixels] = depth
    for rec in records:
        # one draw in the batch has every winner (a slice: no copies)
        mine = slice(None) if len(records) == 1 else \
            (primitives >= rec.first_primitive) & (primitives < rec.first_primitive + len(rec.triangles))
        shown = pixels[mine]
        if not len(shown):
            continue
        if rec.object_id is not None:  # id.frag's twin: the object's id, nothing shaded
            framebuffer.ids.reshape(-1)[shown] = rec.object_id
            continue
        px, py = raster.pixel_coordinates(shown, width)
        tri = primitives[mine] - rec.first_primitive
        shaded = shade(rec, tri, px, py) if witness is not None else shade_fragments(rec, tri, px, py)
        write_color(color, shown, shaded)
        if witness is not None:
            witness.shaded(rec, pixels[mine], tri, shaded)


# --- executing a plan ------------------------------------------------------------------------
def render_scene(scene, ids: bool = False) -> Frame:
    """Render a :class:`glpipe.Scene` with the reference pipeline; same contract as the GPU's."""
    return execute(plan(scene, ids))


def execute(the_plan, evidence=None, inputs: dict | None = None) -> Frame:
    """Run every pass of ``the_plan``; the Frame holds its FRAME target. ``evidence``: a
    glpipe.spec.Evidence of the plan's size, filled while FRAME is drawn (for compare --mode spec).

    ``inputs``: offscreen target name -> (H, W, 4) uint8 colour, top row first, to use instead
    of rendering that target (spec mode judges the frame given the implementation's own faces,
    and the faces on their own)."""
    kernels.note_render(sum(p.size[0] * p.size[1] for p in the_plan.passes))
    witness = Witness(evidence, shade, fragment_alpha) if evidence is not None else None
    targets: dict[str, Framebuffer] = {}
    # offscreen target name -> its colour (H, W, 4) uint8, GL rows
    rendered: dict = {name: np.ascontiguousarray(color[::-1]) for name, color in (inputs or {}).items()}
    offscreen = {}
    for k, p in enumerate(the_plan.passes):
        if p.target in rendered:
            continue
        if p.clear_color is not None or p.clear_depth is not None or p.target not in targets:
            targets[p.target] = Framebuffer.cleared(tuple(p.size), p.clear_color or (0.0, 0.0, 0.0, 0.0),
                                                    1.0 if p.clear_depth is None else p.clear_depth)
            if p.format == "r32f":
                targets[p.target].ids = np.zeros(tuple(p.size)[::-1], np.uint32)
        run_pass(p, targets[p.target], rendered, witness if p.target == FRAME else None)
        last_of_target = k + 1 == len(the_plan.passes) or the_plan.passes[k + 1].target != p.target
        if last_of_target and p.target not in (FRAME, IDS):
            done = targets.pop(p.target)
            rendered[p.target] = done.color
            offscreen[p.target] = Frame(done.color[::-1], fixed_to_depth(done.depth)[::-1], "cpu")
    framebuffer = targets[FRAME]
    ids = targets[IDS].ids[::-1] if IDS in targets else None
    # GL's rows start at the bottom; a Frame's row 0 is the top of the picture
    return Frame(framebuffer.color[::-1], fixed_to_depth(framebuffer.depth)[::-1], "cpu", ids, the_plan.projection,
                 offscreen or None)


def run_pass(p, framebuffer: Framebuffer, rendered: dict, witness: Witness | None = None) -> None:
    """The pass's draws in order, into ``framebuffer``; ``witness`` records what each pixel shows."""
    size = tuple(p.size)
    if p.peel is not None:
        peel(p, framebuffer, rendered, witness)
        return
    batch = None  # (visibility buffer, records) of the deferred draws not yet resolved
    first = 0
    for item in p.draws:
        if item.state.color_mask != (True, True, True, True):  # refused, never drawn as if every channel were on
            raise NotImplementedError(f"the reference writes every colour channel (glColorMask all true), "
                                      f"not {item.state.color_mask}")
        kind = item.program.fragment
        deferred = kind in ("mesh.frag", "id.frag") and not item.state.blend.enabled and (
            not item.state.depth.test or item.state.depth.write)
        if batch is not None and (not deferred or type(batch[0]) is not _buffer_kind(item)):
            resolve(batch[0], batch[1], framebuffer, witness)
            batch, first = None, 0
        if deferred:
            if batch is None:
                depth = item.state.depth
                vis = VisibilityBuffer(size, framebuffer.depth.reshape(-1), depth.func) if depth.test else PainterBuffer(size)
                batch = (vis, [])
            vis = batch[0]
            test = lambda pixel, depth_fixed, primitive, rec, frags, z: vis.depth_test(item.state.depth, pixel,
                                                                                      depth_fixed, primitive)
            fused = vis if isinstance(vis, VisibilityBuffer) else None  # the compiled kernel's depth test
            if item.program.define("ALPHA_MODE", 0) == ALPHA_IDS["mask"]:
                test = alpha_tested(test, witness)  # a cut-out: its discarded fragments stay out of the buffer
                fused = None  # every fragment goes through the alpha test first
            record = draw(gl_state(item, size), item, uniforms_of(item, rendered), first, test, fused)
            batch[1].append(record)
            first += len(record.triangles)
            if witness is not None:
                witness.drew(record)
        elif kind == "mesh.frag":
            blended_draw(item, framebuffer, rendered, witness)
        elif kind == "sky.frag":
            sky(item, framebuffer, rendered)
            if witness is not None:
                witness.evidence.kind[:], witness.evidence.lookups[:] = SKY, True
                witness.sky_drawn(item.uniforms["u_inverse_view_projection"], size, _environment_of(item))
        elif item.shape is not None:
            # a 2D shape: the seed's algorithm stands for the shape program(s) of the item
            before = framebuffer.color.reshape(-1, 4).copy() if witness is not None else None
            mask = draw_shape(item.shape, framebuffer.color, size, item.clip)
            if witness is not None:
                witness.covered_by_shape(item, mask, before, framebuffer.color.reshape(-1, 4))
        else:
            raise NotImplementedError(f"{item.label}: the reference has no twin of {kind}")
    if batch is not None:
        resolve(batch[0], batch[1], framebuffer, witness)


def _buffer_kind(item):
    return VisibilityBuffer if item.state.depth.test else PainterBuffer


def gl_state(item, size) -> GLState:
    """The reference's GL state for a mesh draw item."""
    cull = item.state.cull
    return GLState(viewport=Viewport(0, 0, *size),
                   raster=RasterState(front_face=cull.front_face, cull_enabled=cull.enabled, cull_face=cull.face,
                                      perspective_correct=bool(item.program.define("PERSPECTIVE_CORRECT", 1))),
                   depth=item.state.depth)


def uniforms_of(item, rendered: dict) -> MeshUniforms:
    """The item's MeshUniforms with its bindings' sources resolved (cube maps rendered earlier)."""
    bound = {}
    for binding in item.textures:
        source = binding.source
        if isinstance(source, RenderedCube):
            source = CubeMap(tuple(np.ascontiguousarray(rendered[name]) for name in source.targets), "scene")
        elif isinstance(source, PassInput):
            continue  # the peel's depth inputs: the A-buffer does their work
        bound[binding.unit] = (source, binding.sampler)
    return mesh_uniforms(item.program, item.uniforms, bound)


def fragments_passing(item, framebuffer: Framebuffer, rendered: dict):
    """(record, [(tri, x, y, primitive, pixel, z), ...]): a mesh draw's fragments that pass the
    depth test against the framebuffer, without writing depth."""
    size = (framebuffer.color.shape[1], framebuffer.color.shape[0])
    depth_buffer = framebuffer.depth.reshape(-1)
    passed = []

    def test(pixel, depth_fixed, primitive, record, frags, z):
        keep = depth_test_no_write(item.state.depth, depth_buffer, pixel, depth_fixed)
        passed.append((frags.triangle[keep], frags.x[keep], frags.y[keep], primitive[keep], pixel[keep], z[keep]))

    record = draw(gl_state(item, size), item, uniforms_of(item, rendered), 0, test)
    return record, passed


def blended_draw(item, framebuffer: Framebuffer, rendered: dict, witness: Witness | None = None) -> None:
    """A blended mesh draw: depth-tested against what is drawn without writing depth, shaded,
    and blended in primitive order."""
    record, passed = fragments_passing(item, framebuffer, rendered)
    if witness is not None:
        witness.drew(record)
    if not passed:
        return
    # one blend of all the draw's fragments: the rasterizer hands them over in chunks (small
    # triangles, then large ones row by row), not in primitive order, and blend() orders them
    tri, x, y, order, pixel, _ = (np.concatenate(parts) for parts in zip(*passed))
    colour = shade(record, tri, x, y)
    if witness is not None:
        witness.blending([record], tri, x, y, pixel, order, framebuffer.color)
    blend(framebuffer, pixel, order, colour, item.state.blend)
    if witness is not None:
        witness.blended(pixel, mipmapped(record), colour)


def peel(p, framebuffer: Framebuffer, rendered: dict, witness: Witness | None = None) -> None:
    """Depth peeling's result by its definition: every fragment of the pass's draws in front of
    the opaque depth, in an A-buffer, resolved nearest first to at most ``p.peel.layers``."""
    pixels, zs, orders, colors, fragments = [], [], [], [], []
    records = []
    submitted = 0
    for item in p.draws:
        record, passed = fragments_passing(item, framebuffer, rendered)
        records.append(record)
        if witness is not None:
            witness.drew(record)
        for tri, x, y, order, pixel, z in passed:
            colour = shade(record, tri, x, y)
            if witness is not None:
                witness.blended(pixel, mipmapped(record), colour)
            pixels.append(pixel)
            zs.append(z)
            orders.append(order + submitted)
            colors.append(colour)
            fragments.append((np.full(len(tri), len(records) - 1), tri, x, y))
        submitted += len(record.triangles)
    if pixels:
        before = framebuffer.color.copy() if witness is not None else None
        pixel = np.concatenate(pixels)
        kept, order = resolve_abuffer(framebuffer, pixel, np.concatenate(zs), np.concatenate(orders),
                                      np.concatenate(colors), p.peel.layers)
        if witness is not None:
            which, tri, x, y = (np.concatenate(parts)[kept] for parts in zip(*fragments))
            witness.blending(records, tri, x, y, pixel[kept], order, before, which)


def sky(item, framebuffer: Framebuffer, rendered: dict) -> None:
    """sky.frag over the full-screen triangle: every pixel, no depth test, no depth write."""
    size = (framebuffer.color.shape[1], framebuffer.color.shape[0])
    framebuffer.color.reshape(-1, 4)[:] = float_to_unorm8(
        sky_fragment_shader(item.uniforms["u_inverse_view_projection"], size, _environment_of(item)))


def _environment_of(item):
    """The cube map bound to the sky item's u_environment unit."""
    return next(b.source for b in item.textures if b.unit == int(item.uniforms["u_environment"]))
