"""README.md's code blocks run, so that the README cannot drift from the code.

Python blocks run in order in one namespace, in a temporary folder with the few files they name
(a shader, a photo) and the placeholders they use (``positions``, ``toml_text``); the one block
that lists the 2D algorithms' signatures is compiled and each function it names must exist.
Shell lines that call glpipe are parsed by glpipe's own argument parser; TOML blocks load as
scenes, or (the catalogue of [[shapes]] keys, the playground's channels.toml) at least parse and
name only declared keys. The pytest plugin's example runs under pytest in a temporary project.
"""
from __future__ import annotations

import ast
import re
import shlex
import tomllib

import numpy as np
import pytest

from conftest import ROOT, SCENES
from test_pytest_plugin import INNER, warm_glpipe  # noqa: F401  (warm_glpipe: a fixture)

pytest_plugins = ["pytester"]

README = (ROOT / "README.md").read_text()
BLOCKS = [(m.group(1), m.group(2), README.count("\n", 0, m.start()) + 1)
          for m in re.finditer(r"^```(\w*)\n(.*?)^```", README, re.S | re.M)]


def blocks(language: str) -> list[tuple[str, int]]:
    return [(text, line) for lang, text, line in BLOCKS if lang == language]


def test_the_readme_has_the_blocks_this_test_reads():
    assert len(blocks("python")) >= 7 and len(blocks("toml")) >= 6 and len(blocks("sh")) >= 5


def _signature_list(text: str) -> bool:
    return "from glpipe.cpu import lines" in text


def _plugin_example(text: str) -> bool:
    return "render_regression" in text


@pytest.fixture
def readme_folder(tmp_path, monkeypatch):
    """The files the README's Python blocks name, in a folder of their own."""
    from glpipe.frame import write_png

    monkeypatch.chdir(tmp_path)
    (tmp_path / "wave.frag").write_text(
        "uniform float u_speed;\n"
        "void mainImage(out vec4 fragColor, in vec2 fragCoord) {\n"
        "    fragColor = vec4(fragCoord / iResolution.xy, 0.5 + 0.5 * sin(iTime * u_speed), 1.0);\n}\n")
    write_png(tmp_path / "photo.png", np.full((8, 8, 4), 180, np.uint8))
    (tmp_path / "assets").mkdir()
    return tmp_path


def test_python_blocks_run(readme_folder, gl):
    import glpipe

    toml_text = (SCENES / "phong_sphere.toml").read_text()
    namespace = {"__name__": "readme", "toml_text": toml_text,
                 "positions": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "faces": [[0, 1, 2]]}
    ran = 0
    for text, line in blocks("python"):
        if _signature_list(text) or _plugin_example(text):
            continue
        try:
            exec(compile(text, f"README.md:{line}", "exec"), namespace)
        except Exception as exc:  # the block's line in README.md, and what went wrong
            pytest.fail(f"README.md:{line}: the Python block fails: {type(exc).__name__}: {exc}")
        ran += 1
        if "result.images" in text and "spec=" not in text:
            result = namespace["result"]
            # the compare snippet's shape claims: (k,) indices of the differing pixels, (k,) errors
            k = result.images["differs"].shape
            assert len(k) == 1 and result.images["error"].shape == k, "README's images['error'] claim"
            assert namespace["picture"].ndim == 3 and namespace["picture"].shape[2] == 3
    assert ran >= 5
    # what the API block promises about the frame it renders and the scene file text
    assert isinstance(namespace["frame"], glpipe.Frame) and namespace["frame"].ids is not None
    assert glpipe.Scene.from_dict(tomllib.loads(namespace["text"])) == namespace["seen"]
    assert (readme_folder / "out.png").exists() and (readme_folder / "depth.npy").exists()


def test_the_signature_list_names_functions_that_exist():
    import importlib

    (text, line), = [(t, n) for t, n in blocks("python") if _signature_list(t)]
    tree = ast.parse(text)
    modules = {alias.asname or alias.name: f"{node.module}.{alias.name}" for node in ast.walk(tree)
               if isinstance(node, ast.ImportFrom) for alias in node.names}
    named = {(n.value.id, n.attr) for n in ast.walk(tree) if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name)}
    checked = 0
    for module, attr in named:
        if module in modules and modules[module].startswith("glpipe.cpu."):
            assert hasattr(importlib.import_module(modules[module]), attr), f"README.md:{line}: {module}.{attr}"
            checked += 1
    assert checked >= 15


