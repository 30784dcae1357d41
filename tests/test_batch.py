"""Validation at scale: --jobs worker processes and a real Dask LocalCluster give the serial
run's results; workers that die lose nothing; --junit, --jsonl and --resume."""
from __future__ import annotations

import json
import shutil
import xml.etree.ElementTree as ET

import pytest

from conftest import SCENES, run_cli

SIZE = ("--size", "24x24")

# A sitecustomize (on PYTHONPATH for the subprocess and the workers it spawns): a scene whose
# file stem starts with "crash" kills the worker process rendering it, every time; one starting
# with "killonce" kills it the first time only (a marker file remembers); one starting with
# "raising" raises a SceneError; every scene rendered is logged. The tests' way to kill a worker
# mid-run; glpipe itself has no hook for it.
HOOK = """
import os, signal
import glpipe.batch as batch
_render_pair = batch.render_pair
def render_pair(job, scene):
    marks = os.environ["GLPIPE_TEST_MARKS"]
    with open(os.path.join(marks, "rendered.log"), "a") as log:
        log.write(job.stem + "\\n")
    with open(os.path.join(marks, "paths.log"), "a") as log:
        log.write(str(scene.path) + "\\n")
    with open(os.path.join(marks, "pids.log"), "a") as log:
        log.write(f"{job.stem} {os.getpid()}\\n")
    if job.stem.startswith("crash"):
        os.kill(os.getpid(), signal.SIGKILL)
    if job.stem.startswith("raising"):
        from glpipe.errors import SceneError
        raise SceneError(f"{job.name}: refused by the test hook")
    if job.stem.startswith("killonce"):
        marker = os.path.join(marks, job.stem)
        if not os.path.exists(marker):
            open(marker, "w").close()
            os.kill(os.getpid(), signal.SIGKILL)
    return _render_pair(job, scene)
batch.render_pair = render_pair
_expect_pixels = batch.expect_pixels
def expect_pixels(pixels):
    with open(os.path.join(os.environ["GLPIPE_TEST_MARKS"], "expect.log"), "a") as log:
        log.write(f"{os.getpid()} {pixels}\\n")
    return _expect_pixels(pixels)
batch.expect_pixels = expect_pixels
if os.environ.get("GLPIPE_TEST_LATE"):  # a scene whose stem starts with "late" loads only after a render
    import time
    import glpipe.scene as scene_module
    _load_scene = scene_module.load_scene
    def load_scene(name, *args, **kwargs):
        if os.path.basename(str(name)).startswith("late"):
            marks = os.environ["GLPIPE_TEST_MARKS"]
            deadline = time.monotonic() + 60
            while not os.path.exists(os.path.join(marks, "rendered.log")) and time.monotonic() < deadline:
                time.sleep(0.01)
            with open(os.path.join(marks, "late.log"), "a") as log:
                log.write("after a render" if os.path.exists(os.path.join(marks, "rendered.log")) else "nothing rendered")
        return _load_scene(name, *args, **kwargs)
    scene_module.load_scene = load_scene
"""


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    """Scene files in a folder of their own (with the assets they name), one of them failing."""
    folder = tmp_path_factory.mktemp("corpus")
    shutil.copytree(SCENES / "assets", folder / "assets")
    for name in ("phong_sphere", "textured_mesh", "volume_box"):
        shutil.copy(SCENES / f"{name}.toml", folder)
    (folder / "strict_torus.toml").write_text((SCENES / "blinn_torus.toml").read_text() + "\n[compare]\ndepth = 0.0\n")
    (folder / "killonce.toml").write_text((SCENES / "trefoil.toml").read_text())
    (folder / "crash.toml").write_text((SCENES / "phong_sphere.toml").read_text())
    (folder / "raising.toml").write_text((SCENES / "phong_sphere.toml").read_text())
    for pad in PADS:  # enough scenes for Dask tasks of several scenes
        (folder / f"{pad}.toml").write_text((SCENES / "phong_sphere.toml").read_text())
    return folder


NAMES = ["phong_sphere", "strict_torus", "textured_mesh", "killonce", "volume_box"]
PADS = [f"pad{k:02d}" for k in range(10)]


