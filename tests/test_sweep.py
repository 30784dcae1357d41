"""glpipe sweep (scene variants over a grid of key values) and glpipe fuzz (seeded random scenes)."""
from __future__ import annotations

import dataclasses
import importlib.util
import json
import tomllib

import pytest

from conftest import ROOT, SCENES, run_cli
from glpipe.errors import GlpipeError
from glpipe.sweep import parse_set, put


def test_parse_set_values():
    assert parse_set("camera.fov_y=20:80:7") == ("camera.fov_y", [20.0 + 10.0 * k for k in range(7)])
    assert parse_set("camera.fov_y=30:30:1") == ("camera.fov_y", [30.0])
    assert parse_set("render.shading=flat,phong") == ("render.shading", ["flat", "phong"])
    assert parse_set('camera.eye=[0, 0, 3],[0, 1.5, 4]') == ("camera.eye", [[0, 0, 3], [0, 1.5, 4]])
    assert parse_set('objects[1].material.texture="checker",uv_grid') == \
        ("objects[1].material.texture", ["checker", "uv_grid"])
    assert parse_set("render.perspective_correct=true,false") == ("render.perspective_correct", [True, False])
    # an integer key gets whole numbers, and refuses a range that has none
    assert parse_set("objects.material.cubemap_size=8:32:4") == ("objects.material.cubemap_size", [8, 16, 24, 32])
    assert parse_set("objects.params.subdivisions=1:3:3") == ("objects.params.subdivisions", [1, 2, 3])
    for bad, words in (("camera.fovy=1,2", "not a scene key"), ("camera.fov_y", "expected KEY=VALUES"),
                       ("objects.material.cubemap_size=8:9:3", "whole numbers"), ("camera.fov_y=1,,2", "empty value"),
                       ("camera.fov_y=20:80:0", "N >= 1"), ("camera.eye=[1, 2", "not a TOML value")):
        with pytest.raises(GlpipeError, match=words):
            parse_set(bad)


def test_put_into_tables_and_arrays_of_tables():
    data = {"camera": {"eye": [0, 0, 3]}, "objects": [{"mesh": "box"}, {"mesh": "torus", "material": {"shininess": 4}}]}
    put(data, "camera.fov_y", 30.0)
    put(data, "objects.material.opacity", 0.5)  # every object
    put(data, "objects[1].material.shininess", 64.0)
    put(data, "lighting.ambient", [0.1, 0.1, 0.1])  # a table the base leaves out
    assert data == {"camera": {"eye": [0, 0, 3], "fov_y": 30.0}, "lighting": {"ambient": [0.1, 0.1, 0.1]},
                    "objects": [{"mesh": "box", "material": {"opacity": 0.5}},
                                {"mesh": "torus", "material": {"shininess": 64.0, "opacity": 0.5}}]}
    with pytest.raises(GlpipeError, match=r"has 2 \[\[objects\]\] table\(s\), no objects\[5\]"):
        put(data, "objects[5].scale", 2.0)


def test_sweep_writes_every_combination(tmp_path):
    out = tmp_path / "variants"
    result = run_cli("sweep", SCENES / "textured_mesh.toml", "--set", "camera.fov_y=20:80:7",
                     "--set", "render.shading=flat,phong", "--write", out)
    assert result.returncode == 0, result.stderr
    from glpipe.scene import load_scene

    base = load_scene(SCENES / "textured_mesh.toml")
    written = sorted(p.name for p in out.iterdir())
    expected = sorted(f"textured_mesh-fov_y={20 + 10 * k}-shading={s}.toml" for k in range(7) for s in ("flat", "phong"))
    assert written == expected
    for k in range(7):
        for shading in ("flat", "phong"):
            scene = load_scene(out / f"textured_mesh-fov_y={20 + 10 * k}-shading={shading}.toml")
            assert scene.camera.fov_y == 20 + 10 * k and scene.render.shading == shading
            # the mesh file is the base's own, named relative to the variant's folder
            assert scene.objects[0].mesh_path == base.objects[0].mesh_path
            same = dataclasses.replace(scene.objects[0], mesh=base.objects[0].mesh)  # the string differs
            assert same == base.objects[0] and scene.lights == base.lights
    data = tomllib.loads((out / "textured_mesh-fov_y=20-shading=flat.toml").read_text())
    assert not data["objects"][0]["mesh"].startswith("/")  # relative, so the two folders can move together


