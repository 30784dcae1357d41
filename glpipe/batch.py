"""One scene's comparison as a job, and the three ways ``glpipe compare`` runs a list of them.

``run_job(job)`` renders a scene with both backends, compares the renders and encodes the
pictures asked for; it returns a :class:`SceneOutcome` (metrics and picture bytes), and the
caller writes the files. Serial runs, worker processes (``--jobs``) and a Dask cluster
(``--dask``) all run that same function on the same jobs, so their results are the same by
construction; only where it runs differs:

``run_serial``     in this process, the comparison and pictures of one scene on a second thread
                   while the next scene renders (the way compare has always worked)
``run_processes``  N spawned worker processes, each with its own GL context (a context does not
                   survive ``fork()``), each holding two scenes and rendering them in order, so a
                   worker that dies is known to have died on the first
``run_dask``       a ``dask.distributed`` cluster (``"local"`` starts a LocalCluster); the scene
                   file and its assets travel with the task as bytes (:class:`SceneBundle`), and
                   a worker writes each distinct set of asset files once (:class:`AssetFolders`);
                   on the LocalCluster a task carries up to CHUNK scenes

The jobs may be any iterable, made as they are taken (:class:`JobFeed`): the command line loads
each scene as its job is taken, so the workers render the first while the rest load.

Nothing is lost: a scene whose worker dies is run again on another worker; a scene on which
workers die ``ATTEMPTS`` times is that scene's error (:func:`crashed_outcome`; a death in a
task of several scenes counts for each of them), and the batch goes on. A Python exception
inside a job stops the batch as it does in a serial run: the error of the first such scene (in
the given order) is raised in the caller.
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

    scene  : the scene file's path relative to the bundle's root
    files  : (relative path, contents) of the scene file and every asset (meshes, textures,
             volumes, the faces of a cube-map folder)
    origin : the root where the bundle was made, to move a Scene loaded there (relocated)
    """

    scene: str
    files: tuple[tuple[str, bytes], ...]
    origin: str = ""

    def unpack(self, folder) -> Path:
        """Write the files under ``folder``; returns the scene file's path there."""
        folder = Path(folder)
        for relative, data in self.files:
            target = folder / relative
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
        return folder / self.scene

    def assets_digest(self) -> str:
        """A hash of the asset files (every file but the scene's): their paths and bytes."""
        digest = hashlib.sha256()
        for relative, data in sorted(self.files):
            if relative != self.scene:
                digest.update(b"%d:%s\0%d:" % (len(relative), relative.encode(), len(data)))
                digest.update(data)
        return digest.hexdigest()[:32]


