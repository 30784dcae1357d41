"""Seeded random scenes from every key glpipe/keys.py declares, each rendered on the GPU and the
CPU and compared as ``glpipe compare`` does; failures grouped by root cause.

A scene is built from the key rows: every row of a table is given (or left out) with a random
value inside its declared range or choices, objects from the built-in primitives, textures and
cube maps, random lights, and shapes of every type with the keys that apply to them. Sizes are
small (48x40 to 96x72) so a scene takes well under a second on the CPU. Each scene is checked
with its own tolerance (glpipe.tolerances.DEFAULT plus the scene's [compare] table: shapes get
``radius = 1``, as the shipped shape scenes, because the seed's line and circle algorithms and
GL's line rule differ by a pixel).

A finding is a comparison beyond tolerance, an exception, or a warning printed while rendering
or comparing. A failing scene is reduced (parts removed one at a time while it still fails the
same way) so that what is left names the cause; findings are grouped by (what failed, the
features the reduced scene keeps) and printed as a table. ``--keep DIR`` writes each failing
scene, and its reduced form, as TOML that ``glpipe compare`` reproduces.

    .venv/bin/python benchmarks/fuzz_scenes.py --count 1000 --seed 1 --jobs 2 --json fuzz.json --keep fuzz-failures
"""
from __future__ import annotations

import argparse
import json
import os
import re
import signal
import sys
import time
import traceback
import warnings
from collections import Counter, defaultdict
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from glpipe import keys  # noqa: E402  (the standard library only: cheap in the parent)

# the generator lives in the package, shared with `glpipe fuzz`
from glpipe.fuzz import VOLUME_FILE, _value, _write_volume, make_scene, to_toml  # noqa: E402

# --- one scene in a worker ---------------------------------------------------------------------------

_FOLDER: Path | None = None


def _init(folder: str):
    global _FOLDER
    _FOLDER = Path(folder)
    os.environ.setdefault("GLPIPE_WORKERS", "1")


class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout("scene took longer than the time limit")


def _where(exc: BaseException) -> str:
    """file:line of the innermost frame inside glpipe (or the innermost at all)."""
    frames = traceback.extract_tb(exc.__traceback__)
    inside = [f for f in frames if "/glpipe/" in f.filename.replace(os.sep, "/")]
    f = (inside or frames or [None])[-1]
    if f is None:
        return "?"
    path = f.filename.replace(os.sep, "/")
    path = path[path.rfind("/glpipe/") + 1:] if "/glpipe/" in path else Path(path).name
    return f"{path}:{f.lineno}"


def _short(text: str, n: int = 140) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= n else text[:n - 3] + "..."


MODE_VARIABLE = "GLPIPE_FUZZ_MODE"  # how the worker processes learn --mode


def check(text: str, name: str, limit: float = 120.0) -> dict:
    """Render one scene's TOML both ways and compare it with its own tolerance: a dict with
    ``status`` "pass" | "fail" | "error" | "refused", the failed metrics, warnings and times."""
    import numpy as np  # noqa: F401

    from glpipe.compare import compare
    from glpipe.errors import SceneError
    from glpipe.render import render
    from glpipe.scene import parse_scene
    from glpipe.tolerances import DEFAULT

    out = {"name": name, "status": "pass", "metrics": [], "failures": [], "warnings": [], "seconds": {}}
    path = _FOLDER / f"{name}.toml"
    try:
        scene = parse_scene(text, path)
    except SceneError as exc:
        out.update(status="refused", error=_short(str(exc).replace(str(path), name)))
        return out
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(int(limit))
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            t0 = time.perf_counter()
            gpu = render(scene, backend="gpu")
            t1 = time.perf_counter()
            spec = None
            if os.environ.get(MODE_VARIABLE, "spec") == "spec":
                # the verdict `glpipe compare` gives by default: the spec's latitudes, pixel by pixel
                from glpipe.validate import spec_reference, subpixel_bits

                cpu, spec = spec_reference(scene, gpu, subpixel_bits())
            else:
                cpu = render(scene, backend="cpu")
            t2 = time.perf_counter()
            result = compare(cpu, gpu, DEFAULT.replace(**dict(scene.compare)), spec=spec)
            t3 = time.perf_counter()
        out["seconds"] = {"gpu": t1 - t0, "cpu": t2 - t1, "compare": t3 - t2}
        for w in caught:
            where = w.filename.replace(os.sep, "/")
            where = where[where.rfind("/glpipe/") + 1:] if "/glpipe/" in where else Path(where).name
            out["warnings"].append(f"{w.category.__name__} at {where}:{w.lineno}: {_short(w.message, 80)}")
        if not result.passed:
            out["status"] = "fail"
            out["failures"] = list(result.failures)
            out["metrics"] = _failed_metrics(result.failures)
            m = result.metrics()
            out["values"] = {k: m.get(k) for k in ("max_abs", "pixels_over_tol", "coverage_mismatch", "depth_max_abs")}
    except SceneError as exc:
        # bad input the loader let through: refused only when drawn, without the line it is on
        out.update(status="error", error=f"SceneError at render, {_where(exc)}: {_short(re.sub(r'^.*?[.]toml:? ', '', str(exc)), 100)}")
    except _Timeout as exc:
        out.update(status="error", error=f"Timeout at {_where(exc)}: {exc}")
    except Exception as exc:  # noqa: BLE001  every exception is a finding
        out.update(status="error", error=f"{type(exc).__name__} at {_where(exc)}: {_short(exc, 100)}")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return out