def test_sweep_compares_the_variants(tmp_path):
    result = run_cli("sweep", SCENES / "phong_sphere.toml", "--set", "render.shading=flat,gouraud", "--compare",
                     "--set", "camera.fov_y=22.5", "--size", "24x24", "--json", tmp_path / "m.json", "--jobs", "2",
                     "--out-dir", tmp_path / "pictures")
    assert result.returncode == 0, result.stderr
    scenes = json.loads((tmp_path / "m.json").read_text())["scenes"]
    assert list(scenes) == ["phong_sphere-shading=flat-fov_y=22.5.toml", "phong_sphere-shading=gouraud-fov_y=22.5.toml"]
    assert sorted(p.name for p in (tmp_path / "pictures").iterdir()) == [n[:-5] + ".png" for n in scenes]
    assert all(m["passed"] and m["size"] == [24, 24] for m in scenes.values())
    assert not list(SCENES.glob("phong_sphere-*"))  # nothing written beside the base


def test_sweep_refuses_bad_values_naming_the_variant(tmp_path):
    result = run_cli("sweep", SCENES / "phong_sphere.toml", "--set", "camera.fov_y=90,0", "--write", tmp_path / "v")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "phong_sphere-fov_y=0.toml" in result.stderr and "camera.fov_y" in result.stderr
    assert not (tmp_path / "v").exists() or not list((tmp_path / "v").iterdir())  # none written
    result = run_cli("sweep", SCENES / "phong_sphere.toml", "--set", "camera.fovy=1,2", "--compare")
    assert result.returncode == 2 and "camera.fovy is not a scene key" in result.stderr
    result = run_cli("sweep", SCENES / "phong_sphere.toml", "--set", "camera.fov_y=1,2")
    assert result.returncode == 2 and "expected --write DIR" in result.stderr


def _fuzz_script():
    spec = importlib.util.spec_from_file_location("fuzz_scenes", ROOT / "benchmarks" / "fuzz_scenes.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_fuzz_writes_the_scripts_scenes(tmp_path):
    """glpipe fuzz and benchmarks/fuzz_scenes.py make the same scenes for the same seed (the
    script's scene ``index`` of seed ``S`` is make_scene(S * 1_000_003 + index))."""
    result = run_cli("fuzz", "--count", "6", "--seed", "5", "--write", tmp_path)
    assert result.returncode == 0, result.stderr
    script = _fuzz_script()
    from glpipe.scene import parse_scene

    accepted = 0
    for index in range(6):
        scene, _ = script.make_scene(5 * 1_000_003 + index)
        path = tmp_path / f"fuzz_5_{index:05d}.toml"
        try:
            parse_scene(script.to_toml(scene), path)
        except GlpipeError:
            assert not path.exists()  # refused by the loader: counted, not written
            continue
        accepted += 1
        assert tomllib.loads(path.read_text()) == tomllib.loads(script.to_toml(scene))
    assert f"6 scenes (seed 5): {accepted} accepted, {6 - accepted} refused" in result.stderr
    assert (tmp_path / script.VOLUME_FILE).is_file()


def test_fuzz_compares(tmp_path):
    result = run_cli("fuzz", "--count", "3", "--seed", "2", "--compare", "--size", "24x24", "--json", tmp_path / "m.json")
    assert result.returncode in (0, 1), result.stderr
    scenes = json.loads((tmp_path / "m.json").read_text())["scenes"]
    assert scenes and list(scenes) == [f"fuzz_2_{k:05d}.toml" for k in range(3) if f"fuzz_2_{k:05d}.toml" in scenes]
    assert result.returncode == (0 if all(m["passed"] for m in scenes.values()) else 1)
