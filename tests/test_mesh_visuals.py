"""Mesh visuals from files on both backends: vertex colours, glTF and MTL materials and their
textures, texture alpha (cut-outs, blending), the winding warning, and cube-map folder names.

Every scene here is lit by the ambient term alone (no lights, I_a = 1, an orthographic view of
a quad that fills the frame), so a pixel is the stated equation with nothing else in it:
``unorm8(clamp(k_a x vertex colour x texture colour))``, k_a = k_d unless the scene gives it.
The files are made here with trimesh; the expected colours come from the numbers put into them.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

import glpipe
from conftest import run_cli, scene_from

SIZE = 32
AMBIENT_ONLY = f"""lights = []
[render]
size = [{SIZE}, {SIZE}]
background = [0.0, 0.0, 1.0, 1.0]
cull = "none"
[camera]
projection = "orthographic"
ortho_height = 2.0
[lighting]
ambient = [1.0, 1.0, 1.0]
"""
CORNER_UVS = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)  # bottom-left first, OBJ's convention


def quad(z: float = 0.0):
    """The 2 x 2 square facing +z that fills the orthographic view, counter-clockwise."""
    import trimesh

    return trimesh.Trimesh([[-1, -1, z], [1, -1, z], [1, 1, z], [-1, 1, z]], [[0, 1, 2], [0, 2, 3]], process=False)


def image(top, bottom, size=8):
    """(size, size, 4) uint8 RGBA, the upper half ``top``, the lower half ``bottom`` (top row first)."""
    out = np.empty((size, size, 4), np.uint8)
    out[: size // 2], out[size // 2:] = top, bottom
    return out


def pil(rgba):
    from PIL import Image

    return Image.fromarray(np.asarray(rgba, np.uint8), "RGBA")


def textured_quad(rgba, material: str = "pbr", **kwargs):
    import trimesh

    q = quad()
    if material == "pbr":
        m = trimesh.visual.material.PBRMaterial(baseColorTexture=pil(rgba), **kwargs)
    else:
        m = trimesh.visual.material.SimpleMaterial(image=pil(rgba), **kwargs)
    q.visual = trimesh.visual.TextureVisuals(uv=CORNER_UVS, material=m)
    return q


def scene_with(tmp_path, mesh_file: str, material: str = "", name="scene.toml"):
    text = AMBIENT_ONLY + f'[[objects]]\nmesh = "{mesh_file}"\n'
    if material:
        text += "[objects.material]\n" + material + "\n"
    return scene_from(text, tmp_path, name)


def both(gpu, scene):
    """(GPU frame, CPU frame) of ``scene``."""
    return gpu.render(scene), glpipe.render(scene, backend="cpu")


def unorm8(x) -> np.ndarray:
    return np.rint(np.clip(np.asarray(x, np.float64), 0.0, 1.0) * 255.0)


# rows (top first) whose bilinear lookups read only texels of one half: away from the texture's
# middle and from its top and bottom edges, where the repeat wrap reads the other half
UPPER, LOWER = slice(3, 13), slice(19, 29)


def assert_close(frame, rows, expected, what):
    got = frame.color[rows, 2:30, :3].reshape(-1, 3).astype(int)
    assert np.abs(got - np.asarray(expected)).max() <= 1, (what, frame.backend, got[:2], expected)


# --- colours and textures from files -------------------------------------------------------------
def test_glb_embedded_texture_times_base_color_factor(gpu, tmp_path):
    factor = np.array([153, 255, 51, 255])  # 0.6, 1.0, 0.2: exact in trimesh's 8 bits
    top, bottom = (200, 40, 40, 255), (40, 200, 100, 255)
    textured_quad(image(top, bottom), baseColorFactor=factor).export(tmp_path / "quad.glb")
    scene = scene_with(tmp_path, "quad.glb")
    k = factor[:3] / 255  # k_a = k_d = baseColorFactor (the scene gives no diffuse)
    for frame in both(gpu, scene):
        # the image's top half on the top of the quad: the file's texture, the right way up
        assert_close(frame, UPPER, unorm8(k * np.array(top[:3]) / 255), "top half")
        assert_close(frame, LOWER, unorm8(k * np.array(bottom[:3]) / 255), "bottom half")


@pytest.mark.parametrize("suffix", [".ply", ".obj", ".glb"])
def test_vertex_colours_from_files(gpu, tmp_path, suffix):
    import trimesh

    q = quad()
    bottom, top = np.array([250, 50, 0, 255]), np.array([0, 100, 200, 255])
    q.visual = trimesh.visual.ColorVisuals(q, vertex_colors=np.array([bottom, bottom, top, top], np.uint8))
    q.export(tmp_path / f"quad{suffix}")
    scene = scene_with(tmp_path, f"quad{suffix}")
    assert scene.objects[0].load_mesh().colors is not None
    # interpolated along window y: at a pixel centre y (from the bottom) the colour is
    # bottom + (top - bottom) y / H; the file gives no material, so k_a = k_d = 0.8
    y = SIZE - (np.arange(SIZE) + 0.5)
    colour = bottom[:3] / 255 + (top[:3] - bottom[:3]) / 255 * (y / SIZE)[:, None]
    expected = unorm8(0.8 * colour)
    for frame in both(gpu, scene):
        got = frame.color[:, 1:31, :3].astype(int)
        assert np.abs(got - expected[:, None, :]).max() <= 1, (suffix, frame.backend)


def test_obj_mtl_map_kd_times_kd(gpu, tmp_path):
    kd = np.array([255, 153, 51, 255])
    top, bottom = (100, 200, 250, 255), (250, 250, 250, 255)
    textured_quad(image(top, bottom), material="simple", diffuse=kd).export(tmp_path / "quad.obj")
    assert "map_Kd" in (tmp_path / "material.mtl").read_text()
    scene = scene_with(tmp_path, "quad.obj")
    for frame in both(gpu, scene):
        assert_close(frame, UPPER, unorm8(kd[:3] / 255 * np.array(top[:3]) / 255), "map_Kd x Kd")
        assert_close(frame, LOWER, unorm8(kd[:3] / 255 * np.array(bottom[:3]) / 255), "map_Kd x Kd")


def test_obj_mtl_kd_alone(gpu, tmp_path):
    (tmp_path / "red.mtl").write_text("newmtl red\nKd 0.6 0.2 0.4\n")
    (tmp_path / "quad.obj").write_text("mtllib red.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n"
                                       "usemtl red\nf 1 2 3\nf 1 3 4\n")
    for frame in both(gpu, scene_with(tmp_path, "quad.obj")):
        assert_close(frame, slice(2, 30), unorm8([0.6, 0.2, 0.4]), "Kd")


def test_obj_without_mtl_keeps_the_defaults(gpu, tmp_path):
    # trimesh gives such a file a made-up material; it must not replace k_d = 0.8
    (tmp_path / "quad.obj").write_text("v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                                       "f 1/1 2/2 3/3\nf 1/1 3/3 4/4\n")
    scene = scene_with(tmp_path, "quad.obj")
    assert scene.objects[0].material.texture is None
    assert_close(gpu.render(scene), slice(2, 30), unorm8([0.8] * 3), "defaults")


def test_material_keys_override_the_file(gpu, tmp_path):
    factor = np.array([153, 255, 51, 255])
    top, bottom = (200, 40, 40, 255), (40, 200, 100, 255)
    textured_quad(image(top, bottom), baseColorFactor=factor).export(tmp_path / "quad.glb")
    # diffuse given: the file's texture stays, its factor goes (and k_a follows k_d)
    scene = scene_with(tmp_path, "quad.glb", "diffuse = [0.2, 0.4, 1.0]")
    for frame in both(gpu, scene):
        assert_close(frame, UPPER, unorm8(np.array([0.2, 0.4, 1.0]) * np.array(top[:3]) / 255), "diffuse key")
    # ambient given: k_a is the key, k_d the file's
    scene = scene_with(tmp_path, "quad.glb", "ambient = [1.0, 0.5, 0.5]")
    assert scene.objects[0].material.diffuse == pytest.approx(tuple(factor[:3] / 255))
    assert_close(gpu.render(scene), UPPER, unorm8(np.array([1.0, 0.5, 0.5]) * np.array(top[:3]) / 255), "ambient key")
    # texture given: the scene's image instead of the file's, still times the file's factor
    pil(np.full((4, 4, 4), (255, 255, 102, 255), np.uint8)).save(tmp_path / "yellow.png")
    scene = scene_with(tmp_path, "quad.glb", 'texture = "yellow.png"')
    for frame in both(gpu, scene):
        assert_close(frame, slice(2, 30), unorm8(factor[:3] / 255 * np.array([255, 255, 102]) / 255), "texture key")


def test_trimesh_objects_keep_their_visuals(gpu, tmp_path):
    import trimesh

    top, bottom = (200, 40, 40, 255), (40, 200, 100, 255)
    mesh = textured_quad(image(top, bottom), baseColorFactor=[255, 255, 255, 255])
    common = {"lights": [], "render": {"size": [SIZE, SIZE], "cull": "none"},
              "camera": {"projection": "orthographic", "ortho_height": 2.0}, "lighting": {"ambient": [1.0, 1.0, 1.0]}}
    for given in (mesh, trimesh.Scene(mesh)):
        scene = glpipe.Scene.from_dict({**common, "objects": [{"mesh": given}]})
        for frame in both(gpu, scene):
            assert_close(frame, UPPER, unorm8(np.array(top[:3]) / 255), type(given).__name__)
            assert_close(frame, LOWER, unorm8(np.array(bottom[:3]) / 255), type(given).__name__)
    coloured = quad()
    coloured.visual = trimesh.visual.ColorVisuals(coloured, vertex_colors=np.tile([51, 102, 255, 255], (4, 1)).astype(np.uint8))
    scene = glpipe.Scene.from_dict({**common, "objects": [{"mesh": coloured, "material": {"diffuse": [1.0, 1.0, 1.0]}}]})
    for frame in both(gpu, scene):
        assert_close(frame, slice(2, 30), [51, 102, 255], "vertex colours of a Trimesh")


# --- texture alpha ---------------------------------------------------------------------------------
def cutout(tmp_path, name="grass.png"):
    """A cut-out: the upper half fully transparent white, the lower half opaque green."""
    pil(image((255, 255, 255, 0), (40, 200, 100, 255))).save(tmp_path / name)
    return name


BEHIND = """
[[objects]]
mesh = "plane"
rotate = [90.0, 0.0, 0.0]
translate = [0.0, 0.0, -0.5]
[objects.material]
diffuse = [1.0, 0.0, 0.0]
"""


def test_cutout_at_opacity_one_is_cut_out(gpu, tmp_path):
    name = cutout(tmp_path)
    text = AMBIENT_ONLY + f'[[objects]]\nmesh = "plane"\nrotate = [90.0, 0.0, 0.0]\n[objects.material]\n' \
                          f'diffuse = [1.0, 1.0, 1.0]\ntexture = "{name}"\n' + BEHIND
    scene = scene_from(text, tmp_path)
    assert not scene.objects[0].material.transparent  # an alpha test, not blending: drawn with the opaque ones
    for frame in both(gpu, scene):
        # through the holes: the red plane behind, at its own depth; below: the opaque green
        assert_close(frame, UPPER, [255, 0, 0], "hole")
        assert_close(frame, LOWER, [40, 200, 100], "grass")
        assert (frame.color[LOWER, 2:30, 3] == 255).all()
        behind_z = frame.depth[UPPER, 2:30]
        front_z = frame.depth[LOWER, 2:30]
        assert behind_z.min() > front_z.max()
    # opaque: the alpha is ignored, the white of the holes shows (the "white box")
    opaque = scene_from(text.replace(f'texture = "{name}"', f'texture = "{name}"\nalpha_mode = "opaque"'), tmp_path, "b.toml")
    for frame in both(gpu, opaque):
        assert_close(frame, UPPER, [255, 255, 255], "opaque")
        assert (frame.color[UPPER, 2:30, 3] == 255).all()


def test_alpha_blend_and_cutoff_keys(gpu, tmp_path):
    half = np.array([200, 100, 50, 128])
    pil(image(half, (0, 0, 0, 51))).save(tmp_path / "half.png")
    base = AMBIENT_ONLY + '[[objects]]\nmesh = "plane"\nrotate = [90.0, 0.0, 0.0]\n[objects.material]\n' \
                          'diffuse = [1.0, 1.0, 1.0]\ntexture = "half.png"\n'
    # blend at opacity 1: C = a C_src + (1 - a) C_dst over the blue background, a = 128/255
    scene = scene_from(base + 'alpha_mode = "blend"\n', tmp_path)
    assert scene.objects[0].material.transparent
    a = half[3] / 255
    expected = unorm8(a * half[:3] / 255 + (1 - a) * np.array([0.0, 0.0, 1.0]))
    for frame in both(gpu, scene):
        got = frame.color[UPPER, 2:30, :3].reshape(-1, 3).astype(int)
        assert np.abs(got - expected).max() <= 2, frame.backend
    # mask with a cutoff of 0.6: alpha 128/255 is below it, so the upper half is discarded too
    scene = scene_from(base + 'alpha_mode = "mask"\nalpha_cutoff = 0.6\n', tmp_path, "m.toml")
    for frame in both(gpu, scene):
        assert_close(frame, slice(2, 30), [0, 0, 255], "all discarded")
        assert (frame.depth == 1.0).all()
    # and 0.1: both halves are kept (alpha 128/255 and 51/255), written opaque
    scene = scene_from(base + 'alpha_mode = "mask"\nalpha_cutoff = 0.1\n', tmp_path, "k.toml")
    for frame in both(gpu, scene):
        assert_close(frame, UPPER, half[:3], "kept")
        assert (frame.color[2:30, 2:30, 3] == 255).all()


@pytest.mark.parametrize("mode,cutoff,upper", [("MASK", 0.3, "kept"), ("MASK", 0.6, "discarded"),
                                               ("BLEND", None, "blended"), ("OPAQUE", None, "opaque")])
def test_gltf_alpha_mode(gpu, tmp_path, mode, cutoff, upper):
    rgba = np.array([250, 150, 50, 102])  # alpha 0.4
    kwargs = {"alphaMode": mode, "baseColorFactor": [255, 255, 255, 255]}
    if cutoff is not None:
        kwargs["alphaCutoff"] = cutoff
    textured_quad(image(rgba, (0, 0, 0, 255)), **kwargs).export(tmp_path / "quad.glb")
    scene = scene_with(tmp_path, "quad.glb")
    assert scene.objects[0].material.alpha_mode == mode.lower()
    a = rgba[3] / 255
    expected = {"kept": rgba[:3], "discarded": [0, 0, 255], "opaque": rgba[:3],
                "blended": unorm8(a * rgba[:3] / 255 + (1 - a) * np.array([0.0, 0.0, 1.0]))}[upper]
    for frame in both(gpu, scene):
        got = frame.color[UPPER, 2:30, :3].reshape(-1, 3).astype(int)
        assert np.abs(got - np.asarray(expected)).max() <= 2, (mode, frame.backend)
    # the scene's key overrides the file's mode
    scene = scene_with(tmp_path, "quad.glb", 'alpha_mode = "opaque"', "o.toml")
    assert_close(gpu.render(scene), UPPER, rgba[:3], "key over file")


# --- winding ---------------------------------------------------------------------------------------
def mesh_warnings(path, **keys) -> list[str]:
    from glpipe.errors import GlpipeWarning
    from glpipe.meshes import load_mesh_file

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_mesh_file(path, **keys)
    return [str(w.message) for w in caught if issubclass(w.category, GlpipeWarning)]


def test_clockwise_mesh_warns_naming_the_file(gpu, tmp_path):
    import trimesh

    box = trimesh.creation.box()
    box.export(tmp_path / "box.ply")
    inside_out = trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False)
    inside_out.export(tmp_path / "bunny.ply")
    assert mesh_warnings(tmp_path / "box.ply") == []
    found = mesh_warnings(tmp_path / "bunny.ply")
    assert len(found) == 1 and str(tmp_path / "bunny.ply") in found[0] and "clockwise" in found[0]
    assert "\n" not in found[0]
    assert mesh_warnings(tmp_path / "bunny.ply", winding="keep") == []
    # winding = "reverse" turns it round: the same picture as the correct box (culling on)
    view = ('[render]\nsize = [32, 32]\n[camera]\neye = [2.0, 1.5, 3.0]\n'
            '[[lights]]\ntype = "directional"\ndirection = [-1.0, -2.0, -3.0]\n')
    right = scene_from(view + '[[objects]]\nmesh = "box.ply"\n', tmp_path, "right.toml")
    turned = scene_from(view + '[[objects]]\nmesh = "bunny.ply"\nwinding = "reverse"\n', tmp_path, "turned.toml")
    a, b = gpu.render(right), gpu.render(turned)
    assert a.coverage.sum() > 100 and np.array_equal(a.coverage, b.coverage)
    assert np.abs(a.color.astype(int) - b.color).max() <= 1


def test_open_clockwise_mesh_warns(tmp_path):
    import trimesh

    # a bunny's kind of mesh: open (a sphere with its base cut away), no normals in the file
    sphere = trimesh.creation.icosphere(2)
    bowl = trimesh.Trimesh(sphere.vertices, sphere.faces[sphere.triangles_center[:, 1] > -0.6], process=False)
    bowl.export(tmp_path / "open.ply")
    trimesh.Trimesh(bowl.vertices, bowl.faces[:, ::-1], process=False).export(tmp_path / "bunny.ply")
    assert mesh_warnings(tmp_path / "open.ply") == []
    found = mesh_warnings(tmp_path / "bunny.ply")
    assert len(found) == 1 and "most of its faces are wound clockwise" in found[0]


def test_normals_against_the_winding_warn():
    import trimesh

    from glpipe.errors import GlpipeWarning
    from glpipe.meshes import mesh_from_object

    # an open quad wound clockwise seen from +z, its own normals pointing to +z
    cw = trimesh.Trimesh([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [[0, 2, 1], [0, 3, 2]],
                         vertex_normals=np.tile([0.0, 0.0, 1.0], (4, 1)), process=False)
    with pytest.warns(GlpipeWarning, match="objects.0..mesh: its faces are wound against its vertex normals"):
        mesh_from_object(cw, "scene.toml:3: objects[0].mesh")
    ccw = trimesh.Trimesh(cw.vertices, cw.faces[:, ::-1], vertex_normals=cw.vertex_normals, process=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error", GlpipeWarning)
        mesh = mesh_from_object(ccw, "objects[0].mesh")
    assert np.allclose(mesh.normals, [0, 0, 1])


def test_correct_meshes_do_not_warn(tmp_path):
    import trimesh

    for name, mesh in (("sphere.obj", trimesh.creation.icosphere(2)), ("torus.glb", trimesh.creation.torus(1.0, 0.3)),
                       ("cyl.stl", trimesh.creation.cylinder(0.5, 1.0)), ("quad.ply", quad())):
        mesh.export(tmp_path / name)
        assert mesh_warnings(tmp_path / name) == [], name


def test_winding_warning_is_one_line_on_the_cli(tmp_path):
    import trimesh

    box = trimesh.creation.box()
    trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False).export(tmp_path / "bunny.ply")
    (tmp_path / "s.toml").write_text('[render]\nsize = [16, 16]\n[[objects]]\nmesh = "bunny.ply"\n')
    done = run_cli("render", tmp_path / "s.toml", "-o", tmp_path / "out.png", "--backend", "cpu")
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stderr.splitlines() if "bunny.ply" in line]
    assert len(lines) == 1 and lines[0].startswith("glpipe: warning: ") and "winding" in lines[0]


def test_winding_reverse_turns_a_primitive_round(tmp_path):
    plain = scene_from('[[objects]]\nmesh = "box"\n', tmp_path, "a.toml").objects[0].load_mesh()
    turned = scene_from('[[objects]]\nmesh = "box"\nwinding = "reverse"\n', tmp_path, "b.toml").objects[0].load_mesh()
    assert np.array_equal(turned.faces, plain.faces[:, ::-1]) and np.array_equal(turned.normals, -plain.normals)


# --- cube-map folders ------------------------------------------------------------------------------
NAMINGS = {"glpipe": ("px", "nx", "py", "ny", "pz", "nz"),
           "three.js": ("posx", "negx", "posy", "negy", "posz", "negz"),
           "LearnOpenGL": ("right", "left", "top", "bottom", "front", "back")}


@pytest.mark.parametrize("naming,suffix", [("glpipe", ".png"), ("three.js", ".jpg"), ("LearnOpenGL", ".bmp"),
                                           ("LearnOpenGL", ".tga")])
def test_cubemap_folder_namings(tmp_path, naming, suffix):
    from glpipe.environment import load_cubemap

    folder = tmp_path / "sky"
    folder.mkdir()
    colours = [(255, 0, 0), (0, 255, 255), (0, 255, 0), (255, 0, 255), (0, 0, 255), (255, 255, 0)]  # +X .. -Z
    for name, colour in zip(NAMINGS[naming], colours):
        from PIL import Image

        Image.new("RGB", (8, 8), colour).save(folder / f"{name.upper() if naming == 'LearnOpenGL' else name}{suffix}")
    cube = load_cubemap(folder)
    for face, colour in zip(cube.faces, colours):
        # each face in GL's order +X, -X, +Y, -Y, +Z, -Z (JPEG within its loss)
        assert np.abs(face[..., :3].astype(int) - colour).max() <= 3, naming


def test_cubemap_folder_missing_faces_lists_every_name(tmp_path):
    from PIL import Image

    folder = tmp_path / "sky"
    folder.mkdir()
    for name in ("right", "left", "top"):
        Image.new("RGB", (4, 4)).save(folder / f"{name}.png")
    (tmp_path / "s.toml").write_text('[environment]\ncubemap = "sky"\n')
    with pytest.raises(glpipe.SceneError) as caught:
        glpipe.load_scene(tmp_path / "s.toml")
    message = str(caught.value)
    assert "\n" not in message and "environment.cubemap" in message and "faces bottom, front, back missing" in message
    for naming in NAMINGS.values():
        assert all(name in message for name in naming)
    done = run_cli("render", tmp_path / "s.toml", "-o", tmp_path / "out.png")
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1 and "posx" in done.stderr


# --- both backends under compare's spec mode -------------------------------------------------------
def test_visual_scenes_agree_in_spec_mode(tmp_path):
    import trimesh

    textured_quad(image((200, 40, 40, 255), (40, 200, 100, 255)), baseColorFactor=[153, 255, 51, 255]).export(
        tmp_path / "quad.glb")
    q = quad()
    q.visual = trimesh.visual.ColorVisuals(q, vertex_colors=np.array([[250, 50, 0, 255]] * 2 + [[0, 100, 200, 255]] * 2,
                                                                      np.uint8))
    q.export(tmp_path / "colours.ply")
    name = cutout(tmp_path)
    lit = AMBIENT_ONLY.replace("lights = []\n", "") + '[[lights]]\ntype = "directional"\ndirection = [-1.0, -1.0, -2.0]\n'
    lit = lit.replace('projection = "orthographic"\northo_height = 2.0', 'eye = [0.6, 0.4, 3.0]')
    files = {"glb.toml": lit + '[[objects]]\nmesh = "quad.glb"\n',
             "ply.toml": lit + '[[objects]]\nmesh = "colours.ply"\nshading = "gouraud"\n',
             "cutout.toml": lit + f'[[objects]]\nmesh = "plane"\nrotate = [80.0, 0.0, 0.0]\n[objects.material]\n'
                                  f'texture = "{name}"\n' + BEHIND}
    for file, text in files.items():
        (tmp_path / file).write_text(text)
    done = run_cli("compare", *(tmp_path / f for f in files))
    assert done.returncode == 0, done.stdout + done.stderr


def test_spec_mode_catches_alpha_test_bugs(gpu, tmp_path):
    """The alpha test's latitude (a fragment whose alpha may reach the cutoff) accepts softpipe's
    cut-out edges, and still fails a GPU that ignores the alpha test or moves its cutoff."""
    import dataclasses

    from glpipe import plan as planning
    from glpipe.constants import ALPHA_IDS
    from test_spec import mutated, spec_result

    name = cutout(tmp_path)
    text = AMBIENT_ONLY.replace("size = [32, 32]", "size = [64, 64]") + \
        f'[[objects]]\nmesh = "plane"\nrotate = [90.0, 0.0, 0.0]\n[objects.material]\ntexture = "{name}"\n' + BEHIND
    the_plan = planning.plan(scene_from(text, tmp_path))
    assert spec_result(gpu, the_plan).passed

    def program(draw, **defines):
        if draw.program.define("ALPHA_MODE") != ALPHA_IDS["mask"]:
            return draw
        return dataclasses.replace(draw, program=dataclasses.replace(
            draw.program, defines=tuple((k, defines.get(k, v)) for k, v in draw.program.defines)))

    def cutoff(draw, value):
        if draw.program.define("ALPHA_MODE") != ALPHA_IDS["mask"]:
            return draw
        return dataclasses.replace(draw, uniforms={**draw.uniforms, "u_alpha_cutoff": np.float32(value)})

    for bug, change in (("no alpha test", lambda d: program(d, ALPHA_MODE=ALPHA_IDS["opaque"])),
                        ("cutoff 0.3", lambda d: cutoff(d, 0.3)), ("cutoff 0.7", lambda d: cutoff(d, 0.7))):
        result = spec_result(gpu, the_plan, mutated(the_plan, change))
        assert not result.passed, bug