def hook_env(tmp_path):
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(HOOK)
    marks = tmp_path / "marks"
    marks.mkdir()
    return {"PYTHONPATH": str(hook), "GLPIPE_TEST_MARKS": str(marks)}, marks


def compare_run(corpus, out, names, *extra, env=None):
    """glpipe compare over ``names`` with every output; (CompletedProcess, out folder)."""
    out.mkdir()
    result = run_cli("compare", *(corpus / f"{n}.toml" for n in names), *SIZE, "--mode", "tolerance",
                     "--json", out / "m.json", "--junit", out / "j.xml", "--jsonl", out / "m.jsonl",
                     "--out-dir", out / "pictures", "--report", out / "report", *extra, env=env)
    return result, out


def without_seconds(path) -> dict:
    data = json.loads(path.read_text())
    for metrics in data["scenes"].values():
        metrics.pop("seconds", None)
    return data


def files(folder) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def junit_cases(path) -> list:
    root = ET.parse(path).getroot()
    return [(c.get("name"), [(e.tag, e.get("message"), e.text) for e in c]) for c in root.iter("testcase")]


@pytest.fixture(scope="module")
def serial(corpus, tmp_path_factory):
    result, out = compare_run(corpus, tmp_path_factory.mktemp("serial") / "out", NAMES)
    assert result.returncode == 1, result.stderr  # the strict torus fails
    return result, out


def assert_same_as_serial(serial, out, names=NAMES):
    result, ref = serial
    data, want = without_seconds(out / "m.json"), without_seconds(ref / "m.json")
    assert list(data["scenes"]) == list(want["scenes"])[:len(names)]
    for name in data["scenes"]:
        assert data["scenes"][name] == want["scenes"][name], name
    for folder in ("pictures", "report"):
        got, expected = files(out / folder), files(ref / folder)
        for name, data_ in got.items():
            if name != "index.html":
                assert data_ == expected[name], name


def test_jobs_give_the_serial_results_though_a_worker_is_killed(serial, corpus, tmp_path):
    env, marks = hook_env(tmp_path)
    result, out = compare_run(corpus, tmp_path / "out", NAMES, "--jobs", "2", env=env)
    assert result.returncode == serial[0].returncode == 1, result.stderr
    assert (marks / "killonce").exists()  # the worker rendering it was killed ...
    rendered = (marks / "rendered.log").read_text().split()
    assert sorted(rendered) == sorted(NAMES + ["killonce"])  # ... and the scene run again elsewhere
    assert_same_as_serial(serial, out)
    assert files(out / "report")["index.html"] == files(serial[1] / "report")["index.html"]
    assert junit_cases(out / "j.xml") == junit_cases(serial[1] / "j.xml")
    table = [l for l in result.stdout.splitlines() if not l.startswith("report:")]
    assert table == [l for l in serial[0].stdout.splitlines() if not l.startswith("report:")]  # in the given order


def test_a_scene_that_crashes_its_worker_is_that_scenes_error(corpus, tmp_path):
    env, marks = hook_env(tmp_path)
    result = run_cli("compare", corpus / "crash.toml", corpus / "phong_sphere.toml", *SIZE, "--jobs", "2",
                     "--json", tmp_path / "m.json", "--junit", tmp_path / "j.xml", env=env)
    assert result.returncode == 3, result.stderr
    assert (marks / "rendered.log").read_text().split().count("crash") == 2  # tried on two workers
    line = [l for l in result.stderr.splitlines() if "crash.toml" in l]
    assert len(line) == 1 and "died on this scene 2 times (the last: killed by signal SIGKILL)" in line[0]
    scenes = json.loads((tmp_path / "m.json").read_text())["scenes"]
    crashed, fine = scenes[str(corpus / "crash.toml")], scenes[str(corpus / "phong_sphere.toml")]
    assert crashed["passed"] is False and "SIGKILL" in crashed["error"]
    assert fine["passed"] is True and fine["max_abs"] == 0
    cases = dict(junit_cases(tmp_path / "j.xml"))
    assert cases[str(corpus / "crash.toml")][0][0] == "error" and cases[str(corpus / "phong_sphere.toml")] == []


