"""One scene's comparison as a job, and the three ways ``glpipe compare`` runs a list of them.

``run_job(job)`` renders a scene with both backends, compares the renders and encodes the
pictures asked for; it returns a :class:`SceneOutcome` (metrics and picture bytes), and the
caller writes the files. Serial runs, worker processes (``--jobs``) and a Dask cluster
(``--dask``) all run that same function on the same jobs, so their results are the same by
construction; only where it runs differs:

``run_serial``     in this process, the comparison and pictures of one scene on a second thread
                   while the next scene renders (the way compare has always worked)
``run_processes``  N spawned worker processes, each with its own GL context (a context does not
                   survive ``fork()``); one scene at a time per worker, so a worker that dies is
                   known to have died on that scene
``run_dask``       a ``dask.distributed`` cluster (``"local"`` starts a LocalCluster); the scene
                   file and its assets travel with the task as bytes (:class:`SceneBundle`)

Nothing is lost: a scene whose worker dies is run again on another worker; a scene on which
workers die ``ATTEMPTS`` times is that scene's error (:func:`crashed_outcome`), and the batch
goes on. A Python exception inside a job stops the batch as it does in a serial run: the
error of the first such scene (in the given order) is raised in the caller.
"""
from __future__ import annotations

import hashlib
import json
import os
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

from .errors import GlpipeError

# how many workers may die on one scene before it counts as that scene's error
ATTEMPTS = 2


@dataclass(frozen=True)
class SceneBundle:
    """A scene file and the files it refers to, as bytes, so a worker needs no shared file system.

    scene : the scene file's path relative to the bundle's root
    files : (relative path, contents) of the scene file and every asset (meshes, textures,
            volumes, the faces of a cube-map folder)
    """

    scene: str
    files: tuple[tuple[str, bytes], ...]

    def unpack(self, folder) -> Path:
        """Write the files under ``folder``; returns the scene file's path there."""
        folder = Path(folder)
        for relative, data in self.files:
            target = folder / relative
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
        return folder / self.scene


@dataclass(frozen=True)
class SceneJob:
    """One scene to compare and what to draw of it.

    index      its place in the batch (results are reported in this order)
    name       the scene as given (a path or a shipped scene's name); stem: its files' stem
    scene      the loaded Scene (serial and worker processes), or None with ``bundle`` (Dask)
    composite  the image suffixes (".png", ".jpg", ...) the composite is encoded as
    thumbs     whether the report's thumbnails are encoded too
    text       the scene's TOML when it is no file (a sweep's variant), else None
    """

    index: int
    name: str
    stem: str
    tolerance: Any
    mode: str = "spec"
    size: tuple[int, int] | None = None
    gl: str | None = None
    composite: tuple[str, ...] = ()
    thumbs: bool = False
    scene: Any = None
    bundle: SceneBundle | None = None
    text: bytes | None = None

    def shipped(self) -> "SceneJob":
        """This job with its scene as a bundle of bytes, for a worker without this file system."""
        import dataclasses

        if self.bundle is not None:
            return self
        return dataclasses.replace(self, scene=None, text=None, bundle=bundle_scene(self.scene, self.text))


@dataclass
class SceneOutcome:
    """What a job gives back: ``metrics`` (Comparison.metrics() and "seconds"), the encoded
    composite by suffix and the thumbnails by file name; ``error`` is set (and ``metrics``
    says failed) when no comparison could be made because workers died on the scene."""

    index: int
    name: str
    stem: str
    metrics: dict
    composite: dict[str, bytes] = field(default_factory=dict)
    thumbs: dict[str, bytes] = field(default_factory=dict)
    error: str | None = None


@dataclass
class Rendered:
    """The two renders of a scene, spec mode's evidence, and how long each took (seconds)."""

    gpu: Any
    cpu: Any
    spec: Any
    seconds: dict


# ---------------------------------------------------------------------------------------------
# The job