@dataclass(frozen=True)
class SceneJob:
    """One scene to compare and what to draw of it.

    index      its place in the batch (results are reported in this order)
    name       the scene as given (a path or a shipped scene's name); stem: its files' stem
    scene      the loaded Scene (serial and worker processes), or None with ``bundle`` (Dask)
    composite  the image suffixes (".png", ".jpg", ...) the composite is encoded as
    thumbs     whether the report's thumbnails are encoded too
    text       the scene's TOML when it is no file (a sweep's variant), else None
    meshes     with a bundle: each object's mesh file as this process parsed it (None for a
               primitive), so that the worker need not import trimesh and parse it again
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
    meshes: tuple = ()

    def shipped(self) -> "SceneJob":
        """This job with its scene's files as a bundle of bytes, for a worker without this file
        system; the loaded Scene goes along, so that the worker need not parse it again (as a
        worker process of run_processes, it takes it as it is, its files moved: relocated)."""
        import dataclasses

        if self.bundle is not None:
            return self
        meshes = tuple(obj.load_mesh() if obj.mesh_file_key else None
                       for obj in self.scene.objects)  # parsed as the scene loaded: cached here
        return dataclasses.replace(self, text=None, bundle=bundle_scene(self.scene, self.text),
                                   meshes=meshes if any(m is not None for m in meshes) else ())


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


def job_scene(job: SceneJob):
    """The job's Scene at its render size; a bundle's assets are unpacked first (ASSET_FOLDERS),
    and the Scene that came with it is moved there, or else parsed there from the bundle."""
    scene, bundle = job.scene, job.bundle
    if bundle is not None:
        folder = ASSET_FOLDERS.folder(bundle)
        if scene is not None and bundle.origin:
            import dataclasses

            # its path too: where the scene file lies in the bundle, as given or not
            scene = dataclasses.replace(relocated(scene, Path(bundle.origin), folder), path=folder / bundle.scene)
            if job.meshes:  # the client's parsed mesh files, under their paths here
                from .meshes import hand_over

                hand_over({obj.mesh_file_key: mesh for obj, mesh in zip(scene.objects, job.meshes) if mesh is not None})
        else:
            from .scene import parse_scene

            # from the bytes it carried: several scenes of the same name may share the folder
            scene = parse_scene(dict(bundle.files)[bundle.scene].decode("utf-8"), folder / bundle.scene)
    return scene.with_size(job.size) if job.size else scene


def relocated(value, origin: Path, folder: Path):
    """``value`` (a Scene or a part of it) with every path under ``origin`` moved under
    ``folder``: the same scene, its files where a bundle was unpacked. Parts without such a
    path are kept as they are (not copied)."""
    import dataclasses

    if isinstance(value, Path):
        return folder / value.relative_to(origin) if value.is_relative_to(origin) else value
    if isinstance(value, tuple):
        moved = tuple(relocated(item, origin, folder) for item in value)
        return value if all(a is b for a, b in zip(moved, value)) else moved
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        changes = {}
        for f in dataclasses.fields(value):
            item = getattr(value, f.name)
            moved = relocated(item, origin, folder)
            if moved is not item:
                changes[f.name] = moved
        return dataclasses.replace(value, **changes) if changes else value
    return value


class AssetFolders:
    """Where a process unpacks the assets of the bundles it runs: one folder per distinct set
    of asset files, named by their content hash (SceneBundle.assets_digest) and written once.

    Scenes that name the same files (the scenes of a suite, a sweep's variants) then name the
    same paths in every task, so the loaders' caches (meshes, textures, volumes, cube maps, keyed
    by path) parse each file once per worker instead of once per task; a file with other bytes
    is another folder, read anew. The folders live under the Dask worker's own scratch folder
    (which Dask removes, even after a crash) or a temporary folder removed at exit; past
    ``keep`` of them the least recently used is removed (a render still reading one would need
    as many newer asset sets to start meanwhile: as many worker threads)."""

    def __init__(self, keep: int = 64):
        import threading

        self.keep = keep
        self._root: Path | None = None
        self._folders: dict[str, Path] = {}  # digest -> folder, least recently used first
        self._lock = threading.Lock()  # a Dask worker may run several tasks at once

    def folder(self, bundle: SceneBundle) -> Path:
        digest = bundle.assets_digest()
        with self._lock:
            folder = self._folders.pop(digest, None)
            if folder is None or not folder.is_dir():  # or removed meanwhile (with its Dask worker's scratch)
                folder = self._root_folder() / digest
                if folder.exists():  # not one of ours (a root found again): written anew
                    import shutil

                    shutil.rmtree(folder, ignore_errors=True)
                partial = folder.with_name(digest + ".partial")
                for relative, data in bundle.files:
                    if relative != bundle.scene:  # the scene itself is parsed from the bundle's bytes
                        target = partial / relative
                        target.parent.mkdir(parents=True, exist_ok=True)
                        target.write_bytes(data)
                partial.mkdir(parents=True, exist_ok=True)  # a scene with no assets
                partial.rename(folder)
            self._folders[digest] = folder
            while len(self._folders) > self.keep:
                import shutil

                shutil.rmtree(self._folders.pop(next(iter(self._folders))), ignore_errors=True)
        return folder

    def _root_folder(self) -> Path:
        if self._root is None or not self._root.is_dir():
            import sys
            import tempfile

            root = None
            if "distributed" in sys.modules:  # in a Dask worker: its scratch folder
                try:
                    from distributed import get_worker

                    root = Path(get_worker().local_directory) / "glpipe-assets"
                    root.mkdir(exist_ok=True)
                except (ValueError, AttributeError, OSError):
                    root = None
            if root is None:
                import atexit
                import shutil

                root = Path(tempfile.mkdtemp(prefix="glpipe-assets-"))
                atexit.register(shutil.rmtree, root, True)
            self._root = root
        return self._root


ASSET_FOLDERS = AssetFolders()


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
    return finish(job, render_pair(job, job_scene(job)))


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
    return SceneBundle(path.relative_to(root).as_posix(), tuple(files), str(root))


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
    the next one renders. At most one finished render waits, so memory stays bounded. The
    reference is told the batch's pixels first (numba starts at once if they pay for it)."""
    jobs = list(jobs)
    release = expect_pixels(sum(job_pixels(job) for job in jobs))
    try:
        _run_serial(jobs, on_result)
    finally:
        release()