def _jobs(corpus, names):
    from glpipe.batch import SceneJob
    from glpipe.scene import load_scene
    from glpipe.tolerances import DEFAULT

    return [SceneJob(k, name, name, DEFAULT, "tolerance", (24, 24), scene=load_scene(corpus / f"{name}.toml"))
            for k, name in enumerate(names)]


@pytest.mark.parametrize("first", ["killonce", "crash"])
def test_a_worker_that_dies_holding_two_scenes_is_blamed_for_the_first_only(first, corpus, tmp_path, monkeypatch):
    """One worker holds two scenes (the one it renders and the next): when it dies on the first,
    that one is tried again (or, dying every time, is its error after two tries) and the second,
    never started, goes back to the queue untried: each other scene is rendered exactly once."""
    from glpipe.batch import run_processes

    env, marks = hook_env(tmp_path)
    for key, value in env.items():  # the spawned workers inherit them; this process is started already
        monkeypatch.setenv(key, value)
    names = [first, "phong_sphere", "textured_mesh", "volume_box"]
    outcomes = []
    run_processes(_jobs(corpus, names), 1, outcomes.append)
    rendered = (marks / "rendered.log").read_text().split()
    assert sorted(rendered) == sorted(names + [first])  # the first twice, every other once
    assert rendered[:2] == [first, first]  # the held second scene waited for the first's retry
    by_name = {o.name: o for o in outcomes}
    assert sorted(by_name) == sorted(names)
    if first == "crash":
        assert by_name["crash"].error and "2 times" in by_name["crash"].error
    else:
        assert by_name["killonce"].error is None and by_name["killonce"].metrics["max_abs"] is not None
    assert all(by_name[n].error is None for n in names[1:])


MODULES_HOOK = """
import os, sys
import glpipe.batch as batch
_run_job = batch.run_job
def run_job(job):
    outcome = _run_job(job)
    with open(os.path.join(os.environ["GLPIPE_TEST_MARKS"], "modules.log"), "a") as log:
        log.write(f"{job.stem} {'trimesh' in sys.modules}\\n")
    return outcome
batch.run_job = run_job
"""


def test_workers_take_the_meshes_the_parent_parsed(corpus, tmp_path, monkeypatch):
    """The parent parsed the scenes' mesh files as it loaded them; its workers are handed those
    meshes (a --jobs worker as a message, a Dask task's bundle with its scene, under the paths
    it unpacked the files to), so they never import trimesh nor parse the files, and render what
    a serial run does."""
    from glpipe.batch import run_processes, run_serial

    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(MODULES_HOOK)
    marks = tmp_path / "marks"
    marks.mkdir()
    monkeypatch.setenv("PYTHONPATH", str(hook))
    monkeypatch.setenv("GLPIPE_TEST_MARKS", str(marks))
    names = ["textured_mesh", "phong_sphere", "textured_mesh"]
    jobs = _jobs(corpus, names)
    assert all(o.mesh_path is None or o.mesh_path.suffix == ".obj" for o in jobs[0].scene.objects)
    got, want = [], []
    run_processes(jobs, 2, got.append)
    run_serial(jobs, want.append)
    lines = (marks / "modules.log").read_text().split("\n")
    assert sorted(l for l in lines if l) == ["phong_sphere False", "textured_mesh False", "textured_mesh False"]
    (marks / "modules.log").unlink()
    shipped = [job.shipped() for job in jobs]
    assert shipped[0].meshes and shipped[0].bundle and not shipped[1].meshes
    run_processes(shipped, 1, got.append)  # a bundle unpacked in the worker, as on Dask
    lines = (marks / "modules.log").read_text().split("\n")
    assert sorted(l for l in lines if l) == ["phong_sphere False", "textured_mesh False", "textured_mesh False"]

    def results(outcomes):
        return sorted((o.index, {k: v for k, v in o.metrics.items() if k != "seconds"}) for o in outcomes)

    assert results(got) == results(want + want)