def job_scene(job: SceneJob, folder=None):
    """The job's Scene at its render size; a bundle is unpacked into ``folder`` first."""
    scene = job.scene
    if scene is None:
        from .scene import load_scene

        scene = load_scene(job.bundle.unpack(folder))
    return scene.with_size(job.size) if job.size else scene


def render_pair(job: SceneJob, scene) -> Rendered:
    """Render ``scene`` on the GPU and with the CPU reference (spec mode: with its evidence)."""
    from .render import render

    t0 = time.perf_counter()
    gpu = render(scene, backend="gpu", gl=job.gl)
    t1 = time.perf_counter()
    spec = None
    if job.mode == "spec":
        cpu, spec = reference_with_evidence(scene, job.gl, gpu)
    else:
        cpu = render(scene, backend="cpu")
    return Rendered(gpu, cpu, spec, {"gpu": t1 - t0, "cpu": time.perf_counter() - t1})


def reference_with_evidence(scene, gl, tested):
    """The CPU render of ``scene`` with what spec mode needs to judge ``tested`` (the GPU's
    Frame): (Frame, (Evidence, subpixel bits, face verdicts)); glpipe.validate.spec_reference."""
    from .validate import spec_reference, subpixel_bits

    return spec_reference(scene, tested, subpixel_bits(gl))


def finish(job: SceneJob, rendered: Rendered) -> SceneOutcome:
    """Compare the renders and encode the pictures the job asks for."""
    from .compare import compare
    from .frame import IMAGE_FORMATS, encode_image

    t0 = time.perf_counter()
    result = compare(rendered.cpu, rendered.gpu, job.tolerance, spec=rendered.spec)
    metrics = result.metrics()
    metrics["seconds"] = {**rendered.seconds, "compare": time.perf_counter() - t0}
    outcome = SceneOutcome(job.index, job.name, job.stem, metrics)
    t1 = time.perf_counter()
    if job.composite or job.thumbs:
        from .report import composite_image, panels, thumb_names, thumb_pictures

        items = panels(result)
        if job.composite:
            picture = composite_image(result, job.stem, items)
            for suffix in job.composite:
                outcome.composite[suffix] = encode_image(picture, suffix if suffix in IMAGE_FORMATS else ".png")
        if job.thumbs:
            for name, picture in zip(thumb_names(job.stem), thumb_pictures(items)):
                outcome.thumbs[name] = encode_image(picture, ".png")
    metrics["seconds"]["pictures"] = time.perf_counter() - t1
    return outcome


def run_job(job: SceneJob) -> SceneOutcome:
    """The whole job in the calling thread: what a worker process or a Dask task runs."""
    if job.bundle is None:
        return finish(job, render_pair(job, job_scene(job)))
    import tempfile

    with tempfile.TemporaryDirectory(prefix="glpipe-task-") as folder:
        scene = job_scene(job, folder)
        # the assets are read while rendering (textures, meshes): the folder lives until then
        rendered = render_pair(job, scene)
    return finish(job, rendered)


def crashed_outcome(job: SceneJob, how: str) -> SceneOutcome:
    """The outcome of a scene on which workers died as often as allowed: failed, with ``how``."""
    from .compare import Comparison

    message = f"no result: the worker process died on this scene {how}"
    metrics = {k: None for k in Comparison.METRIC_KEYS}
    metrics.update(passed=False, failures=[message], error=message, seconds={})
    return SceneOutcome(job.index, job.name, job.stem, metrics, error=message)


# ---------------------------------------------------------------------------------------------
# Scene files and their assets, as bytes


def scene_assets(scene) -> list[Path]:
    """Every file a loaded Scene refers to (meshes, textures, volumes, cube maps), absolute;
    a cube-map folder is given as its face files, a glTF or OBJ mesh with the files it names."""
    import dataclasses

    found: list[Path] = []

    def walk(value):
        if isinstance(value, Path):
            found.append(value)
        elif dataclasses.is_dataclass(value) and not isinstance(value, type):
            for f in dataclasses.fields(value):
                if f.name != "path":
                    walk(getattr(value, f.name))
        elif isinstance(value, (tuple, list)):
            for v in value:
                walk(v)

    walk(scene)
    files: dict[Path, None] = {}
    for path in found:
        path = Path(path).resolve()
        if path.is_dir():
            files.update((p, None) for p in sorted(path.iterdir()) if p.is_file())
        elif path.is_file():
            files[path] = None
            files.update((p, None) for p in _mesh_companions(path))
    return list(files)