def _failed_metrics(failures) -> list[str]:
    names = []
    for f in failures:
        for pattern, name in (("pixels differ by more", "pixels_over_tol"), ("a pixel differs by", "max_abs"),
                              ("covered in one image", "coverage"), ("depth differs", "depth"), ("FLIP", "flip")):
            if pattern in f:
                names.append(name)
    return names or ["other"]


def _finding(res: dict) -> bool:
    return res["status"] in ("fail", "error") or bool(res["warnings"])


def _kind(res: dict) -> tuple:
    """What a finding is, for the reduction: it must stay the same kind while parts are removed."""
    if res["status"] == "error":
        return ("error", res["error"].split(":")[0])
    if res["status"] == "fail":
        return ("fail", res["metrics"][0])
    if res["warnings"]:
        return ("warning", res["warnings"][0])
    return (res["status"],)


def _parts(scene: dict) -> list[tuple]:
    """Every part of a scene that can be removed, as paths: list items first (from the last, so
    that removing one leaves the earlier paths valid), then tables, then keys."""
    items = [(name, k) for name in ("shapes", "objects", "lights") for k in reversed(range(len(scene.get(name, []))))]
    tables = [(name,) for name in ("environment", "clip", "lighting", "camera") if name in scene]
    fields = []
    for name, value in scene.items():
        for k, item in (enumerate(value) if isinstance(value, list) else [(None, value)]):
            if not isinstance(item, dict):
                continue
            for key, v in item.items():
                if (name, key) in (("render", "size"), ("shapes", "type"), ("compare", "radius")):
                    continue
                fields.append((name, k, key))
                if isinstance(v, dict):
                    fields += [(name, k, key, sub) for sub in v]
    return items + tables + fields


def _without(scene: dict, path: tuple):
    """A copy of ``scene`` without the part at ``path`` (None when it is no longer there)."""
    s = json.loads(json.dumps(scene))
    try:
        if len(path) == 1:
            del s[path[0]]
        elif len(path) == 2:
            del s[path[0]][path[1]]
            if not s[path[0]]:
                del s[path[0]]
        else:
            name, k, key, *sub = path
            target = s[name] if k is None else s[name][k]
            if sub:
                del target[key][sub[0]]
            else:
                del target[key]
    except (KeyError, IndexError, TypeError):
        return None
    return s


def reduce_scene(scene: dict, res: dict, name: str, budget: int = 60) -> tuple[dict, dict, int]:
    """Remove parts one at a time while the scene keeps failing the same way (at most ``budget``
    renders); returns (reduced scene, its result, renders spent)."""
    want = _kind(res)
    spent = 0
    changed = True
    while changed and spent < budget:
        changed = False
        for path in _parts(scene):
            if spent >= budget:
                break
            candidate = _without(scene, path)
            if candidate is None:
                continue
            spent += 1
            r = check(to_toml(candidate), f"{name}-reduce")
            if _finding(r) and _kind(r) == want:
                scene, res, changed = candidate, r, True
    return scene, res, spent