def test_the_workers_start_on_the_first_scenes_while_the_rest_load(corpus, tmp_path):
    """--jobs: the last scene's load waits (the test hook, up to a minute) until a worker has
    rendered a scene, which happens only if the batch hands out scenes as they load. The results
    are still those of every scene, in order."""
    env, marks = hook_env(tmp_path)
    env["GLPIPE_TEST_LATE"] = "1"
    late = tmp_path / "late.toml"
    late.write_text((corpus / "phong_sphere.toml").read_text())
    scenes = [corpus / "phong_sphere.toml", corpus / "volume_box.toml", late]
    result = run_cli("compare", *scenes, *SIZE, "--jobs", "2", "--json", tmp_path / "m.json", env=env)
    assert result.returncode in (0, 1), result.stderr
    assert (marks / "late.log").read_text() == "after a render"
    assert list(json.loads((tmp_path / "m.json").read_text())["scenes"]) == [str(p) for p in scenes]


def test_dask_tasks_go_out_while_the_scenes_still_load(corpus, monkeypatch):
    """run_dask takes its jobs as they are made: the last is made only once a worker (a thread
    of an in-process cluster, so that this test sees it) has rendered a scene of the first."""
    import logging
    import threading

    import distributed

    from glpipe import batch
    from glpipe.cpu import kernels
    from glpipe.scene import load_scene

    rendered = threading.Event()
    render_pair = batch.render_pair

    def noting(job, scene):
        rendered.set()
        return render_pair(job, scene)

    monkeypatch.setattr(batch, "render_pair", noting)
    # the tasks run in this process: what they tell the reference of the batch stays in the test
    monkeypatch.setattr(kernels, "_state", dict(kernels._state))
    names = ["phong_sphere", "volume_box", "textured_mesh"]
    waited = []

    def jobs():
        for k, name in enumerate(names):
            if k == len(names) - 1:
                waited.append(rendered.wait(60))
            yield batch.SceneJob(k, name, name, None, "tolerance", (16, 16), None, (), False,
                                 load_scene(corpus / f"{name}.toml"))

    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None,
                                  silence_logs=logging.CRITICAL) as cluster, distributed.Client(cluster) as client:
        outcomes = []
        batch.run_dask(jobs(), client, outcomes.append, local=True)
    assert waited == [True]
    assert sorted(o.index for o in outcomes) == [0, 1, 2] and all(o.error is None for o in outcomes)