def _mesh_companions(path: Path) -> list[Path]:
    """The files a glTF (buffers, images) or an OBJ (material libraries) names beside itself."""
    names: list[str] = []
    suffix = path.suffix.lower()
    try:
        if suffix == ".gltf":
            data = json.loads(path.read_text(encoding="utf-8"))
            names = [item.get("uri", "") for key in ("buffers", "images") for item in data.get(key, [])]
        elif suffix == ".obj":
            for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
                if line.startswith("mtllib "):
                    names.append(line[7:].strip())
    except (OSError, ValueError, AttributeError):
        return []
    out = []
    for name in names:
        if name and not name.startswith("data:"):
            candidate = (path.parent / name).resolve()
            if candidate.is_file():
                out.append(candidate)
    return out


def bundle_scene(scene, text: bytes | None = None) -> SceneBundle:
    """The scene file (``text``, or the file at ``scene.path``) with its assets, under the
    folder all of them share."""
    path = Path(scene.path).resolve()
    if text is None:
        text = path.read_bytes()
    assets = scene_assets(scene)
    root = Path(os.path.commonpath([path.parent, *(p.parent for p in assets)]))
    files = [(path.relative_to(root).as_posix(), text)]
    files += [(p.relative_to(root).as_posix(), p.read_bytes()) for p in assets if p != path]
    return SceneBundle(path.relative_to(root).as_posix(), tuple(files))


def job_key(job: SceneJob) -> str:
    """What a resumed run matches on: the scene file's bytes and every option that changes
    its result (mode, size, GL kind, tolerance)."""
    text = job.text if job.text is not None else Path(job.scene.path).read_bytes()
    settings = json.dumps([job.mode, job.size, job.gl, job.tolerance.__dict__], sort_keys=True, default=str)
    return hashlib.sha256(text + b"\0" + settings.encode()).hexdigest()[:32]


# ---------------------------------------------------------------------------------------------
# Serial


