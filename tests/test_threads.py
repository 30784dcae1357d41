"""GPU renders from any thread, and in child processes: right bytes, or a clear error, never a hang."""
from __future__ import annotations

import multiprocessing
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import glpipe
from glpipe.gpu.renderer import get_renderer

SCENES = ("phong_sphere", "transparency", "polygons_and_curves")


def scene(name):
    return glpipe.load_scene(name).with_size((40, 32))


@pytest.fixture(scope="module")
def expected(gpu):
    return {name: gpu.render(scene(name)).color for name in SCENES}


def test_threads_render_the_main_threads_bytes(gpu, expected):
    results, errors = [], []

    def work():
        try:
            for _ in range(2):
                for name in SCENES:
                    results.append((name, glpipe.render(scene(name)).color))
        except Exception as exc:  # reported below, with the thread's error
            errors.append(exc)

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert not errors and len(results) == 3 * 2 * len(SCENES)
    for name, color in results:
        assert np.array_equal(color, expected[name]), name


def test_a_thread_pool_and_a_renderer_from_another_thread(gpu, expected):
    with ThreadPoolExecutor(3) as pool:
        colors = list(pool.map(lambda name: gpu.render(scene(name)).color, SCENES * 3))
    for name, color in zip(SCENES * 3, colors):
        assert np.array_equal(color, expected[name]), name
    # a scene planned and compiled in one thread, rendered in another
    fresh = scene("phong_sphere").with_size((41, 33))
    made = {}
    first = threading.Thread(target=lambda: made.update(a=get_renderer().render(fresh).color))
    first.start(), first.join(60)
    second = threading.Thread(target=lambda: made.update(b=get_renderer().render(fresh).color))
    second.start(), second.join(60)
    assert np.array_equal(made["a"], made["b"]) and np.array_equal(made["a"], gpu.render(fresh).color)
    assert made["a"].any()


def _child(queue, backend):
    try:
        queue.put(("ok", glpipe.render(scene("phong_sphere"), backend=backend).color))
    except glpipe.GlpipeError as exc:
        queue.put(("error", str(exc)))


def run_child(method, backend):
    mp = multiprocessing.get_context(method)
    queue = mp.Queue()
    child = mp.Process(target=_child, args=(queue, backend))
    child.start()
    try:
        result = queue.get(timeout=60)
    finally:
        child.join(10)
        if child.is_alive():
            child.kill()
    return result


def test_forked_child_gets_a_clear_error_and_spawn_renders(gpu, expected):
    kind, message = run_child("fork", "gpu")
    assert kind == "error" and "spawn" in message and "\n" not in message
    # the reference needs no context: a forked child renders it (its worker threads made anew)
    kind, color = run_child("fork", "cpu")
    assert kind == "ok" and np.array_equal(color, glpipe.render(scene("phong_sphere"), backend="cpu").color)
    kind, color = run_child("spawn", "gpu")
    assert kind == "ok" and np.array_equal(color, expected["phong_sphere"])
