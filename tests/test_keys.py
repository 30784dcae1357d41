"""The key table (glpipe/keys.py) is what the loader does: defaults, choices, applicability, limits,
and the README's tables are generated from it."""
from __future__ import annotations

import dataclasses
import time

import pytest

from glpipe import SceneError, keys
from glpipe.scene import (Camera, Clip, Environment, Light, Lighting, Material, RenderSettings, SceneObject, Shape,
                          parse_scene)
from conftest import ROOT, run_cli

# keys a shape of each type must give, so that the other keys' defaults can be seen
SHAPE_MINIMUM = {
    "line": {"points": "[[0, 0], [4, 2]]"},
    "polyline": {"points": "[[0, 0], [4, 2], [6, 0]]"},
    "polygon": {"points": "[[0, 0], [4, 0], [0, 4]]"},
    "circle": {},
    "curve": {"expression": '"x - y"'},
    "partition": {"expression": '"x - y"'},
    "explicit": {"expression": '"x"'},
    "parametric": {"expression_x": '"t"', "expression_y": '"t"'},
}
DATACLASSES = {"render": RenderSettings, "camera": Camera, "lighting": Lighting, "lights": Light, "objects": SceneObject,
               "objects.material": Material, "environment": Environment, "clip": Clip, "shapes": Shape}


def table_text(section: str, lines: dict, kind: str | None = None) -> str:
    """TOML for one table of ``section`` holding ``lines`` (key -> TOML value)."""
    body = "".join(f"{k} = {v}\n" for k, v in lines.items())
    if section == "lights":
        return f'[[lights]]\ntype = "{kind or "point"}"\n' + body
    if section == "shapes":
        kind = kind or "line"
        given = {**SHAPE_MINIMUM[kind], **lines}
        return f'[[shapes]]\ntype = "{kind}"\n' + "".join(f"{k} = {v}\n" for k, v in given.items() if k != "type")
    if section == "objects":
        return "[[objects]]\n" + body
    if section == "objects.material":
        return "[[objects]]\n[objects.material]\n" + body
    return f"[{section}]\n" + body


def loaded(scene, section: str):
    return {"render": scene.render, "camera": scene.camera, "lighting": scene.lighting, "environment": scene.environment,
            "clip": scene.clip, "objects": scene.objects[0] if scene.objects else None,
            "objects.material": scene.objects[0].material if scene.objects else None,
            "lights": scene.lights[0], "shapes": scene.shapes[0] if scene.shapes else None}[section]


VALUE_ROWS = [r for r in keys.ROWS if r.type not in ("table", "tables")]


@pytest.mark.parametrize("row", VALUE_ROWS, ids=[r.path for r in VALUE_ROWS])
def test_row_default_is_the_dataclass_and_loader_default(row):
    cls = DATACLASSES[row.section]
    assert {f.name: f.default for f in dataclasses.fields(cls)}[row.name] == row.default
    if row.path == "lights.type":
        assert parse_scene("[[lights]]\n").lights[0].type == row.default
        return
    if row.path == "shapes.type":
        assert row.required
        with pytest.raises(SceneError, match="the key is required"):
            parse_scene("[[shapes]]\n")
        return
    kinds = (row.applies or (keys.LIGHT_TYPES if row.section == "lights" else keys.SHAPE_TYPES)) \
        if row.section in ("lights", "shapes") else (None,)
    for kind in kinds:
        if row.section == "shapes" and row.name in SHAPE_MINIMUM[kind]:
            continue  # given, to make the shape valid
        value = getattr(loaded(parse_scene(table_text(row.section, {}, kind)), row.section), row.name)
        if row.path == "objects.material.ambient":
            assert value == keys.default("objects.material.diffuse")  # k_a follows k_d
        assert value == row.default, (kind, value)


def test_named_defaults_come_from_the_table():
    # the disagreement issue 12 names: one place now
    assert Material().solid_scale == keys.default("objects.material.solid_scale") == 4.0
    assert keys.default("objects[3].material.solid_scale") == 4.0
    assert keys.row("shapes[0].radius").applies == ("circle",)


