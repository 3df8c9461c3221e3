"""Which elements lie near a point: a multi-level uniform grid over spheres.

Each sphere (centre c, radius r) goes into the one cell containing c on the grid level whose cell
size is the power of two just above r; a query point checks the 27 cells around it on every level,
then the exact distance. Pure NumPy: cells are int64 hash keys, sorted once; queries are batched
searchsorted calls. Memory is one key per sphere; work per query is 27 lookups per level.
"""
import numpy as np

_OFFSETS = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)], dtype=np.int64)


def _hash(cells):
    c = cells + (1 << 20)
    return (c[..., 0] << 42) | (c[..., 1] << 21) | c[..., 2]


class SphereIndex:
    """Spheres (centres (S,3), radii (S,)); within(points) -> (point, sphere) pairs."""

    def __init__(self, centres, radii):
        self.centres = np.asarray(centres, dtype=np.float64)
        self.radii = np.asarray(radii, dtype=np.float64)
        r = np.maximum(self.radii, 1e-300)
        level = np.ceil(np.log2(r)).astype(np.int64)
        self.levels = []
        for L in np.unique(level):
            idx = np.flatnonzero(level == L)
            size = 2.0 ** float(L)
            key = _hash(np.floor(self.centres[idx] / size).astype(np.int64))
            order = np.argsort(key, kind="stable")
            self.levels.append((size, key[order], idx[order]))

    def within(self, points):
        """(q, s): every pair of point index q and sphere index s with |p_q - c_s| < r_s."""
        qs, ss = [], []
        for size, keys, idx in self.levels:
            cell = np.floor(points / size).astype(np.int64)
            probe = _hash(cell[:, None, :] + _OFFSETS[None])             # (N,27)
            lo = np.searchsorted(keys, probe, side="left").ravel()
            hi = np.searchsorted(keys, probe, side="right").ravel()
            rep = hi - lo
            if not rep.any():
                continue
            q = np.repeat(np.repeat(np.arange(len(points)), 27), rep)
            j = np.repeat(lo, rep) + np.arange(rep.sum()) - np.repeat(np.cumsum(rep) - rep, rep)
            s = idx[j]
            d = points[q] - self.centres[s]
            ok = np.einsum("ij,ij->i", d, d) < self.radii[s] ** 2
            qs.append(q[ok])
            ss.append(s[ok])
        if not qs:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        return np.concatenate(qs), np.concatenate(ss)
