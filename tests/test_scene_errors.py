"""Every class of scene error names the file, the line, the key path and what was expected."""
from __future__ import annotations

import pytest

from glpipe import SceneError
from glpipe.scene import load_scene, parse_scene
from conftest import SCENES, run_cli

CASES = [
    # (scene text, fragments the one-line message must contain)
    ("[render]\nsize = [64, 64\n", ["bad.toml:2", "invalid TOML"]),
    ("[render]\nsise = [64, 64]\n", ["bad.toml:2", "render.sise", "unknown key", "size"]),
    ("[rendr]\nsize = [64, 64]\n", ["bad.toml:1", "rendr", "unknown key"]),
    ("[render]\nsize = [64]\n", ["bad.toml:2", "render.size", "[width, height]", "[64]"]),
    ("[render]\nsize = [64, -1]\n", ["render.size", "positive"]),
    ("[render]\nshading = \"toon\"\n", ["bad.toml:2", "render.shading", '"flat" | "gouraud" | "phong"', "'toon'"]),
    ("[render]\ncull = 3\n", ["render.cull", "integer 3"]),
    ("[render]\nbackground = [0, 0, 0]\n", ["render.background", "array of 4 finite numbers"]),
    ("[camera]\nfov_y = \"wide\"\n", ["bad.toml:2", "camera.fov_y", "finite number", "string 'wide'"]),
    ("[camera]\nnear = 5.0\nfar = 1.0\n", ["camera.far", "greater than near"]),
    ("[camera]\neye = [0, 0, 0]\ntarget = [0, 0, 0]\n", ["camera.target", "different from eye"]),
    ("[lighting]\nattenuation = \"cubic\"\n", ["lighting.attenuation", '"inverse_square"', '"seed"', '"gl"']),
    ("[[lights]]\ntype = \"spot\"\n", ["lights[0].type", '"point" | "directional"']),
    ("[[lights]]\ntype = \"point\"\n[[lights]]\ntype = \"directional\"\nposition = [1, 1, 1]\n",
     ["bad.toml:5", "lights[1].position", "no position on a directional light"]),
    ("[[lights]]\ntype = \"directional\"\ndirection = [0, 0, 0]\n", ["lights[0].direction", "non-zero"]),
    ("[[objects]]\nmesh = \"teapot\"\n", ["bad.toml:2", "objects[0].mesh", "built-in primitive", "icosphere"]),
    ("[[objects]]\nmesh = \"missing.obj\"\n", ["objects[0].mesh", "existing mesh file", "missing.obj"]),
    ("[[objects]]\nmesh = \"box\"\n[[objects]]\nmesh = \"box\"\n[objects.material]\nshininess = \"high\"\n",
     ["bad.toml:6", "objects[1].material.shininess", "finite number"]),
    ("[[objects]]\nmesh = \"box\"\n[objects.material]\nglossy = true\n", ["bad.toml:4", "objects[0].material.glossy", "unknown key"]),
    ("[[objects]]\nmesh = \"icosphere\"\nparams = { subdivisions = 99 }\n", ["objects[0].params.subdivisions", "[0, 8]"]),
    ("[[objects]]\nmesh = \"icosphere\"\nparams = { segments = 3 }\n", ["objects[0].params.segments", "unknown key", "subdivisions"]),
    ("[[objects]]\nmesh = \"box\"\nscale = [1, 0, 1]\n", ["objects[0].scale", "non-zero"]),
    ("[[objects]]\nmesh = \"box\"\ntranslate = [1, 2, \"x\"]\n", ["objects[0].translate", "3 finite numbers"]),
    ("[[objects]]\nmesh = \"triangles\"\nparams = { positions = [[0, 0, 0], [1, 0, 0]] }\n",
     ["objects[0].params.positions", "at least 3"]),
    ("[[objects]]\nmesh = \"triangles\"\nparams = { positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]], faces = [[0, 1, 5]] }\n",
     ["objects[0].params.faces", "[0, 2]"]),
    ("objects = 3\n", ["objects", "array of tables"]),
]


@pytest.mark.parametrize("text,fragments", CASES, ids=[f"case{i}" for i in range(len(CASES))])
def test_scene_error_message(tmp_path, text, fragments):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(path))
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"


def test_defaults_for_every_key():
    scene = parse_scene("")
    assert scene.render.size == (256, 256) and scene.render.shading == "phong" and scene.render.cull == "back"
    assert scene.camera.eye == (0.0, 0.0, 3.0) and scene.camera.fov_y == 45.0
    assert scene.lighting.ambient == (0.2, 0.2, 0.2) and scene.lighting.attenuation == "none"
    assert len(scene.lights) == 1 and scene.objects == ()
    assert parse_scene("lights = []").lights == ()


def test_material_ambient_defaults_to_diffuse():
    scene = parse_scene('[[objects]]\nmesh = "box"\n[objects.material]\ndiffuse = [0.1, 0.2, 0.3]\n')
    assert scene.objects[0].material.ambient == (0.1, 0.2, 0.3)


def test_every_shipped_scene_loads():
    paths = sorted(SCENES.glob("*.toml"))
    assert len(paths) >= 5
    for path in paths:
        load_scene(path)


def test_cli_scene_error_is_one_line_exit_2(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[render]\nshading = \"toon\"\n")
    out = tmp_path / "out.png"
    result = run_cli("render", path, "-o", out)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr
    assert f"{path}:2" in lines[0] and "render.shading" in lines[0]
    assert not out.exists()


def test_cli_missing_scene_file(tmp_path):
    result = run_cli("render", tmp_path / "nope.toml", "-o", tmp_path / "x.png")
    assert result.returncode == 2 and "nope.toml: scene file not found" in result.stderr