def test_rows_are_consistent():
    for row in keys.ROWS:
        assert row.type in keys.TYPE_NAMES, row.path
        assert row.doc and "\n" not in row.doc, row.path
        if row.type == "choice":
            assert row.choices and (row.default is None or row.default in row.choices), row.path
        valid = keys.LIGHT_TYPES if row.section == "lights" else keys.SHAPE_TYPES
        assert set(row.applies) <= set(valid), row.path
        assert not row.applies or row.section in ("lights", "shapes"), row.path
    # every dataclass field a file can set has a row
    for section, cls in DATACLASSES.items():
        names = {r.name for r in keys.section(section)}
        assert {f.name for f in dataclasses.fields(cls)} - {"mesh_path", "mesh_object"} <= names, section  # set by the loader


CHOICE_ROWS = [r for r in keys.ROWS if r.type == "choice"]


@pytest.mark.parametrize("row", CHOICE_ROWS, ids=[r.path for r in CHOICE_ROWS])
def test_every_choice_refuses_an_unknown_value(row):
    kind = row.applies[0] if row.applies else None
    if row.path in ("lights.type", "shapes.type"):
        text = f'[[{row.section}]]\ntype = "nonsense"\n'
    else:
        text = table_text(row.section, {row.name: '"nonsense"'}, kind)
    with pytest.raises(SceneError) as info:
        parse_scene(text, "bad.toml")
    message = str(info.value)
    assert row.name in message and "'nonsense'" in message, message
    assert all(f'"{c}"' in message for c in row.choices), message
    assert message.startswith("bad.toml:")
    # and every listed choice is accepted
    for choice in row.choices:
        if row.path in ("lights.type", "shapes.type"):
            text = table_text(row.section, {}, choice)
        else:
            text = table_text(row.section, {row.name: f'"{choice}"'}, kind)
        if row.path == "objects.material.environment":
            continue  # needs a reflective phong object; loaded by the environment scenes
        parse_scene(text, "ok.toml")


SAMPLE_VALUES = {"points": "[[1, 1], [2, 2]]", "algorithm": '"dda"', "fill": '"non-zero"', "center": "[3, 3]",
                 "radius": "5", "expression": '"x"', "method": '"distance"', "view": "[-2, -2, 2, 2]",
                 "expression_x": '"t"', "expression_y": '"t"', "t_range": "[0, 2]", "positive_color": "[1, 0, 0, 1]",
                 "negative_color": "[0, 0, 1, 1]", "position": "[1, 2, 3]", "direction": "[0, -1, 0]"}
NOT_APPLYING = [(r, kind) for r in keys.ROWS if r.applies
                for kind in (keys.LIGHT_TYPES if r.section == "lights" else keys.SHAPE_TYPES) if kind not in r.applies]


@pytest.mark.parametrize("row,kind", NOT_APPLYING, ids=[f"{r.path}-{k}" for r, k in NOT_APPLYING])
def test_a_key_that_does_not_apply_is_refused(row, kind):
    text = table_text(row.section, {}, kind) + f"{row.name} = {SAMPLE_VALUES[row.name]}\n"
    with pytest.raises(SceneError) as info:
        parse_scene(text, "bad.toml")
    message = str(info.value)
    line = text.splitlines().index(f"{row.name} = {SAMPLE_VALUES[row.name]}") + 1
    assert message.startswith(f"bad.toml:{line}: {row.section}[0].{row.name}: expected no {row.name} on a"), message
    assert f"{kind} {'light' if row.section == 'lights' else 'shape'}" in message
    assert f"(it applies to: {', '.join(row.applies)})" in message