def _run_serial(jobs: list[SceneJob], on_result: Callable[[SceneOutcome], None]) -> None:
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


def _worker_main(conn, environment: dict, gl: str | None = None) -> None:
    """A worker process: import the renderers and make the GL context at once (while the parent
    loads the scenes), then take messages until told to stop (None) or the parent goes away:
    ("expect", pixels) the share of the batch's pixels this worker will render (kernels.expect);
    ("meshes", {load_mesh's arguments: Mesh}) the mesh files the parent parsed (meshes.hand_over);
    a SceneJob, answered with ("ok", outcome) or ("error", exception, traceback text).

    A thread receives the messages as they come, so the parent never waits to hand over the
    next scene while this one renders (two big messages crossing in one pipe would each wait
    for the other to be read)."""
    import queue
    import signal
    import threading

    for key, value in environment.items():
        os.environ.setdefault(key, value)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it ends the workers
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    stopping = threading.Event()

    def receive() -> None:
        while True:
            try:
                message = conn.recv()
            except (EOFError, OSError):
                message = None
            if message is None:  # told to stop, or the parent is gone: the scenes held are dropped
                stopping.set()
                inbox.put(None)
                return
            inbox.put(message)

    threading.Thread(target=receive, name="glpipe-receive", daemon=True).start()
    warm_up(gl)
    while not stopping.is_set():
        job = inbox.get()
        if job is None or stopping.is_set():
            break
        if isinstance(job, tuple) and job[0] == "expect":
            expect_pixels(job[1])
            continue
        if isinstance(job, tuple) and job[0] == "meshes":
            from .meshes import hand_over

            hand_over(job[1])
            continue
        try:
            message = ("ok", run_job(job))
        except Exception as exc:  # sent to the parent, which raises it as a serial run would
            message = _error_message(exc)
        try:
            conn.send(message)
        except (EOFError, OSError):
            break
    _quick_exit()


def _quick_exit() -> None:
    """End this worker process without tearing down its modules one by one (numba, the GL
    context, every cached array: a fifth of a second or more that the parent would wait on);
    the exit handlers still run, so a scratch folder is still removed."""
    import atexit
    import sys

    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):
            pass
    os._exit(0)


def _error_message(exc: Exception) -> tuple:
    """("error", exception, traceback text) of a job's exception, to be raised by the caller
    (_raised); an exception that cannot be pickled travels as a RuntimeError of its text."""
    import pickle
    import traceback

    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    try:
        pickle.dumps(exc)
    except Exception:  # noqa: BLE001  an exception that cannot travel: its text does
        exc = RuntimeError(f"{type(exc).__name__}: {exc}")
    return ("error", exc, text)


def _raised(message: tuple, job: SceneJob, where: str) -> BaseException:
    """The exception of an _error_message, its traceback there chained as its cause."""
    exc, text = message[1], message[2]
    exc.__cause__ = _RemoteTraceback(f"\n(in {where} for {job.name})\n{text}")
    return exc