@pytest.mark.parametrize("way", [["--jobs", "2"], ["--dask", "local", "--jobs", "2"]], ids=["jobs", "dask"])
def test_a_scene_that_fails_to_load_late_is_exit_2_and_nothing_is_written(corpus, tmp_path, way):
    """The workers start on the first scenes while the rest load; a scene the loader refuses,
    after them, is still exit 2 with one line naming it, and nothing is written: no --json, no
    picture, and the --jsonl file of an earlier run is left as it was (it opens only once every
    scene has loaded)."""
    env, marks = hook_env(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text((corpus / "phong_sphere.toml").read_text() + "\n[camera]\nfov_y = 400\n")
    # many scenes before it, so that the workers have some in hand when it loads
    scenes = [corpus / "phong_sphere.toml", corpus / "volume_box.toml", *(corpus / f"{pad}.toml" for pad in PADS)]
    earlier = tmp_path / "m.jsonl"
    earlier.write_text('{"scene": "an earlier run"}\n')
    result = run_cli("compare", *scenes, bad, *SIZE, *way, "--json", tmp_path / "m.json", "--jsonl", earlier,
                     "--out-dir", tmp_path / "pictures", env=env)
    assert result.returncode == 2, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "bad.toml" in result.stderr
    assert not (tmp_path / "m.json").exists() and not (tmp_path / "pictures").exists()
    assert earlier.read_text() == '{"scene": "an earlier run"}\n'
    assert "bad" not in ((marks / "rendered.log").read_text() if (marks / "rendered.log").exists() else "")


def test_dask_local_cluster_gives_the_serial_results_through_killed_and_crashed_workers(serial, corpus, tmp_path):
    """A real LocalCluster of 2 worker processes, 16 scenes, the first tasks two scenes each:
    one worker killed mid-task (its scenes are run again, one a task), one scene that kills
    every worker it reaches (that scene's error, after two deaths: the one in a task of two
    scenes counts for both, the one alone for it)."""
    env, marks = hook_env(tmp_path)
    # in the order of the tasks: [phong_sphere, killonce], [strict_torus, crash], [pad00, pad01], ...
    names = ["phong_sphere", "killonce", "strict_torus", "crash", *PADS, "textured_mesh", "volume_box"]
    result, out = compare_run(corpus, tmp_path / "out", names, "--dask", "local", "--jobs", "2", env=env)
    assert result.returncode == 3, result.stderr
    assert (marks / "killonce").exists()
    rendered = (marks / "rendered.log").read_text().split()
    assert rendered.count("crash") == 2
    # rendered in the task that died, then again alone (their task-mates' results were lost too);
    # now and then a third time: a finished task whose result a dying worker still held is
    # computed again by the scheduler until this client releases it (its result is not taken)
    assert all(rendered.count(name) >= 2 for name in ("killonce", "phong_sphere", "strict_torus"))
    assert rendered.index("strict_torus") < rendered.index("crash")  # in the task crash ended
    assert sorted(set(rendered)) == sorted(names)
    # every task rendered the bundle it carried, unpacked on the worker, not the files here
    paths = (marks / "paths.log").read_text().splitlines()
    assert len(paths) == len(rendered) and all("glpipe-assets" in p and str(corpus) not in p for p in paths)
    data = without_seconds(out / "m.json")
    assert list(data["scenes"]) == [str(corpus / f"{n}.toml") for n in names]
    crashed = data["scenes"].pop(str(corpus / "crash.toml"))
    assert crashed["passed"] is False and "died on this scene 2 times" in crashed["error"]
    pads = [data["scenes"].pop(str(corpus / f"{pad}.toml")) for pad in PADS]
    want = without_seconds(serial[1] / "m.json")["scenes"]
    assert pads == [want[str(corpus / "phong_sphere.toml")]] * len(PADS)
    data["scenes"] = {name: data["scenes"][name] for name in want}  # the serial run's order
    (out / "m.json").write_text(json.dumps(data))
    for folder in ("pictures", "report"):
        for picture in (out / folder).glob("pad*"):
            picture.unlink()
    assert_same_as_serial(serial, out)
    assert [l for l in result.stderr.splitlines() if l.startswith("glpipe:")] == \
        [f"glpipe: error: {corpus / 'crash.toml'}: {crashed['error']}"]


def test_a_python_error_in_a_dask_task_stops_the_batch_as_in_one_process(corpus, tmp_path):
    env, marks = hook_env(tmp_path)
    names = ["phong_sphere", "raising", "volume_box"]
    one, _ = compare_run(corpus, tmp_path / "one", names, env=env)
    dask, _ = compare_run(corpus, tmp_path / "dask", names, "--dask", "local", "--jobs", "2", env=env)
    assert one.returncode == dask.returncode == 2, dask.stderr
    assert one.stderr.splitlines()[-1] == dask.stderr.splitlines()[-1] == \
        f"glpipe: error: {corpus / 'raising.toml'}: refused by the test hook"


def test_dask_at_an_address_runs_on_that_cluster(serial, corpus, tmp_path):
    """--dask ADDRESS: the command is a client of a cluster it did not start (and leaves running)."""
    import logging

    import distributed

    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=logging.CRITICAL) as cluster:
        result, out = compare_run(corpus, tmp_path / "out", NAMES[:3], "--dask", cluster.scheduler_address)
        assert result.returncode == 1, result.stderr
        assert_same_as_serial(serial, out, NAMES[:3])
        with distributed.Client(cluster) as client:
            assert len(client.nthreads()) == 1  # still up, its worker too


def test_dask_without_distributed_is_a_clear_error(tmp_path):
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text("import sys\nsys.modules['distributed'] = None  # as if not installed\n")
    result = run_cli("compare", SCENES / "phong_sphere.toml", *SIZE, "--dask", "local", env={"PYTHONPATH": str(hook)})
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip() == "glpipe: error: --dask: needs dask.distributed, which is not installed: " \
                                    "pip install 'glpipe[dask]'"


def test_dask_is_imported_only_when_asked_for(tmp_path):
    code = ("import sys; from glpipe.cli import main; "
            f"code = main(['compare', {str(SCENES / 'phong_sphere.toml')!r}, {str(SCENES / 'trefoil.toml')!r}, "
            "'--size', '16x16', '--jobs', '2', "
            f"'--junit', {str(tmp_path / 'j.xml')!r}]); "
            "print(code, sorted(m for m in ('dask', 'distributed') if m in sys.modules))")
    import subprocess
    import sys

    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.stdout.splitlines()[-1] == "0 []", result.stderr


