"""Threads over independent chunks of large arrays.

NumPy's loops and Embree release the GIL, so chunks of one large array operation run in parallel
(on two cores about twice as fast). Each chunk computes exactly what the whole would (the results
are the same to the bit); only work on at least MIN_CHUNK items is split.
"""
import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

#: threads at most (the final gather and the form factors use as many)
MAX_WORKERS = 4
MIN_CHUNK = 1 << 15


def workers():
    """Threads to use here: the machine's cores, at most MAX_WORKERS."""
    return max(1, min(MAX_WORKERS, os.cpu_count() or 1))


def split(n, runs=None, min_chunk=None):
    """[(start, stop)] covering range(n) in up to workers() chunks of about equal size, at least
    min_chunk (default MIN_CHUNK) each. runs: (n,) sorted keys whose runs of equal values must not
    be cut (each cut moves back to the start of its run)."""
    min_chunk = MIN_CHUNK if min_chunk is None else min_chunk
    parts = max(1, min(workers(), n // max(min_chunk, 1)))
    cuts = [n * k // parts for k in range(1, parts)]
    if runs is not None and cuts:
        runs = np.asarray(runs)
        cuts = [int(np.searchsorted(runs, runs[c], side="left")) for c in cuts]
    edges = sorted(set([0, *cuts, n]))
    return [(a, b) for a, b in zip(edges[:-1], edges[1:]) if b > a] or [(0, n)]


_pool = None
_pool_lock = threading.Lock()
_local = threading.local()


def _mark_worker():
    _local.worker = True


def _shared_pool():
    """One pool for every chunk_map (starting threads for each call cost 1 s in the furnished room)."""
    global _pool
    with _pool_lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(max_workers=MAX_WORKERS, thread_name_prefix="radiosity",
                                       initializer=_mark_worker)
        return _pool


def chunk_map(fn, n, runs=None, min_chunk=None):
    """[fn(start, stop) for each chunk of split(n, runs, min_chunk)], in threads when there are
    several chunks; in chunk order. Called from one of its own threads, it runs the chunks there
    (a pool waiting on itself would never finish)."""
    chunks = split(n, runs, min_chunk)
    if len(chunks) == 1 or getattr(_local, "worker", False):
        return [fn(*c) for c in chunks]
    return list(_shared_pool().map(lambda c: fn(*c), chunks))


def block_map(fn, n, block):
    """[fn(start, stop)] over blocks of a fixed size `block` covering range(n), in the shared pool;
    in block order. For work with random samples: a stream per block gives the same values
    whatever the number of cores."""
    blocks = [(a, min(n, a + block)) for a in range(0, n, block)]
    if len(blocks) < 2 or workers() < 2 or getattr(_local, "worker", False):
        return [fn(*b) for b in blocks]
    return list(_shared_pool().map(lambda b: fn(*b), blocks))