def worker_environment(workers: int) -> dict:
    """Variables for N workers sharing the cores: the CPU reference's threads, OpenMP's (FLIP's)
    and llvmpipe's divided among them (a variable the user set is kept). OpenMP threads spin
    while they wait: two processes each with a thread per core run FLIP three to four times
    slower. llvmpipe draws the same pixels with any number of threads."""
    share = str(max(1, (os.cpu_count() or 1) // max(1, workers)))
    return {"GLPIPE_THREADS": share, "OMP_NUM_THREADS": share, "LP_NUM_THREADS": share}


def job_pixels(job: SceneJob) -> int:
    """The pixels of a job's frame (what kernels.expect is told; offscreen passes not counted)."""
    size = job.size or (job.scene.render.size if job.scene is not None else None)
    return int(size[0]) * int(size[1]) if size else 0


class JobFeed:
    """A batch's jobs as they are made: the command line loads each scene as its job is pulled,
    so that run_processes and run_dask start the workers on the first scenes while the rest
    load. ``queue`` holds the jobs made and not yet handed out; ``done`` says the last is made;
    ``pixels`` counts the frames made so far (job_pixels)."""

    def __init__(self, jobs: Iterable[SceneJob]):
        import operator

        self.expected = operator.length_hint(jobs, 0)  # how many jobs are coming, where known
        # at least this many frame pixels are coming, where known before the scenes load
        self.pixels_hint = getattr(jobs, "pixels_hint", None)
        self._source = iter(jobs)
        self.queue: deque = deque()
        self.done = False
        self.made = 0
        self.pixels = 0

    def left(self) -> int:
        """The jobs not handed out yet: those in ``queue`` and those still to be made (as far as
        ``expected`` says)."""
        return len(self.queue) + (0 if self.done else max(0, self.expected - self.made))

    def pull(self) -> bool:
        """Make the next job (onto ``queue``); False when there are no more. A scene that cannot
        load raises here (GlpipeError), and the caller stops its workers."""
        if self.done:
            return False
        try:
            job = next(self._source)
        except StopIteration:
            self.done = True
            return False
        self.queue.append(job)
        self.made += 1
        self.pixels += job_pixels(job)
        return True

    def share(self, workers: int) -> int | None:
        """Each of ``workers`` workers' share of the batch's pixels (what kernels.expect is told)
        once it is known: when the last job is made, or before, once it is known to be enough
        for the kernels to pay (AUTO_PIXELS): by the jobs made so far, or from the start by what
        the jobs said of their pixels beforehand (``pixels_hint``, at least that many: with
        --size, the scenes that cannot be resumed). A lower bound never holds the kernels off.
        None before."""
        share = self.pixels // max(1, workers)
        if self.done:
            return share
        from .cpu.kernels import AUTO_PIXELS

        hinted = (self.pixels_hint or 0) // max(1, workers)
        return max(share, hinted) if max(share, hinted) >= AUTO_PIXELS else None


def expect_pixels(pixels: int) -> Callable[[], None]:
    """Tell the CPU reference how many pixels this process is about to render (kernels.expect:
    numba starts now if they pay for it, or not at all during them); returns what to call
    when they are rendered (kernels.release)."""
    try:
        from .cpu import kernels
    except ImportError:  # noqa: BLE001  a reference that cannot load: its first scene says why
        return lambda: None
    kernels.expect(pixels)
    return kernels.release


def _died(process) -> str:
    import signal

    code = process.exitcode
    if code is not None and code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


# scenes a worker holds at once: the one it renders and the next, so that it starts the next
# the moment it sends a result, with no round trip through the parent in between
DEPTH = 2


class _Worker:
    """A worker process and the scenes given to it that it has not answered yet (oldest first:
    the first is the one it renders; it takes them in order)."""

    def __init__(self, context, environment: dict, gl: str | None):
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_worker_main, args=(child, environment, gl), daemon=True,
                                       name="glpipe-worker")
        self.process.start()
        child.close()
        self.jobs: deque = deque()
        self.meshes: set = set()  # the mesh files handed over to it (load_mesh's arguments)
        self.told = False  # of its share of the batch's pixels

    def send(self, message) -> bool:
        """Send a message; False when the worker is gone (its sentinel says so next)."""
        try:
            self.conn.send(message)
        except (OSError, EOFError):
            return False
        return True

    def give(self, job: SceneJob) -> bool:
        """Send a job, after the mesh files its scene names that this worker lacks (parsed here
        as the scene loaded: the worker need not import trimesh and parse them again)."""
        meshes = {}
        for obj in job.scene.objects if job.scene is not None else ():
            key = obj.mesh_file_key
            if key and key not in self.meshes:
                meshes[key] = obj.load_mesh()
        if meshes and not self.send(("meshes", meshes)):
            return False
        self.meshes.update(meshes)
        if not self.send(job):
            return False
        self.jobs.append(job)
        return True

    def stop(self) -> None:
        self.send(None)

    def close(self, wait: float) -> None:
        self.process.join(wait)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()


class WorkerPool:
    """``workers`` spawned worker processes (``spawn``: a GL context does not survive fork()),
    each making its own GL context of kind ``gl`` as it starts. ``compare --jobs`` starts the
    pool before it loads the scenes, so the workers import the renderers and make their
    contexts meanwhile; run_processes then runs the jobs on them and replaces one that dies.
    Closing (or leaving a ``with`` block) stops them."""

    def __init__(self, workers: int, gl: str | None = None):
        import multiprocessing

        self.gl = gl
        self.context = multiprocessing.get_context("spawn")
        self.environment = worker_environment(workers)
        self.workers: list[_Worker] = [self.spawn() for _ in range(max(1, workers))]

    def spawn(self) -> _Worker:
        return _Worker(self.context, self.environment, self.gl)

    def close(self) -> None:
        for worker in self.workers:
            worker.stop()
        for worker in self.workers:
            worker.close(5.0)
        self.workers = []

    def __enter__(self) -> "WorkerPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def run_processes(jobs: Iterable[SceneJob], workers: int, on_result: Callable[[SceneOutcome], None],
                  attempts: int = ATTEMPTS, pool: WorkerPool | None = None) -> None:
    """The jobs on ``workers`` spawned processes (those of ``pool`` when given, started
    earlier), each holding at most DEPTH scenes; ``on_result`` is called in this thread as
    each scene finishes (in the order they finish). A worker renders its scenes in order, so
    one that dies died on the first it had not answered: that scene is run again elsewhere
    (or, after ``attempts`` deaths, is that scene's error); the others it held had not started
    and go back to the queue as they were. The next job is made (a scene loads) whenever no
    worker has an answer waiting; an error making one (a scene that cannot load) is raised
    here, before the error of any job."""
    from multiprocessing.connection import wait

    feed = JobFeed(jobs)
    queue = feed.queue
    if not feed.pull():
        return
    own = pool is None
    if own:
        pool = WorkerPool(min(workers, feed.expected or workers), queue[0].gl)
    live = pool.workers
    for worker in live:  # a pool's workers are told each batch's share (a pool may run several)
        worker.told = False

    def brief(worker: _Worker) -> None:
        """Tell the worker its share of the batch, once known, so that it starts numba at once
        or not at all (JobFeed.share)."""
        share = None if worker.told else feed.share(len(live))
        if share is not None:
            worker.told = worker.send(("expect", share))

    tries: dict[int, int] = {}
    errors: dict[int, BaseException] = {}
    lost = 0  # workers found dead while idle (before they were given a scene)

    def replace(worker: _Worker) -> None:
        live.remove(worker)
        worker.close(0)
        if (queue or not feed.done) and not errors:
            live.append(pool.spawn())

    def fill() -> None:
        """Tell each worker its share once known (brief), give each a scene, then a second to
        each while there are scenes enough for every worker (at the end, no scene waits behind
        another's; while scenes still load, as far as their number is known); one found dead
        while idle is replaced."""
        nonlocal lost
        more = not feed.done and (not feed.expected or feed.made < feed.expected)  # still to load
        for held in range(1, DEPTH + 1):  # first scenes to every idle worker, then second ones
            k = 0
            while k < len(live):  # a replacement joins the end of the list, and is given scenes too
                worker = live[k]
                k += 1
                brief(worker)
                while queue and not errors and len(worker.jobs) < held and (
                        held == 1 or len(queue) >= len(live) or more):
                    job = queue.popleft()
                    if worker.give(job):
                        continue
                    queue.appendleft(job)
                    if not worker.jobs:
                        lost += 1
                        if lost > 4 * max(1, workers):  # they die as they start: no scene is to blame
                            raise GlpipeError(f"--jobs: worker processes exit as they start ({_died(worker.process)})")
                        replace(worker)
                        k -= 1
                    break  # one with scenes in hand: its death is taken in turn below

    try:
        while True:
            fill()
            busy = [w for w in live if w.jobs]
            if not feed.done:
                # the next scene loads while the workers render; their answers are taken between
                ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy], timeout=0))
                if not ready:
                    feed.pull()
                    continue
            elif not busy:
                break
            else:
                ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
            for worker in busy:
                dead = worker.process.sentinel in ready
                if worker.conn not in ready and not dead:
                    continue
                try:
                    while worker.jobs and worker.conn.poll():
                        message = worker.conn.recv()
                        job = worker.jobs.popleft()
                        if message[0] == "ok":
                            on_result(message[1])
                        else:
                            errors[job.index] = _raised(message, job, "worker process")
                except (EOFError, OSError):
                    dead = True
                if not dead:
                    continue
                worker.process.join()
                if worker.jobs:  # it died on the first of them; the rest had not started
                    job = worker.jobs.popleft()
                    queue.extendleft(reversed(worker.jobs))
                    worker.jobs.clear()
                    tries[job.index] = tries.get(job.index, 0) + 1
                    if tries[job.index] < attempts:
                        queue.appendleft(job)
                    else:
                        on_result(crashed_outcome(job, f"{tries[job.index]} times (the last: {_died(worker.process)})"))
                replace(worker)
            fill()
        if errors:
            raise errors[min(errors)]
    finally:
        if own:
            pool.close()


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
            # a task whose worker dies fails at once (KilledWorker): run_dask counts the deaths of
            # each scene, as run_processes does, since a task may carry several scenes
            "distributed.scheduler.allowed-failures": 0,
            # the scheduler hands a worker its next scene only when its thread is free (queued
            # "root-ish" tasks): no scene waits on a worker that another scene may kill
            "distributed.scheduler.worker-saturation": 1.0,
            "distributed.nanny.pre-spawn-environ": environ,
            # what an idle cluster spends beside the scenes, on the cores the scenes need (5% of a
            # core in this process, 3% in each worker): the profiler sampling every thread 100
            # times a second, the event loops' 20 ms ticks (they only watch for a blocked loop)
            # and the system monitor; work stealing has nothing to steal from queued tasks
            "distributed.worker.profile.enabled": False,
            "distributed.admin.tick.interval": "1s",
            "distributed.admin.system-monitor.interval": "2s",
            "distributed.scheduler.work-stealing": False,
            # the worker's memory manager polling every 100 ms to spill or pause (a scene's
            # results are a few kB), and the scheduler's active memory manager; the nanny still
            # ends a worker past its memory limit
            "distributed.worker.memory.target": False,
            "distributed.worker.memory.spill": False,
            "distributed.worker.memory.pause": False,
            "distributed.scheduler.active-memory-manager.start": False,
        })
        _fork_workers_from_a_server()
        for attempt in range(2):  # a worker that starts too slowly on a busy machine: once more
            try:
                cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                   dashboard_address=None, silence_logs=logging.CRITICAL,
                                                   env=worker_environment(workers), preload=[__name__])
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