@pytest.mark.parametrize("text,line,key,applies", [
    ('[[shapes]]\ntype = "line"\npoints = [[0, 0], [4, 4]]\nradius = 5\n', 4, "shapes[0].radius", "circle"),
    ('[[shapes]]\ntype = "line"\npoints = [[0, 0], [4, 4]]\nfill = "non-zero"\n', 4, "shapes[0].fill", "polygon"),
    ('[[lights]]\ntype = "directional"\nposition = [1, 1, 1]\n', 3, "lights[0].position", "point"),
])
def test_cli_refuses_a_key_that_does_not_apply(tmp_path, text, line, key, applies):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "x.png"
    result = run_cli("render", path, "-o", out)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr
    assert lines[0].startswith(f"glpipe: error: {path}:{line}: {key}: expected no "), lines[0]
    assert f"it applies to: {applies}" in lines[0]
    assert not out.exists()


def lights_text(count: int) -> str:
    return "".join(f'[[lights]]\ntype = "point"\nposition = [{i}, 1, 1]\n' for i in range(count))


def test_seventeen_lights_fail_at_load_naming_lights(tmp_path):
    from glpipe.lighting import MAX_LIGHTS

    assert len(parse_scene(lights_text(MAX_LIGHTS)).lights) == MAX_LIGHTS
    path = tmp_path / "bad.toml"
    path.write_text(lights_text(MAX_LIGHTS + 1))
    result = run_cli("render", path, "-o", tmp_path / "x.png")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr
    # the line of the first table past the limit
    assert f"{path}:{3 * MAX_LIGHTS + 1}: lights: expected at most {MAX_LIGHTS} lights" in lines[0], lines[0]
    assert f"got {MAX_LIGHTS + 1}" in lines[0]


