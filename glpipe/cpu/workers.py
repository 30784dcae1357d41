"""Fragment work shared out over the machine's cores, as a GPU shades many quads at once.

numpy and the compiled kernels release the GIL inside their loops, so threads working on disjoint
chunks of the fragments run in parallel. Every fragment's result depends on that fragment alone, so the
image is the same for any chunk size or number of threads (a test checks it).
``GLPIPE_THREADS=1`` turns the threads off.
"""
from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

# fragments per chunk: a chunk's temporaries (a few (k, 4) float32 arrays) stay in the cache
CHUNK = 16384
_pool: ThreadPoolExecutor | None = None
_pool_size = 0


def _after_fork_in_child() -> None:
    global _pool, _pool_size
    _pool, _pool_size = None, 0  # the parent's worker threads do not exist in a fork() child


os.register_at_fork(after_in_child=_after_fork_in_child)


def threads() -> int:
    value = os.environ.get("GLPIPE_THREADS", "")
    return max(1, int(value)) if value.isdigit() else (os.cpu_count() or 1)


def map_chunks(function, n: int, chunk: int | None = None) -> np.ndarray:
    """``function(rows)`` for consecutive slices ``rows`` of range(n), results concatenated.

    function : slice -> (len(rows), ...) array; chunk : rows per call (default CHUNK)
    """
    chunk = chunk or CHUNK
    if n <= chunk:
        return function(slice(0, n))
    return np.concatenate(run_chunks(function, n, chunk))


def run_chunks(function, n: int, chunk: int | None = None) -> list:
    """``function(rows)`` for consecutive slices ``rows`` of range(n), on all threads; their
    results in order (for a ``function`` that writes its rows' results itself, nothing to join).

    The calling thread takes chunks too, beside threads() - 1 workers, each thread the next
    chunk left: no hand-over to wait for, and on a busy machine a thread that is not running
    holds up only the chunk it has."""
    global _pool, _pool_size
    chunk = chunk or CHUNK
    count = threads()
    rows = [slice(s, min(s + chunk, n)) for s in range(0, n, chunk)]
    if count == 1 or len(rows) == 1:  # one thread still goes chunk by chunk: the temporaries stay in the cache
        return [function(r) for r in rows]
    if _pool is None or _pool_size != count - 1:
        _pool, _pool_size = ThreadPoolExecutor(count - 1, thread_name_prefix="glpipe-cpu"), count - 1
    results = [None] * len(rows)
    queue = iter(range(len(rows)))  # next() on a shared iterator, under a lock: each chunk once
    lock = threading.Lock()
    failed = []

    def work():
        while not failed:
            with lock:
                k = next(queue, None)
            if k is None:
                return
            try:
                results[k] = function(rows[k])
            except BaseException:
                failed.append(True)  # the others stop at their next chunk
                raise

    helpers = [_pool.submit(work) for _ in range(min(count - 1, len(rows) - 1))]
    try:
        work()
    finally:
        # every chunk is taken once the caller's work() returns: a helper not started yet has
        # none left (cancelled, nothing to wait for); the others are waited for
        errors = [h.exception() for h in helpers if not h.cancel()]
    for e in errors:
        if e is not None:
            raise e
    return results