# what a LocalCluster's fork server imports once for all its workers
FORKSERVER_PRELOAD = ["distributed", "numpy", __name__, "glpipe.compare", "glpipe.cpu.pipeline", "glpipe.gpu.renderer",
                      "glpipe.validate"]


def start_fork_server() -> bool:
    """Start the fork server a LocalCluster's workers are forked from (multiprocessing's
    forkserver), importing distributed and the renderers once for all of them, while this
    process goes on (it imports distributed too, then loads the scenes): a worker then starts in
    a few milliseconds, not by a new interpreter importing them again (a second of CPU each, on
    the cores the scenes need). The server makes no GL context and starts no thread, so each
    worker makes its own context after the fork. False where there is no forkserver (Windows):
    the workers are spawned as before."""
    import multiprocessing

    if "forkserver" not in multiprocessing.get_all_start_methods():
        return False
    from multiprocessing import forkserver

    multiprocessing.get_context("forkserver").set_forkserver_preload(FORKSERVER_PRELOAD)
    try:
        forkserver.ensure_running()
    except OSError:  # no server could be started here: the workers are spawned instead
        return False
    return True


def _fork_workers_from_a_server() -> None:
    """The LocalCluster's nannies start their workers from the fork server (start_fork_server)."""
    import dask

    if start_fork_server():  # running already when --dask local started it at once
        dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"})


