"""Which elements lie near a point: a multi-level uniform grid over spheres.

Each sphere (centre c, radius r) goes into the one cell containing c on the grid level whose cell
size is the power of two just above r; a query point checks the cells around it on every level
that lie closer to it than the cell size (at most 27, about 21 on average), then the exact
distance. Pure NumPy: cells are int64 hash keys, sorted once, with the range of spheres in each;
queries are batched searchsorted calls. Memory is one key per sphere.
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
            cells, start, count = np.unique(key[order], return_index=True, return_counts=True)
            self.levels.append((size, cells, start, count, idx[order]))

    def within(self, points):
        """(q, s): every pair of point index q and sphere index s with |p_q - c_s| < r_s."""
        points = np.asarray(points, dtype=np.float64)
        qs, ss = [], []
        for size, cells, start, count, idx in self.levels:
            u = points / size
            cell = np.floor(u)
            f = u - cell
            # the gap from the point to each neighbouring cell, in cell sizes: a sphere of this level
            # (radius <= size) in a cell one size or more away cannot reach the point
            gap = np.where(_OFFSETS[None] < 0, f[:, None], np.where(_OFFSETS[None] > 0, 1.0 - f[:, None], 0.0))
            q, o = np.nonzero(np.einsum("nkj,nkj->nk", gap, gap) < 1.0)
            probe = _hash(np.take(cell.astype(np.int64), q, axis=0) + np.take(_OFFSETS, o, axis=0))
            pos = np.minimum(np.searchsorted(cells, probe), len(cells) - 1)
            hit = cells[pos] == probe
            q, pos = q[hit], pos[hit]
            rep = count[pos]
            if not rep.size:
                continue
            first = np.cumsum(rep) - rep
            j = np.repeat(start[pos] - first, rep) + np.arange(int(rep.sum()))
            q = np.repeat(q, rep)
            s = idx[j]
            d = np.take(points, q, axis=0) - np.take(self.centres, s, axis=0)
            ok = np.einsum("ij,ij->i", d, d) < np.take(self.radii, s) ** 2
            qs.append(q[ok])
            ss.append(s[ok])
        if not qs:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        return np.concatenate(qs), np.concatenate(ss)
