"""Scene variants over a grid of key values: ``glpipe sweep BASE.toml --set KEY=VALUES ...``.

The base scene's TOML data (as tomllib reads it) is copied once per combination of the values
of every ``--set``, the values put in, and the copy written back as TOML (tomli_w). A variant is
checked by the same loader as any scene file. Values:

``A:B:N``         N values evenly from A to B, both included (integers for an integer key)
``V1,V2,...``     TOML values (``flat``, ``"flat"``, ``2.5``, ``true``, ``[0, 0, 3]``); a bare
                  word is a string
Key paths are the scene's table paths: ``camera.fov_y``; ``objects[1].material.shininess``
names one object, ``objects.material.shininess`` every object of the base scene.
"""
from __future__ import annotations

import copy
import itertools
import math
import os
import re
import tomllib
from pathlib import Path

from . import keys
from .errors import GlpipeError

_STEP = re.compile(r"^([^\[\].]+)(?:\[(\d+)\])?$")
_RANGE = re.compile(r"^\s*([-+0-9.eE]+)\s*:\s*([-+0-9.eE]+)\s*:\s*(\d+)\s*$")


def parse_set(text: str) -> tuple[str, list]:
    """``KEY=VALUES`` as (key path, [values]); GlpipeError naming the option when malformed."""
    path, sep, values = text.partition("=")
    path = path.strip()
    if not sep or not path or not values.strip():
        raise GlpipeError(f"--set {text!r}: expected KEY=VALUES, e.g. camera.fov_y=20:80:7 or render.shading=flat,phong")
    _steps(path, text)
    row = _row(path, text)
    m = _RANGE.match(values)
    if m:
        try:
            low, high, count = float(m.group(1)), float(m.group(2)), int(m.group(3))
        except ValueError:
            raise GlpipeError(f"--set {text!r}: expected A:B:N with numbers A, B and a count N") from None
        if count < 1:
            raise GlpipeError(f"--set {text!r}: expected a count N >= 1 in A:B:N")
        out = [low + (high - low) * k / (count - 1) if count > 1 else low for k in range(count)]
        if row is not None and row.type == "int":
            if any(not math.isclose(v, round(v), abs_tol=1e-9) for v in out):
                raise GlpipeError(f"--set {text!r}: {path} is an integer key: expected A:B:N giving whole numbers")
            out = [int(round(v)) for v in out]
        return path, out
    return path, [_value(item.strip(), text) for item in _split(values)]


def _steps(path: str, text: str) -> list[tuple[str, int | None]]:
    steps = []
    for part in path.split("."):
        m = _STEP.match(part.strip())
        if not m:
            raise GlpipeError(f"--set {text!r}: expected a key path such as camera.fov_y or objects[1].scale, got {path!r}")
        steps.append((m.group(1), None if m.group(2) is None else int(m.group(2))))
    return steps


def _row(path: str, text: str):
    """The key's declaration, or None under a free-form table (objects.params); GlpipeError
    for a key glpipe does not know."""
    bare = re.sub(r"\[\d+\]", "", path)
    if bare in keys.KEYS:
        return keys.KEYS[bare]
    parts = bare.split(".")
    for k in range(len(parts) - 1, 0, -1):
        parent = keys.KEYS.get(".".join(parts[:k]))
        if parent is not None and parent.type == "table" and not any(p.startswith(parent.path + ".") for p in keys.KEYS):
            return None  # e.g. objects.params.radius: checked by the loader with the primitive
    raise GlpipeError(f"--set {text!r}: {bare} is not a scene key (the README's key tables list them)")


def _split(values: str) -> list[str]:
    """Split at the commas outside brackets and quotes."""
    items, depth, quote, start = [], 0, None, 0
    for k, ch in enumerate(values):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append(values[start:k])
            start = k + 1
    items.append(values[start:])
    return items


def _value(item: str, text: str):
    if not item:
        raise GlpipeError(f"--set {text!r}: an empty value between commas")
    try:
        return tomllib.loads(f"v = {item}")["v"]
    except tomllib.TOMLDecodeError:
        if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.\-]*", item):
            return item  # a bare word: a string (render.shading=flat)
        raise GlpipeError(f"--set {text!r}: {item!r} is not a TOML value (quote strings with spaces)") from None