# the most scenes one task carries on dask_client's LocalCluster, and the most bytes of bundles:
# each task costs the client, the scheduler and the worker some 10 ms of messages and a worker
# an idle round trip to the scheduler between tasks, which a scene of a few tens of ms notices
CHUNK = 8
CHUNK_BYTES = 8 << 20


def dask_setup(worker) -> None:
    """Dask's preload hook (dask_client's LocalCluster preloads this module): the worker's task
    thread imports the renderers and makes its GL context while the cluster starts and the
    client loads the scenes, so the first scene does not wait for them. ``dask worker --preload
    glpipe.batch`` does the same on a cluster of your own."""
    executor = worker.executors.get("default")
    if executor is not None:
        executor.submit(warm_up)


def warm_up(gl: str | None = None) -> None:
    """Import what a job runs and make this thread's GL context of kind ``gl`` (what a worker's
    first scene would otherwise wait for); a failure is left to the first scene to report."""
    try:
        from .compare import compare  # noqa: F401
        from .cpu.pipeline import render_scene  # noqa: F401
        from .gpu.renderer import get_renderer
        from .validate import spec_reference  # noqa: F401

        get_renderer(gl)
    except Exception:  # noqa: BLE001  the scene that needs it reports it, with its name
        pass


def close_dask_client(client, local: bool) -> None:
    """Close ``client``, and with ``local`` the LocalCluster dask_client started for it."""
    cluster = client.cluster if local else None
    client.close()
    if cluster is not None:
        cluster.close()