def run_serial(jobs: Iterable[SceneJob], on_result: Callable[[SceneOutcome], None]) -> None:
    """Each scene rendered in this thread; its comparison and pictures on a second thread while
    the next one renders. At most one finished render waits, so memory stays bounded."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="glpipe-finish") as worker:
        pending: deque = deque()
        for job in jobs:
            rendered = render_pair(job, job_scene(job))
            while len(pending) >= 2 or (pending and pending[0].done()):
                on_result(pending.popleft().result())
            pending.append(worker.submit(finish, job, rendered))
        while pending:
            on_result(pending.popleft().result())


# ---------------------------------------------------------------------------------------------
# Worker processes


class _RemoteTraceback(Exception):
    """The traceback of an exception raised in a worker process, chained as its cause."""

    def __init__(self, text: str):
        super().__init__(text)
        self.text = text

    def __str__(self):
        return self.text


def _worker_main(conn, environment: dict) -> None:
    """A worker process: take a job, send back ("ok", outcome) or ("error", exception, traceback
    text), until told to stop (None) or the parent goes away."""
    import pickle
    import signal
    import traceback

    for key, value in environment.items():
        os.environ.setdefault(key, value)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it ends the workers
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        try:
            message = ("ok", run_job(job))
        except Exception as exc:  # sent to the parent, which raises it as a serial run would
            text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
            try:
                pickle.dumps(exc)
            except Exception:  # noqa: BLE001  an exception that cannot travel: its text does
                exc = RuntimeError(f"{type(exc).__name__}: {exc}")
            message = ("error", exc, text)
        try:
            conn.send(message)
        except (EOFError, OSError):
            return


def worker_environment(workers: int) -> dict:
    """Variables for N workers sharing the cores: the CPU reference's threads and OpenMP's (FLIP's)
    divided among them (a variable the user set is kept). OpenMP threads spin while they wait:
    two processes each with a thread per core run FLIP three to four times slower."""
    share = str(max(1, (os.cpu_count() or 1) // max(1, workers)))
    return {"GLPIPE_THREADS": share, "OMP_NUM_THREADS": share}


def _died(process) -> str:
    import signal

    code = process.exitcode
    if code is not None and code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


class _Worker:
    def __init__(self, context, environment):
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_worker_main, args=(child, environment), daemon=True,
                                       name="glpipe-worker")
        self.process.start()
        child.close()
        self.job: SceneJob | None = None

    def give(self, job: SceneJob) -> bool:
        try:
            self.conn.send(job)
        except (OSError, EOFError):
            return False  # it died; its sentinel says so next
        self.job = job
        return True

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except (OSError, EOFError):
            pass

    def close(self, wait: float) -> None:
        self.process.join(wait)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()


def run_processes(jobs: Iterable[SceneJob], workers: int, on_result: Callable[[SceneOutcome], None],
                  attempts: int = ATTEMPTS) -> None:
    """The jobs on ``workers`` spawned processes, one scene at a time each; ``on_result`` is
    called in this thread as each scene finishes (in the order they finish)."""
    import multiprocessing
    from multiprocessing.connection import wait

    queue = deque(jobs)
    if not queue:
        return
    context = multiprocessing.get_context("spawn")  # a fresh GL context per worker, none inherited
    environment = worker_environment(workers)
    tries: dict[int, int] = {}
    errors: dict[int, BaseException] = {}
    pool = [_Worker(context, environment) for _ in range(min(workers, len(queue)))]

    lost = 0  # workers found dead while idle (before they were given a scene)

    def fill() -> None:
        """Give every idle worker a scene; one found dead while idle is replaced."""
        nonlocal lost
        for worker in list(pool):
            if not queue or errors:
                return
            if worker.job is not None:
                continue
            job = queue.popleft()
            if worker.give(job):
                continue
            queue.appendleft(job)
            pool.remove(worker)
            worker.close(0)
            lost += 1
            if lost > 4 * workers:  # they die as they start: no scene is to blame
                raise GlpipeError(f"--jobs: worker processes exit as they start ({_died(worker.process)})")
            pool.append(_Worker(context, environment))

    try:
        fill()
        while any(w.job is not None for w in pool):
            busy = [w for w in pool if w.job is not None]
            ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
            for worker in busy:
                if worker.conn not in ready and worker.process.sentinel not in ready:
                    continue
                message = None
                try:
                    if worker.conn.poll():
                        message = worker.conn.recv()
                except (EOFError, OSError):
                    message = None
                job, worker.job = worker.job, None
                if message is not None:
                    if message[0] == "ok":
                        on_result(message[1])
                    else:
                        exc, text = message[1], message[2]
                        exc.__cause__ = _RemoteTraceback(f"\n(in worker process for {job.name})\n{text}")
                        errors[job.index] = exc
                    continue
                # the worker died on ``job``: run it again elsewhere, or report it as the scene's error
                worker.process.join()
                how = _died(worker.process)
                tries[job.index] = tries.get(job.index, 0) + 1
                if tries[job.index] < attempts:
                    queue.appendleft(job)
                else:
                    on_result(crashed_outcome(job, f"{tries[job.index]} times (the last: {how})"))
                pool.remove(worker)
                worker.close(0)
                if queue and not errors:
                    pool.append(_Worker(context, environment))
            fill()
        if errors:
            raise errors[min(errors)]
    finally:
        for worker in pool:
            worker.stop()
        for worker in pool:
            worker.close(5.0)


# ---------------------------------------------------------------------------------------------
# Dask


def _distributed():
    try:
        import distributed
    except ImportError:
        raise GlpipeError("--dask: needs dask.distributed, which is not installed: pip install 'glpipe[dask]'") from None
    return distributed


def dask_client(address: str, workers: int):
    """A Client of the cluster at ``address``, or of a new LocalCluster of ``workers`` worker
    processes (one thread each) for ``"local"``; GlpipeError (exit 2) when none can be had."""
    distributed = _distributed()
    import logging

    import dask

    if address == "local":
        environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
        # the nanny's MALLOC_TRIM_THRESHOLD_ turns off glibc's adaptive mmap threshold: every
        # large numpy temporary is then mapped and unmapped anew (the CPU reference 1.5x slower)
        environ.pop("MALLOC_TRIM_THRESHOLD_", None)
        dask.config.set({
            # a scene that kills ATTEMPTS workers is that scene's error (the scheduler's own count)
            "distributed.scheduler.allowed-failures": ATTEMPTS - 1,
            # the scheduler hands a worker its next scene only when its thread is free (queued
            # "root-ish" tasks): no scene waits on a worker that another scene may kill
            "distributed.scheduler.worker-saturation": 1.0,
            "distributed.nanny.pre-spawn-environ": environ,
        })
        for attempt in range(2):  # a worker that starts too slowly on a busy machine: once more
            try:
                cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                   dashboard_address=None, silence_logs=logging.CRITICAL,
                                                   env=worker_environment(workers))
                break
            except Exception as exc:  # noqa: BLE001  a machine that cannot start worker processes
                if attempt:
                    raise GlpipeError(f"--dask local: cannot start a LocalCluster of {workers} workers: {exc}") from None
        return distributed.Client(cluster)
    logging.getLogger("distributed").setLevel(logging.ERROR)
    try:
        return distributed.Client(address, timeout=30)
    except (OSError, TimeoutError, ValueError) as exc:
        raise GlpipeError(f"--dask {address}: cannot reach the Dask scheduler: "
                          f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None


def run_dask(jobs: Iterable[SceneJob], client, on_result: Callable[[SceneOutcome], None],
             in_flight: int | None = None, local: bool = False) -> None:
    """The jobs as tasks on a Dask cluster, at most ``in_flight`` submitted at a time.

    A worker that dies counts against every scene it held, so none may wait on a worker behind
    the one it runs: on another cluster one task per worker thread is submitted at a time
    (``in_flight`` by default); on dask_client's LocalCluster (``local``) the scheduler itself
    holds the queue (worker-saturation 1.0, tasks of one group, more of them than twice the
    threads) and hands each worker its next scene the moment its thread is free, so a scene's
    result and the next scene's start do not wait for this client. The bundles of a thousand
    scenes are never all in memory at once."""
    distributed = _distributed()
    from distributed.scheduler import KilledWorker

    queue = deque(jobs)
    threads = max(1, sum(client.nthreads().values()))
    queued = local and len(queue) > 2 * threads + 2  # enough scenes for the scheduler to queue them
    if in_flight is None:
        in_flight = 2 * threads + 2 if queued else threads
    errors: dict[int, BaseException] = {}
    running: dict = {}
    done = distributed.as_completed()

    def submit():
        jobs = []
        while queue and not errors and len(running) + len(jobs) < in_flight:
            jobs.append(queue.popleft())
        if not jobs:
            return
        # one task group ("glpipe_scene"); the first window in one call, so that the scheduler
        # sees the group's size at once and queues them all
        keys = [f"glpipe_scene-{os.urandom(8).hex()}" for _ in jobs]
        futures = client.map(run_job, [job.shipped() for job in jobs], key=keys, pure=False, retries=0)
        for job, future in zip(jobs, futures):
            running[future.key] = job
            done.add(future)

    submit()
    for future in done:
        job = running.pop(future.key)
        submit()  # the next scene is on its way while this one's result comes back
        outcome = None
        try:
            outcome = future.result()
        except KilledWorker:
            outcome = crashed_outcome(job, f"{ATTEMPTS} times (its Dask worker was lost)" if local else
                                      "as often as the Dask scheduler allows (distributed.scheduler.allowed-failures)")
        except Exception as exc:  # raised as a serial run would, once the scenes in flight are in
            errors[job.index] = exc
        future.release()
        if outcome is not None:
            on_result(outcome)
    if errors:
        raise errors[min(errors)]