def features(scene: dict) -> list[str]:
    """The scene's features, coarse enough to be shared: which shape types and tables it has,
    which choices it makes and which keys it sets."""
    out = set()
    for name, value in scene.items():
        if name == "compare":
            continue
        items = value if isinstance(value, list) else [value]
        if isinstance(value, list) and not value:
            out.add(f"{name}=[]")
        for item in items:
            if not isinstance(item, dict):
                continue
            prefix = name
            if name == "shapes":
                prefix = f"shapes({item.get('type')})"
            if name == "objects" and "mesh" not in item:
                out.add(f"objects.mesh={keys.default('objects.mesh')}")
            for key, v in item.items():
                if name == "render" and key == "size":
                    continue
                if isinstance(v, dict):
                    for sub, sv in v.items():
                        out.add(_feature(f"{prefix}.{key}.{sub}", f"{name}.{key}.{sub}", sv))
                    if not v:
                        out.add(f"{prefix}.{key}")
                else:
                    out.add(_feature(f"{prefix}.{key}", f"{name}.{key}", v))
    return sorted(out)


def _feature(label: str, path: str, v) -> str:
    row = keys.KEYS.get(path)
    if row is not None and (row.type == "choice" or row.type == "bool"):
        return f"{label}={_value(v).strip(chr(34))}"
    if label.endswith(".mesh"):
        return f"{label}={v}"
    if path == "shapes.expression":
        return f"{label}={re.sub(r'-?[0-9.]+', 'c', str(v))}"
    return label


def signature(res: dict, reduced: dict) -> str:
    if res["status"] == "error":
        what = res["error"]
        what = re.sub(r"-?\d+(\.\d+)?(e-?\d+)?", "N", what.split(": ", 1)[0]) + ": " + re.sub(r"-?\d+(\.\d+)?(e[-+]?\d+)?", "N", what.split(": ", 1)[-1])
    elif res["status"] == "fail":
        what = "fail " + "+".join(sorted(set(res["metrics"])))
    else:
        what = re.sub(r"\b\d+\.\d+\b", "N", res["warnings"][0])
    return f"{what} | {' '.join(features(reduced)) or '(defaults)'}"


# --- the run ---------------------------------------------------------------------------------------------


def _affine(scene: dict) -> bool:
    return scene.get("render", {}).get("perspective_correct") is False


def _perspective(scene: dict) -> dict:
    s = json.loads(json.dumps(scene))
    del s["render"]["perspective_correct"]
    return s


# Deviations of the implementation that its baseline already names, with evidence: (reason, does
# the failing scene use the feature, the same scene without it). A failure is explained by one
# when the scene uses the feature and passes without it.
KNOWN_DEVIATIONS = [
    ("Mesa's clipper: noperspective varyings at clipped vertices are not linear in window space "
     "(baselines/mesa-22.3-*.txt, validation/affine_floor_crop and affine_near_eye)", _affine, _perspective),
]


def explain(scene: dict, res: dict, name: str) -> str | None:
    """The known deviation that explains a failing scene, or None."""
    if res["status"] != "fail":
        return None
    for reason, uses, without in KNOWN_DEVIATIONS:
        if uses(scene) and check(to_toml(without(scene)), f"{name}-explain")["status"] == "pass":
            return reason
    return None


