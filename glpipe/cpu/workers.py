"""Fragment work shared out over the machine's cores, as a GPU shades many quads at once.

numpy releases the GIL inside its array loops, so threads working on disjoint chunks of the
fragments run in parallel. Every fragment's result depends on that fragment alone, so the
image is the same for any chunk size or number of threads (a test checks it).
``GLPIPE_THREADS=1`` turns the threads off.
"""
from __future__ import annotations

import os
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
    global _pool, _pool_size
    chunk = chunk or CHUNK
    count = threads()
    if n <= chunk:
        return function(slice(0, n))
    rows = [slice(s, min(s + chunk, n)) for s in range(0, n, chunk)]
    if count == 1:  # one thread still goes chunk by chunk: the temporaries stay in the cache
        return np.concatenate([function(r) for r in rows])
    if _pool is None or _pool_size != count:
        _pool, _pool_size = ThreadPoolExecutor(count, thread_name_prefix="glpipe-cpu"), count
    return np.concatenate(list(_pool.map(function, rows)))