def test_a_bundle_carries_the_scene_and_its_assets(gl, corpus, tmp_path):
    """A Dask task's scene travels as bytes: it renders the same with its files gone."""
    from glpipe.batch import SceneJob, bundle_scene, run_job
    from glpipe.scene import load_scene
    from glpipe.tolerances import DEFAULT

    copy = tmp_path / "copy"
    shutil.copytree(corpus, copy)
    shutil.copytree(SCENES / "validation" / "assets", copy / "validation_assets")
    seam = (SCENES / "validation" / "cubemap_seam.toml").read_text().replace("assets/", "validation_assets/")
    (copy / "seam.toml").write_text(seam)
    outcomes = {}
    for name in ("textured_mesh", "volume_box", "seam"):
        scene = load_scene(copy / f"{name}.toml")
        bundle = bundle_scene(scene)
        assert dict(bundle.files)[bundle.scene] == (copy / f"{name}.toml").read_bytes()
        job = dict(index=0, name=name, stem=name, tolerance=DEFAULT, size=(24, 24), composite=(".png",))
        outcomes[name] = (run_job(SceneJob(**job, scene=scene)), SceneJob(**job, bundle=bundle))
    names = {name: sorted(p for p, _ in job.bundle.files) for name, (_, job) in outcomes.items()}
    assert names == {"textured_mesh": ["assets/trefoil.obj", "textured_mesh.toml"],
                     "volume_box": ["assets/cloud.npy", "volume_box.toml"],
                     "seam": ["seam.toml", "validation_assets/seam_cross.png"]}
    shutil.rmtree(copy)  # no shared file system: the bundle alone renders the scene
    for name, (local, job) in outcomes.items():
        shipped = run_job(job)
        local.metrics.pop("seconds"), shipped.metrics.pop("seconds")
        assert shipped.metrics == local.metrics and shipped.composite == local.composite, name


def test_a_worker_unpacks_and_parses_the_same_asset_bytes_once(gl, tmp_path):
    """A worker's bundles of the same files share one folder named by their content, so the
    loaders' caches (keyed by path) parse each file once; a file with other bytes is another
    folder, read anew: the changed texture renders changed, as the scene's own files do, whether
    the worker parses the scene or takes the client's Scene moved to that folder."""
    import numpy as np
    from PIL import Image

    from glpipe.batch import ASSET_FOLDERS, AssetFolders, SceneJob, bundle_scene, job_scene, run_job
    from glpipe.scene import load_scene
    from glpipe.textures import load_texture
    from glpipe.tolerances import DEFAULT

    folder = tmp_path / "suite"
    shutil.copytree(SCENES / "assets", folder / "assets")
    for name in ("bump_sphere", "bump_sphere_again"):
        shutil.copy(SCENES / "bump_sphere.toml", folder / f"{name}.toml")
    job = dict(index=0, tolerance=DEFAULT, mode="tolerance", size=(24, 24), composite=(".png",))

    def shipped(name, where=folder):
        scene = load_scene(where / f"{name}.toml")
        return scene, SceneJob(**job, name=name, stem="s", bundle=bundle_scene(scene))

    folders = AssetFolders()
    first, again = shipped("bump_sphere")[1], shipped("bump_sphere_again")[1]
    assert folders.folder(first.bundle) == folders.folder(again.bundle)  # the same bytes: one folder
    before = run_job(first)
    misses = load_texture.cache_info().misses
    assert run_job(again).composite == before.composite
    assert load_texture.cache_info().misses == misses  # its textures were parsed for the first already

    # the same relative paths, other bytes (a copy: this process's own loaders cache by path too)
    shutil.copytree(folder, tmp_path / "changed")
    bricks = tmp_path / "changed" / "assets" / "bricks.png"
    Image.fromarray(255 - np.asarray(Image.open(bricks).convert("RGB"))).save(bricks)
    scene, changed = shipped("bump_sphere", tmp_path / "changed")
    assert folders.folder(changed.bundle) != folders.folder(first.bundle)
    shipped_outcome = run_job(changed)
    local = run_job(SceneJob(**job, name="bump_sphere", stem="s", scene=scene))
    assert load_texture.cache_info().misses > misses  # the new bytes were read
    # SceneJob.shipped: the client's loaded Scene goes along, moved to where the files were unpacked
    moved = SceneJob(**job, name="bump_sphere", stem="s", scene=scene).shipped()
    texture = job_scene(moved).objects[0].material.texture
    assert texture.is_relative_to(ASSET_FOLDERS.folder(moved.bundle)) and texture.read_bytes() == bricks.read_bytes()
    moved_outcome = run_job(moved)
    assert shipped_outcome.composite == local.composite == moved_outcome.composite != before.composite
    for outcome in (shipped_outcome, local, moved_outcome):
        outcome.metrics.pop("seconds")
    assert shipped_outcome.metrics == local.metrics == moved_outcome.metrics