def put(data: dict, path: str, value) -> None:
    """Set ``path`` in the TOML data (tables created as needed); a path through an array of
    tables without an index sets the key in every table of it."""
    steps = _steps(path, path)
    _put(data, steps, value, path)


def _put(table: dict, steps, value, path: str) -> None:
    (name, index), rest = steps[0], steps[1:]
    if not rest:
        if index is not None:
            raise GlpipeError(f"--set {path}: expected an index on an array of tables only, not on {name}")
        table[name] = copy.deepcopy(value)
        return
    child = table.get(name)
    if isinstance(child, list):
        if index is None:
            targets = child
        elif index < len(child):
            targets = [child[index]]
        else:
            raise GlpipeError(f"--set {path}: the base scene has {len(child)} [[{name}]] table(s), no {name}[{index}]")
        for item in targets:
            if not isinstance(item, dict):
                raise GlpipeError(f"--set {path}: {name} is not an array of tables in the base scene")
            _put(item, rest, value, path)
        if not targets:
            raise GlpipeError(f"--set {path}: the base scene has no [[{name}]] table to set it in")
        return
    if index is not None:
        raise GlpipeError(f"--set {path}: the base scene has no [[{name}]] array to index")
    if child is None:
        child = table[name] = {}
    if not isinstance(child, dict):
        raise GlpipeError(f"--set {path}: {name} is a value in the base scene, not a table")
    _put(child, rest, value, path)


def _label(value) -> str:
    if isinstance(value, float):
        text = f"{value:g}"
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, (list, tuple)):
        text = "_".join(_label(v) for v in value)
    else:
        text = str(value)
    return re.sub(r"[^A-Za-z0-9.+\-_]", "_", text)


def variants(base: dict, sets: list[tuple[str, list]], stem: str) -> list[tuple[str, dict]]:
    """(name, TOML data) of every combination of the ``sets`` values, the last --set varying
    fastest; a name is the base's stem and each key's last part with its value."""
    short = [path.rsplit(".", 1)[-1] for path, _ in sets]
    if len(set(short)) < len(short):  # two keys of the same last name: the whole paths then
        short = [re.sub(r"[\[\]]", "", path) for path, _ in sets]
    out = []
    for combination in itertools.product(*(values for _, values in sets)):
        data = copy.deepcopy(base)
        for (path, _), value in zip(sets, combination):
            put(data, path, value)
        name = "-".join([stem] + [f"{s}={_label(v)}" for s, v in zip(short, combination)])
        out.append((name, data))
    return out


def rebase_files(data: dict, base_dir: Path, out_dir: Path) -> dict:
    """A copy of the TOML data whose file keys (meshes, textures, volumes, cube maps: keys.py's
    "file", "texture" and "mesh" rows) name the same files from ``out_dir`` as they did from
    ``base_dir``; built-in names are left as they are."""
    from .environment import BUILTIN_CUBEMAPS
    from .meshes import PRIMITIVES
    from .textures import BUILTIN_TEXTURES

    builtins = {*BUILTIN_CUBEMAPS, *PRIMITIVES, *BUILTIN_TEXTURES}

    def walk(table: dict, prefix: str):
        for key, value in table.items():
            path = f"{prefix}{key}"
            if isinstance(value, dict):
                walk(value, path + ".")
            elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
                for item in value:
                    walk(item, path + ".")
            elif isinstance(value, str) and value not in builtins:
                row = keys.KEYS.get(path)
                if row is not None and row.type in ("file", "texture", "mesh"):
                    target = (base_dir / value).resolve()
                    try:
                        table[key] = Path(os.path.relpath(target, out_dir.resolve())).as_posix()
                    except ValueError:  # another drive: only an absolute path reaches it
                        table[key] = target.as_posix()

    data = copy.deepcopy(data)
    walk(data, "")
    return data


def to_toml(data: dict) -> str:
    """TOML text of scene data (tomli_w)."""
    import tomli_w

    return tomli_w.dumps(data)
