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