def test_jsonl_junit_and_resume(corpus, tmp_path):
    env, marks = hook_env(tmp_path)
    names = ["phong_sphere", "strict_torus", "volume_box"]
    first, out = compare_run(corpus, tmp_path / "first", names, env=env)
    assert first.returncode == 1
    summary = json.loads((out / "m.json").read_text())["scenes"]
    lines = [json.loads(l) for l in (out / "m.jsonl").read_text().splitlines()]
    assert [l["scene"] for l in lines] == [str(corpus / f"{n}.toml") for n in names]
    for line in lines:
        assert line["metrics"] == summary[line["scene"]] and line["stem"] == line["scene"].rsplit("/", 1)[1][:-5]
    cases = junit_cases(out / "j.xml")
    assert [c[0] for c in cases] == [str(corpus / f"{n}.toml") for n in names]
    failure = summary[str(corpus / "strict_torus.toml")]["failures"]
    assert cases[1][1] == [("failure", failure[0], "\n".join(failure))] and cases[0][1] == cases[2][1] == []
    root = ET.parse(out / "j.xml").getroot()
    assert (root.get("tests"), root.get("failures"), root.get("errors")) == ("3", "1", "0")

    # a run stopped after two scenes, the third line half written: resumed, only the rest is rendered
    stopped = tmp_path / "stopped.jsonl"
    text = (out / "m.jsonl").read_text().splitlines(keepends=True)
    stopped.write_text(text[0] + text[1] + text[2][:40])
    (marks / "rendered.log").unlink()
    again = run_cli("compare", *(corpus / f"{n}.toml" for n in names), *SIZE, "--mode", "tolerance",
                    "--resume", stopped, "--jsonl", stopped, "--json", tmp_path / "again.json", env=env)
    assert again.returncode == 1, again.stderr
    assert (marks / "rendered.log").read_text().split() == ["volume_box"]
    resumed = json.loads((tmp_path / "again.json").read_text())["scenes"]
    assert list(resumed) == list(summary)
    for name in names[:2]:  # as recorded, to their timings
        assert resumed[str(corpus / f"{name}.toml")] == summary[str(corpus / f"{name}.toml")]
    rerun = {k: v for k, v in resumed[str(corpus / "volume_box.toml")].items() if k != "seconds"}
    assert rerun == {k: v for k, v in summary[str(corpus / "volume_box.toml")].items() if k != "seconds"}
    assert [json.loads(l)["scene"] for l in stopped.read_text().splitlines()] == [l["scene"] for l in lines]
    # the same names with other options (here the size) are not the same scenes: all run again
    (marks / "rendered.log").unlink()
    other = run_cli("compare", *(corpus / f"{n}.toml" for n in names), "--size", "20x20", "--mode", "tolerance",
                    "--resume", stopped, env=env)
    assert other.returncode == 1 and sorted((marks / "rendered.log").read_text().split()) == sorted(names)


def test_resume_refuses_a_file_that_is_not_jsonl(tmp_path):
    bad = tmp_path / "bad.jsonl"
    bad.write_text("not json\n{}\n")
    result = run_cli("compare", SCENES / "phong_sphere.toml", *SIZE, "--resume", bad)
    assert result.returncode == 2 and result.stderr.startswith(f"glpipe: error: {bad}:1: expected a line of glpipe compare")