# the batches whose pixel share this process was told of (run_scenes: once per batch, not per task)
_EXPECTED: set = set()


def run_scenes(jobs: list[SceneJob], expected: tuple | None = None) -> list[tuple]:
    """A Dask task's scenes in turn: ("ok", outcome) for each, up to the first that raises, which
    gives ("error", exception, traceback text) (_error_message); the rest are not run.
    ``expected``: (the batch's id, a worker's share of its pixels), told to the reference the
    first time a task of that batch runs in this process (expect_pixels)."""
    if expected is not None and expected[0] not in _EXPECTED:  # None: not known yet when sent
        _EXPECTED.add(expected[0])
        expect_pixels(expected[1])
    out = []
    for job in jobs:
        try:
            out.append(("ok", run_job(job)))
        except Exception as exc:  # raised by run_dask as a serial run would
            out.append(_error_message(exc))
            break
    return out


def run_dask(jobs: Iterable[SceneJob], client, on_result: Callable[[SceneOutcome], None],
             local: bool = False, attempts: int = ATTEMPTS) -> None:
    """The jobs as tasks on a Dask cluster; ``on_result`` is called in this thread as each
    task's scenes finish.

    A worker that dies counts against every task it held, so none may wait on a worker behind
    the one it runs. On another cluster each task is one scene, one task per worker thread is
    submitted at a time, and a scene whose worker dies is retried as often as that scheduler
    allows (distributed.scheduler.allowed-failures), then that scene's error.

    On dask_client's LocalCluster (``local``) the scheduler itself holds the queue (worker-
    saturation 1.0, 2 x threads + 2 tasks of one group in flight, more than twice the threads)
    and hands each worker its next task the moment its thread is free. A task carries up to
    CHUNK scenes (fewer towards the end, so that the workers finish together). A task whose
    worker dies fails at once; this function counts it as a death on each of its scenes and
    runs them again one scene a task, so that a later death is known to be that scene's: a
    scene on which workers die ``attempts`` times is that scene's error. The bundles of a
    thousand scenes are never all in memory at once.

    ``client`` may be a Future of the Client (the command line's cluster, still starting): the
    jobs are made meanwhile. They are made as they are taken: while they still are, a window
    the scheduler queues goes out as soon as enough have been made, and finished tasks are
    taken between the jobs made."""
    distributed = _distributed()
    from concurrent.futures import Future

    from distributed.scheduler import KilledWorker

    feed = JobFeed(jobs)
    queue = feed.queue
    if isinstance(client, Future):  # the cluster still starting: the scenes load meanwhile, so
        while not client.done() and feed.pull():  # one that cannot is said first, as serially
            pass
        client = client.result()
    suspects: deque = deque()  # scenes of a task whose worker died: from now on one a task
    threads = max(1, sum(client.nthreads().values()))
    least = 2 * threads + 2  # the scheduler queues a group of more tasks than twice its threads
    tries: dict[int, int] = {}
    errors: dict[int, BaseException] = {}
    running: dict = {}  # key -> the jobs of that task
    done = distributed.as_completed(with_results=True, raise_errors=False)
    batch = os.urandom(8).hex()

    def expected() -> tuple | None:
        """(this batch, each worker thread's share of its pixels) once known (JobFeed.share)."""
        share = feed.share(threads)
        return None if share is None else (batch, share)

    def next_task(count: int) -> list[SceneJob]:
        if suspects:
            return [suspects.popleft()]
        if not local:
            return [queue.popleft()]
        task, size = [], 0
        while queue and len(task) < count and (not task or size < CHUNK_BYTES):
            task.append(queue.popleft().shipped())
            size += sum(len(data) for _, data in task[-1].bundle.files)
        return task

    def submit():
        # scenes a task: a quarter of the scenes left per worker thread, at most CHUNK
        count = max(1, min(CHUNK, feed.left() // (4 * threads))) if local else 1
        # enough tasks for the scheduler to queue them, or else no more than there are threads
        queued = local and len(running) + feed.left() + len(suspects) >= least
        if queued and not feed.done and len(running) + len(queue) // count < least:
            # while the scenes load: a window the scheduler queues, once enough have loaded (the
            # tasks' scenes follow from how many are left to hand out, not from how fast they load)
            return
        ahead = least if queued else threads
        tasks = []
        # while scenes load, only tasks of ``count`` scenes; a dead worker's suspects always
        while (suspects or queue and (len(queue) >= count or feed.done)) and not errors and \
                len(running) + len(tasks) < ahead:
            tasks.append(next_task(count))
        if not tasks:
            return
        # one task group ("glpipe_scene"), the window in one call: the scheduler sees the
        # group's size at once and queues them all
        keys = [f"glpipe_scene-{os.urandom(8).hex()}" for _ in tasks]
        if local:
            futures = client.map(run_scenes, tasks, expected=expected(), key=keys, pure=False, retries=0)
        else:
            futures = client.map(run_job, [task[0].shipped() for task in tasks], key=keys, pure=False, retries=0)
        for task, future in zip(tasks, futures):
            running[future.key] = task
            done.add(future)

    def died(task: list[SceneJob]) -> None:
        if not local:
            on_result(crashed_outcome(task[0], "as often as the Dask scheduler allows "
                                               "(distributed.scheduler.allowed-failures)"))
            return
        for job in task:
            tries[job.index] = tries.get(job.index, 0) + 1
            if tries[job.index] < attempts:
                suspects.append(job)
            else:
                on_result(crashed_outcome(job, f"{tries[job.index]} times (its Dask worker was lost)"))

    def take(finished: list) -> None:
        for future, result in finished:
            task = running.pop(future.key)
            # told by the result, not by future.status: a worker that dies now, holding this
            # result, makes the scheduler compute it again (until it is released)
            future.release()
            if isinstance(result, BaseException):  # cancelled: the cluster went away
                raise result
            if isinstance(result, tuple):  # (type, exception, traceback): the task failed
                if isinstance(result[1], KilledWorker):
                    died(task)
                else:  # raised as a serial run would, once the scenes in flight are in
                    errors[task[0].index] = result[1].with_traceback(result[2])
                continue
            for job, message in zip(task, result if local else [("ok", result)]):
                if message[0] == "ok":
                    on_result(message[1])
                else:
                    errors[job.index] = _raised(message, job, "Dask worker")

    while True:
        submit()
        if not feed.done:  # the next scene loads while the workers render; results are taken between
            if done.has_ready():
                take(done.next_batch(block=False))
            else:
                feed.pull()
        elif done.is_empty():
            break
        else:
            take(done.next_batch(block=True))
    if errors:
        raise errors[min(errors)]