def test_the_plugin_example_runs_under_pytest(pytester, warm_glpipe):
    (text, line), = [(t, n) for t, n in blocks("python") if _plugin_example(t)]
    pytester.makepyfile(test_readme_example=text)
    pytester.chdir()
    first = pytester.runpytest(*INNER)
    first.assert_outcomes(failed=1)
    first.stdout.fnmatch_lines(["*no approved image*test_my_scene.png*"])
    second = pytester.runpytest(*INNER)  # the second check's image is written now
    second.assert_outcomes(failed=1)
    second.stdout.fnmatch_lines(["*no approved image*small.png*"])
    pytester.runpytest(*INNER).assert_outcomes(passed=1)


def _shell_commands():
    for text, line in blocks("sh"):
        for k, raw in enumerate(text.splitlines()):
            command = raw.split("  #")[0].strip()
            if command:
                yield command, line + 1 + k


SHELL = list(_shell_commands())


@pytest.mark.parametrize("command,line", SHELL, ids=[f"line{n}" for _, n in SHELL])
def test_shell_lines_name_what_exists(command, line):
    from glpipe.cli import _parser

    words = shlex.split(command)
    while re.fullmatch(r"[A-Z_]+=\S*", words[0]):  # environment variables before the command
        words = words[1:]
    if words[0] == "glpipe":
        try:
            _parser().parse_args(words[1:])
        except SystemExit as exc:
            pytest.fail(f"README.md:{line}: glpipe's parser refuses {command!r} (exit {exc.code})")
        # the repository's own files it names exist (scenes/..., baselines/...)
        for word in words:
            if word.split("/")[0] in ("scenes", "baselines", "examples"):
                assert list(ROOT.glob(word)), f"README.md:{line}: {word} names nothing in the repository"
    elif words[0] == "make":
        assert re.search(rf"^{re.escape(words[1])}:", (ROOT / "Makefile").read_text(), re.M), f"README.md:{line}"
    elif words[0].endswith("python"):
        script = words[1] if words[1] != "-m" else None
        if script is None:
            assert words[2] == "pytest" and all((ROOT / w).exists() for w in words[3:] if not w.startswith("-"))
            assert _pytest_options_exist(w for w in words[3:] if w.startswith("--"))
        else:
            assert (ROOT / script).is_file(), f"README.md:{line}: {script}"
    else:
        pytest.fail(f"README.md:{line}: a shell line this test does not know how to check: {command!r}")


def _pytest_options_exist(options) -> bool:
    conftest = (ROOT / "tests" / "conftest.py").read_text()
    return all(f'"{option.split("=")[0]}"' in conftest for option in options)


def _declared(data: dict, prefix: str = "") -> list[str]:
    """Key paths of ``data`` that glpipe.keys does not declare (params and [compare] aside)."""
    from glpipe import keys
    from glpipe.tolerances import KEYS as TOLERANCES

    unknown = []
    for key, value in data.items():
        path = f"{prefix}.{key}" if prefix else key
        if path == "compare":
            unknown += [f"compare.{k}" for k in value if k not in TOLERANCES]
            continue
        if path.endswith(".params"):
            continue
        if path not in keys.KEYS and not any(k.startswith(path + ".") for k in keys.KEYS):
            unknown.append(path)
        tables = value if isinstance(value, list) and all(isinstance(v, dict) for v in value) else [value]
        for table in tables:
            if isinstance(table, dict):
                unknown += _declared(table, path)
    return unknown


@pytest.mark.parametrize("text,line", blocks("toml"), ids=[f"line{n}" for _, n in blocks("toml")])
def test_toml_blocks_load(text, line):
    data = tomllib.loads(text)
    if "Image" in data:  # the playground's channels.toml
        return
    assert _declared(data) == [], f"README.md:{line}"
    if "shapes" in data:  # a catalogue of every shape's keys at once: declared is what it can promise
        return
    import glpipe

    # relative files resolve from the shipped scenes' folder (scenes/assets/...)
    scene = glpipe.parse_scene(text, SCENES / "readme.toml")
    assert scene == glpipe.Scene.from_dict(data, base=SCENES)
