"""Threads over chunks (core.util.threads): chunks cover the range and cut only between runs."""
import numpy as np

from radiosity_addon.core.util import threads


def test_split_covers_the_range_and_cuts_only_between_runs(monkeypatch):
    monkeypatch.setattr(threads, "MAX_WORKERS", 4)
    monkeypatch.setattr(threads.os, "cpu_count", lambda: 4)
    runs = np.repeat(np.arange(50), np.random.default_rng(6).integers(1, 9, 50))
    chunks = threads.split(len(runs), runs=runs, min_chunk=1)
    assert len(chunks) > 1 and chunks[0][0] == 0 and chunks[-1][1] == len(runs)
    assert all(a[1] == b[0] for a, b in zip(chunks[:-1], chunks[1:]))
    assert all(runs[s] != runs[s - 1] for s, _ in chunks[1:])
    assert threads.split(10, min_chunk=100) == [(0, 10)]
    assert threads.chunk_map(lambda a, b: b - a, len(runs), runs=runs, min_chunk=1) == [b - a for a, b in chunks]