def _one(args: tuple) -> dict:
    index, seed, reduce_budget = args
    scene, edges = make_scene(seed * 1_000_003 + index)
    name = f"fuzz_{seed}_{index:05d}"
    res = check(to_toml(scene), name)
    res.update(index=index, edges=edges, features=features(scene))
    if _finding(res) and not res["warnings"]:
        res["explained"] = explain(scene, res, name)
    if _finding(res) and reduce_budget:
        reduced, rres, spent = reduce_scene(scene, res, name, reduce_budget)
        res.update(reduced=reduced, reduced_result={k: rres.get(k) for k in ("status", "failures", "warnings", "error")},
                   reduce_renders=spent, signature=signature(rres, reduced))
    elif _finding(res):
        res.update(signature=signature(res, scene))
    res["scene"] = scene
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=300)
    ap.add_argument("--mode", choices=("spec", "tolerance"), default="spec",
                    help="the verdict: spec (compare's default) or the scenes' tolerances")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", help="write every scene's result here")
    ap.add_argument("--keep", help="write each failing scene (and its reduced form) here as TOML")
    ap.add_argument("--reduce", type=int, default=60, help="renders spent reducing one failing scene (0: none)")
    args = ap.parse_args(argv)
    os.environ[MODE_VARIABLE] = args.mode  # the workers (forked or spawned) inherit it

    import tempfile

    work = Path(tempfile.mkdtemp(prefix="glpipe-fuzz-"))
    _write_volume(work)
    t0 = time.perf_counter()
    jobs = [(i, args.seed, args.reduce) for i in range(args.count)]
    results = []
    ctx = get_context("spawn")  # a fresh GL context per worker, none inherited
    with ProcessPoolExecutor(max_workers=max(1, args.jobs), mp_context=ctx, initializer=_init,
                             initargs=(str(work),)) as pool:
        for k, res in enumerate(pool.map(_one, jobs, chunksize=4), 1):
            results.append(res)
            if k % 50 == 0 or k == len(jobs):
                bad = sum(_finding(r) for r in results)
                print(f"  {k}/{len(jobs)} scenes, {bad} findings, {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    elapsed = time.perf_counter() - t0

    status = Counter(r["status"] for r in results)
    findings = [r for r in results if _finding(r)]
    groups: dict[str, list] = defaultdict(list)
    for r in findings:
        groups[r["signature"]].append(r)
    refused: dict[str, list] = defaultdict(list)
    for r in results:
        if r["status"] == "refused":
            refused[re.sub(r"fuzz_\d+_\d+:\d+: ", "", re.sub(r"got .*", "got ...", r["error"]))].append(r)

    explained = [r for r in findings if r.get("explained")]
    print(f"{len(results)} scenes in {elapsed:.0f} s (seed {args.seed}, {args.jobs} jobs): "
          f"{status['pass']} pass, {status['fail']} fail ({len(explained)} explained by a known deviation, "
          f"{len(findings) - len(explained)} unexplained findings), {status['error']} error, "
          f"{status['refused']} refused at load, {sum(bool(r['warnings']) for r in results)} with warnings")
    if groups:
        print(f"\n{'count':>5}  {'scenes':<24}  root-cause signature (what failed | features of the reduced scene)")
        for sig, rs in sorted(groups.items(), key=lambda kv: -len(kv[1])):
            names = ", ".join(str(r["index"]) for r in rs[:4]) + (" ..." if len(rs) > 4 else "")
            print(f"{len(rs):>5}  {names:<24}  {sig}")
            for reason in sorted({r["explained"] for r in rs if r.get("explained")}):
                print(f"{'':>5}  {'':<24}  explained: {reason}")
    if refused:
        print("\nrefused at load (the loader's rules; not findings):")
        for msg, rs in sorted(refused.items(), key=lambda kv: -len(kv[1])):
            print(f"{len(rs):>5}  {_short(msg, 150)}")
    all_warnings = Counter(w for r in results for w in r["warnings"])
    if all_warnings:
        print("\nwarnings printed while rendering or comparing:")
        for w, n in all_warnings.most_common():
            print(f"{n:>5}  {w}")

    if args.keep:
        keep = Path(args.keep)
        keep.mkdir(parents=True, exist_ok=True)
        if any(VOLUME_FILE in json.dumps(r["scene"]) for r in findings):
            _write_volume(keep)
        for r in findings:
            name = f"fuzz_{args.seed}_{r['index']:05d}"
            why = r.get("error") or "; ".join(r["failures"]) or r["warnings"][0]
            (keep / f"{name}.toml").write_text(to_toml(r["scene"], f"glpipe fuzz seed {args.seed} scene {r['index']}: {why}"))
            if "reduced" in r:
                (keep / f"{name}.reduced.toml").write_text(to_toml(r["reduced"], f"reduced: {r['signature']}"))
        print(f"\n{len(findings)} failing scenes written to {keep}/ (glpipe compare {keep}/NAME.toml)")
    if args.json:
        Path(args.json).write_text(json.dumps({"seed": args.seed, "count": args.count, "seconds": elapsed,
                                               "status": status, "groups": {k: [r["index"] for r in v] for k, v in groups.items()},
                                               "scenes": results}, indent=1, default=str))
    return 1 if len(findings) > len(explained) else 0


if __name__ == "__main__":
    sys.exit(main())