def test_deep_toml_is_refused_in_one_line(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text("[render]\n\nsize = " + "[" * 5000 + "]" * 5000 + "\n")
    start = time.perf_counter()
    result = run_cli("render", path, "-o", tmp_path / "x.png")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{path}:3: invalid TOML" in lines[0] and f"{keys.MAX_TOML_DEPTH} deep" in lines[0]
    assert time.perf_counter() - start < 30


def test_toml_depth_counts_brackets_outside_strings_and_comments():
    deep = keys.MAX_TOML_DEPTH
    at_limit = "x = " + "[" * deep + "]" * deep + "\n"
    with pytest.raises(SceneError, match="unknown key"):  # nested exactly to the limit: read, then refused as a key
        parse_scene(at_limit)
    with pytest.raises(SceneError, match=f"more than {deep} deep"):
        parse_scene("x = " + "[" * (deep + 1) + "]" * (deep + 1) + "\n")
    brackets = "[" * (deep + 5)
    text = f'# {brackets}\n[[shapes]]\ntype = "curve"\nexpression = "x - y" # {brackets}\n' \
           f"[render]\nbackground = [0, 0, 0, 1]  # {brackets}\n"
    assert parse_scene(text).shapes[0].expression == "x - y"
    with pytest.raises(SceneError, match="unknown key"):
        parse_scene(f'x = "{brackets}"\ny = \'\'\'\n{brackets}\n\'\'\'\n')


def test_huge_t_range_is_refused_at_load_quickly(tmp_path):
    path = tmp_path / "curve.toml"
    path.write_text('[[shapes]]\ntype = "parametric"\nexpression_x = "cos(t)"\nexpression_y = "sin(t)"\n'
                    't_range = [0, 1e12]\n')
    start = time.perf_counter()
    result = run_cli("render", path, "-o", tmp_path / "x.png")
    assert result.returncode == 2, result.stderr
    assert time.perf_counter() - start < 30
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{path}:5: shapes[0].t_range" in lines[0] and "samples" in lines[0]


@pytest.mark.parametrize("x,y,t_range,size", [("cos(t)", "sin(t)", (0, 6.3), (64, 64)),
                                              ("t", "t^3", (-1, 1), (200, 50)),
                                              ("cos(5*t)", "sin(3*t)", (0, 30), (128, 128)),
                                              ("t", "1/t", (-1, 1), (64, 64))])
def test_sample_count_is_the_renderers(x, y, t_range, size):
    from glpipe.expressions import parse
    from glpipe.scene import _parametric_sample_count
    from glpipe.shapes import parametric_points

    fx, fy = parse(x, allowed=("t",)), parse(y, allowed=("t",))
    view = (-1.5, -1.5, 1.5, 1.5)
    expected = len(parametric_points(fx, fy, t_range, view, size))
    assert expected > 65
    assert _parametric_sample_count(fx, fy, t_range, view, size, 1 << 30) == expected
    assert _parametric_sample_count(fx, fy, t_range, view, size, expected - 1) > expected - 1


@pytest.mark.parametrize("points", ["[[0, 0], [10, nan], [5, 5]]", "[[0, 0], [inf, 1], [5, 5]]",
                                    "[[0, 0], [10, -nan], [5, 5]]"])
def test_non_finite_points_are_refused(tmp_path, points):
    path = tmp_path / "bad.toml"
    path.write_text(f'[[shapes]]\ntype = "polygon"\npoints = {points}\n')
    result = run_cli("render", path, "-o", tmp_path / "x.png")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{path}:3: shapes[0].points: expected an array of [2 finite numbers]" in lines[0]


@pytest.mark.parametrize("camera,fragment", [
    ("up = [0, 0, 1]", "not parallel"),                       # the default eye looks down -z
    ("up = [0, 0, -2.5]", "not parallel"),
    ("eye = [1, 1, 1]\ntarget = [3, 3, 3]\nup = [2, 2, 2]", "not parallel"),
    ("up = [0, 0, 0]", "non-zero"),
    ("eye = [1, 2, 3]\ntarget = [1, 2, 3]", "different from eye"),
])
def test_degenerate_cameras_are_refused(tmp_path, camera, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(f"[camera]\n{camera}\n")
    result = run_cli("render", path, "-o", tmp_path / "x.png")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0] and str(path) in lines[0]
    assert ("camera.target" if "eye" in fragment else "camera.up") in lines[0]


def test_a_slanted_up_is_fine():
    assert parse_scene("[camera]\nup = [0, 0.001, 1]\n").camera.up == (0.0, 0.001, 1.0)


@pytest.mark.parametrize("expression,fragment", [
    ("+".join(["x"] * 5000), f"at most {keys.MAX_EXPRESSION_LENGTH} characters"),
    ("+".join(["x"] * 300), f"more than {keys.MAX_EXPRESSION_DEPTH} levels"),
    ("-" * 900 + "x", f"more than {keys.MAX_EXPRESSION_DEPTH} levels"),
    ("sin(" * 150 + "x" + ")" * 150, f"more than {keys.MAX_EXPRESSION_DEPTH} levels"),
    ("x - " + "1" * 400, f"numbers of at most {keys.MAX_NUMBER_LENGTH} characters"),
    ("x - 1e999", "finite"),
])
def test_expression_limits(tmp_path, expression, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(f'[[shapes]]\ntype = "curve"\nexpression = "{expression}"\n')
    result = run_cli("render", path, "-o", tmp_path / "x.png")
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{path}:3: shapes[0].expression" in lines[0] and fragment in lines[0], lines
    assert len(lines[0]) < 300 + len(str(path))  # the expression is cut short, not echoed whole


def test_expressions_within_the_limits_still_parse():
    from glpipe.expressions import parse

    deep = "+".join(["x"] * keys.MAX_EXPRESSION_DEPTH)  # 99 additions and no other level
    assert parse(deep).evaluate(x=1.0) == keys.MAX_EXPRESSION_DEPTH
    assert parse("x - 1234567890.123456789").glsl


@pytest.mark.parametrize("text,fragment", [
    (f"[render]\nsize = [{keys.MAX_SIZE + 1}, 16]\n", f"at most {keys.MAX_SIZE} each"),
    ('[[shapes]]\ntype = "polygon"\npoints = [' + ", ".join(f"[{i}, {i * i % 7}]" for i in range(257)) + "]\n",
     f"at most {keys.MAX_POLYGON_POINTS} points for a polygon"),
    ('[[shapes]]\ntype = "polyline"\npoints = [' + ", ".join("[0, 0]" for i in range(4097)) + "]\n",
     f"at most {keys.MAX_POLYLINE_POINTS} points"),
    ('[[shapes]]\ntype = "polyline"\npoints = [' + ", ".join(f"[{30000 * (i % 2)}, 0]" for i in range(200)) + "]\n",
     "pixel steps in all"),
    ('[[shapes]]\ntype = "line"\npoints = [[0, 0], [40000, 0]]\n', "coordinates in [-32768, 32768]"),
    ('[[shapes]]\ntype = "circle"\nradius = 40000\n', "shapes[0].radius"),
    ('[[shapes]]\ntype = "circle"\ncenter = [0.5, 1]\n', "whole pixel"),
])
def test_size_and_count_limits(text, fragment):
    with pytest.raises(SceneError) as info:
        parse_scene(text, "bad.toml")
    message = str(info.value)
    assert message.startswith("bad.toml:") and fragment in message and "\n" not in message, message


def test_limits_themselves_are_accepted():
    assert parse_scene(f"[render]\nsize = [{keys.MAX_SIZE}, 1]\n").render.size == (keys.MAX_SIZE, 1)
    ring = ", ".join(f"[{100 + (i % 2)}, {i}]" for i in range(keys.MAX_POLYGON_POINTS - 1)) + ", [0, 300]"
    assert len(parse_scene(f'[[shapes]]\ntype = "polygon"\npoints = [{ring}]\n').shapes[0].points) == \
        keys.MAX_POLYGON_POINTS
    assert parse_scene('[[shapes]]\ntype = "circle"\nradius = 32768\n').shapes[0].radius == 32768


def test_readme_key_tables_are_current():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert keys.update_readme(text) == text, "README key tables are stale: run python scripts/update_readme_keys.py"
    for name in keys.SECTIONS:
        assert f"<!-- keys:{name} -->" in text
    # the generated tables do show the table's contents
    assert "| `solid_scale` | float | `4.0` | in (0, 10000) |" in text
    assert "| `radius` | integer | `1` | in [0, 32768] | circle |" in text


def test_a_stale_readme_is_detected():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    stale = text.replace("| `solid_scale` | float | `4.0` |", "| `solid_scale` | float | `1.0` |")
    assert stale != text and keys.update_readme(stale) == text
    with pytest.raises(ValueError, match="keys:clip"):
        keys.update_readme(text.replace("<!-- /keys:clip -->", ""))


def test_update_script_check_mode():
    import subprocess
    import sys

    result = subprocess.run([sys.executable, str(ROOT / "scripts" / "update_readme_keys.py"), "--check"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_markdown_table_shape():
    table = keys.markdown_table("shapes").splitlines()
    assert table[0] == "| key | type | default | allowed | applies to | meaning |"
    assert len(table) == 2 + 1 + len(keys.section("shapes"))  # header, rule, [[shapes]], one row per key
    # six cells: seven unescaped pipes
    assert all(line.replace("\\|", "").count("|") == 7 for line in table), table
    method = next(line for line in table if line.startswith("| `method`"))
    assert "\\|F\\|" in method  # pipes inside a cell escaped


def test_keys_module_imports_nothing_heavy():
    import subprocess
    import sys

    # import the module with its package's folder but without the package's __init__ (which
    # imports the whole API)
    code = ("import sys, types; p = types.ModuleType('glpipe'); p.__path__ = [sys.argv[1]]; sys.modules['glpipe'] = p; "
            "import glpipe.keys; "
            "print(' '.join(n for n in ('numpy', 'moderngl', 'PIL') if n in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code, str(ROOT / "glpipe")], capture_output=True,
                            text=True)
    assert result.returncode == 0 and result.stdout.strip() == "", result.stdout + result.stderr