def test_a_feed_tells_the_workers_share_as_soon_as_it_is_known():
    """JobFeed.share: None while the scenes made so far are too few for the kernels to pay and
    more are coming; the share once they are enough (it can only grow), or at once where the
    jobs said their pixels beforehand (--size), and the exact share after the last."""
    from glpipe.batch import JobFeed, SceneJob
    from glpipe.cpu.kernels import AUTO_PIXELS

    side = 512  # 262144 pixels a frame
    jobs = [SceneJob(k, f"s{k}", f"s{k}", None, size=(side, side)) for k in range(2 * AUTO_PIXELS // side ** 2 + 3)]
    feed = JobFeed(iter(jobs))
    feed.pull()
    assert feed.share(2) is None  # one frame of a batch whose size is not known yet
    while feed.pixels < 2 * AUTO_PIXELS:
        feed.pull()
    assert feed.share(2) == feed.pixels // 2 >= AUTO_PIXELS
    while feed.pull():
        pass
    assert feed.done and feed.share(2) == len(jobs) * side ** 2 // 2

    class Said:  # what compare's jobs say of themselves with --size
        pixels_hint = len(jobs) * side ** 2

        def __iter__(self):
            return iter(jobs)

    told = JobFeed(Said())
    told.pull()
    assert told.share(2) == len(jobs) * side ** 2 // 2
    Said.pixels_hint = side ** 2  # at least one frame (--resume: the rest may be done): no verdict yet
    low = JobFeed(Said())
    low.pull()
    assert low.share(2) is None
    small = JobFeed(iter(jobs[:2]))
    small.pull(), small.pull(), small.pull()
    assert small.done and small.share(2) == side ** 2  # below AUTO_PIXELS: told, so held off


def test_two_scenes_go_to_two_workers_and_a_pool_is_told_each_batch(corpus, tmp_path, monkeypatch):
    """While scenes still load, no worker takes a second scene while another has none; a pool
    that runs two batches tells its workers the share of each (kernels.expect, once a batch)."""
    env, marks = hook_env(tmp_path)
    result = run_cli("compare", corpus / "phong_sphere.toml", corpus / "volume_box.toml", *SIZE, "--jobs", "2",
                     env=env)
    assert result.returncode in (0, 1), result.stderr
    pids = dict(line.split() for line in (marks / "pids.log").read_text().splitlines())
    assert len(set(pids.values())) == 2, pids

    from glpipe.batch import SceneJob, WorkerPool, run_processes
    from glpipe.scene import load_scene

    (marks / "expect.log").unlink()
    for key, value in env.items():
        monkeypatch.setenv(key, value)  # the hook in the spawned workers
    scene = load_scene(corpus / "phong_sphere.toml")
    outcomes = []
    with WorkerPool(2) as pool:
        for size in ((16, 16), (24, 24)):
            jobs = [SceneJob(k, f"s{k}", f"s{k}", None, "tolerance", size, None, (), False, scene) for k in range(2)]
            run_processes(jobs, 2, outcomes.append, pool=pool)
    told = [line.split() for line in (marks / "expect.log").read_text().splitlines()]
    assert sorted(int(pixels) for _, pixels in told) == [16 * 16, 16 * 16, 24 * 24, 24 * 24]
    assert len(outcomes) == 4


def test_a_worker_keeps_only_the_newest_meshes_it_was_handed(monkeypatch):
    """meshes.hand_over keeps the newest HANDED_OVER_MAX meshes (a long-lived Dask worker is
    handed batch after batch); load_mesh reads an older one's file anew."""
    from glpipe import meshes

    monkeypatch.setattr(meshes, "_HANDED_OVER", {})
    cube = meshes.load_mesh("box")
    keys = [("file", (), f"/nowhere/{k}.obj", "auto") for k in range(meshes.HANDED_OVER_MAX + 5)]
    meshes.hand_over({keys[0]: cube})
    meshes.hand_over({key: cube for key in keys[1:]})
    meshes.hand_over({keys[5]: cube})  # handed again: the newest
    assert len(meshes._HANDED_OVER) == meshes.HANDED_OVER_MAX
    assert all(key not in meshes._HANDED_OVER for key in keys[:5])
    assert keys[5] in meshes._HANDED_OVER and keys[-1] in meshes._HANDED_OVER
    assert list(meshes._HANDED_OVER)[-1] == keys[5]
