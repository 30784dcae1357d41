"""Spec mode's reference: the CPU executor's picture of a scene, given what the implementation
under test rendered offscreen, with the evidence the verdict needs.

A mirror with ``environment = "scene"`` samples six faces rendered earlier in the same plan. Each
backend rendering and sampling its own faces would compare two reflections of two slightly
different pictures (every edge pixel of a face spreads across the mirror), which is no bound of
the spec. So, as the CTS tests one stage given another's output, the faces are judged on their
own (each a picture of the plan's passes for it), and the frame is judged as the reference draws
it sampling the faces the implementation drew.
"""
from __future__ import annotations

from .frame import Frame


def spec_reference(scene_or_plan, tested: Frame, subpixel_bits: int):
    """(reference Frame, spec) for ``compare(reference, tested, spec=spec)``.

    ``scene_or_plan``: a glpipe.Scene or a glpipe.plan.Plan; ``tested``: the Frame of the
    implementation under test (its ``offscreen`` faces, where it has them, are the reference's
    inputs); ``subpixel_bits``: that implementation's GL_SUBPIXEL_BITS.
    """
    from .cpu.pipeline import execute
    from .plan import Plan, plan
    from .spec import Evidence, verdict

    the_plan = scene_or_plan if isinstance(scene_or_plan, Plan) else plan(scene_or_plan)
    drawn = tested.offscreen or {}
    inputs, faces = {}, {}
    for target in the_plan.offscreen:
        if target not in drawn:
            continue  # a plain image under test: the reference renders its own faces
        face_plan = the_plan.target_plan(target)
        evidence = Evidence(tuple(face_plan.size))
        faces[target] = verdict(execute(face_plan, evidence), drawn[target], evidence, subpixel_bits)
        inputs[target] = drawn[target].color
    evidence = Evidence(tuple(the_plan.size))
    reference = execute(the_plan, evidence, inputs)
    return reference, (evidence, subpixel_bits, faces)


def subpixel_bits(gl: str | None = None) -> int:
    """GL_SUBPIXEL_BITS of the GPU backend's context (4, the spec's minimum, where unknown)."""
    from .gpu.renderer import get_renderer

    return int(get_renderer(gl).context.ctx.info.get("GL_SUBPIXEL_BITS") or 4)
