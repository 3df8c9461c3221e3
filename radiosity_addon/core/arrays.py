"""Array helpers shared by the core modules."""
import numpy as np


def row_ids(*cols):
    """(N,) int64 id of each row of the equal-length 1-D columns, numbered in lexicographic row
    order (cols[0] first): what np.unique(np.column_stack(cols), axis=0, return_inverse=True)
    gives, about 4x faster (one lexsort instead of a sort of structured rows); columns may differ
    in dtype."""
    cols = [np.asarray(c).ravel() for c in cols]
    n = len(cols[0])
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    order = np.lexsort(cols[::-1])
    new = np.zeros(n, dtype=bool)
    new[0] = True
    for c in cols:
        s = c[order]
        new[1:] |= s[1:] != s[:-1]
    ids = np.empty(n, dtype=np.int64)
    ids[order] = np.cumsum(new) - 1
    return ids



def unique_inverse(key):
    """np.unique(key, return_inverse=True) of a 1-D array, the same result, about 1.7x faster on
    two cores: the values split at a sampled median and the halves sorted in two threads."""
    from concurrent.futures import ThreadPoolExecutor

    from .threads import workers
    key = np.asarray(key).ravel()
    if workers() < 2 or len(key) < 1 << 20:
        uk, inv = np.unique(key, return_inverse=True)
        return uk, inv.ravel()
    low = key < np.median(key[::len(key) // 4096])
    parts = [np.flatnonzero(low), np.flatnonzero(~low)]
    with ThreadPoolExecutor(max_workers=2) as pool:
        (u0, i0), (u1, i1) = pool.map(lambda idx: np.unique(key[idx], return_inverse=True), parts)
    inv = np.empty(len(key), dtype=np.int64)
    inv[parts[0]] = i0.ravel()
    inv[parts[1]] = i1.ravel() + len(u0)
    return np.concatenate([u0, u1]), inv
