"""Pairwise form factors from the analytic kernel, optionally times ray-traced visibility.

Each unordered patch pair is evaluated once, with the receiver chosen to be the smaller patch
(where both orientations can see each other): G = A_r * mean_q K(x_q -> patch s) * V(x_q, s), then
F[r, s] = G / A_r and F[s, r] = G / A_s, so the matrix is reciprocal by construction.

Receiver quadrature adapts to proximity: ratio = diam_r / (distance - diam_s / 2); the pair uses
1 point (centroid), or 2x2, 4x4, 8x8 Gauss points as the ratio passes QUADRATURE_LEVELS levels. This keeps
shared edges and near-coincident patches accurate, where centroid sampling fails.
"""
import numpy as np

from ..util.sampling import gauss_points
from .kernel import point_to_polygon

#: (ratio threshold, Gauss points per side)
QUADRATURE_LEVELS = ((0.25, 2), (0.75, 4), (2.0, 8))
PAIR_CHUNK = 200_000  # kernel evaluations per vectorised call (~200 MB of temporaries)


def _diameter(c):
    return np.maximum(np.linalg.norm(c[:, 2] - c[:, 0], axis=1), np.linalg.norm(c[:, 3] - c[:, 1], axis=1))


class PairIntegrator:
    def __init__(self, patches, scale, visibility=None, rays_per_pair=1):
        self.p = patches
        self.scale = scale
        self.visibility = visibility      # callable(origins(N,3)|None, r(N,), s(N,), rng) -> (N,) in [0,1]
        self.rays_per_pair = rays_per_pair
        self.diam = _diameter(patches.corners)
        self._gauss = {m: gauss_points(patches.corners, m) for _, m in QUADRATURE_LEVELS}

    def candidate_pairs(self, i0, i1):
        """Pairs (r, s) with i in [i0,i1), j > i that can exchange light; r is the receiver."""
        p = self.p
        c, n, V = p.centroid, p.normal, p.corners
        P = len(c)
        nc = np.einsum("ij,ij->i", n, c)
        tol = 1e-9 * self.scale
        I = np.arange(i0, i1)
        j_all = np.arange(P)
        upper = j_all[None, :] > I[:, None]
        front_i_of_j = (c[I] @ n.T) - nc[None, :] > tol                       # i in front of j
        front_j_of_i = (n[I] @ c.T) - nc[I][:, None] > tol                    # j in front of i
        j_up_i = (n[I] @ V.reshape(-1, 3).T).reshape(len(I), P, 4).max(axis=2) - nc[I][:, None] > tol
        i_up_j = (V[I].reshape(-1, 3) @ n.T).reshape(len(I), 4, P).max(axis=1) - nc[None, :] > tol
        ok_i_recv = upper & front_i_of_j & j_up_i      # receiver i sees emitter j
        ok_j_recv = upper & front_j_of_i & i_up_j      # receiver j sees emitter i
        any_ok = ok_i_recv | ok_j_recv
        bi, j = np.nonzero(any_ok)
        i = I[bi]
        both = ok_i_recv[bi, j] & ok_j_recv[bi, j]
        i_smaller = p.area[i] <= p.area[j]
        recv_is_i = np.where(both, i_smaller, ok_i_recv[bi, j])
        r = np.where(recv_is_i, i, j)
        s = np.where(recv_is_i, j, i)
        return r, s

    def levels(self, r, s):
        d = np.linalg.norm(self.p.centroid[r] - self.p.centroid[s], axis=1)
        gap = np.maximum(d - 0.5 * self.diam[s], 1e-9 * self.scale)
        ratio = self.diam[r] / gap
        level = np.zeros(len(r), dtype=np.int64)
        for k, (threshold, _) in enumerate(QUADRATURE_LEVELS, start=1):
            level[ratio > threshold] = k
        return level

    def integrate(self, r, s, rng=None):
        """(G, kernel evaluations): G = A_r F_rs for pairs (r, s), float64 (N,)."""
        G = np.empty(len(r))
        evals = 0
        level = self.levels(r, s)
        for k in range(len(QUADRATURE_LEVELS) + 1):
            sel = np.flatnonzero(level == k)
            if sel.size == 0:
                continue
            m = 1 if k == 0 else QUADRATURE_LEVELS[k - 1][1]
            per = m * m
            step = max(1, PAIR_CHUNK // per)
            for a in range(0, sel.size, step):
                idx = sel[a:a + step]
                G[idx] = self._integrate_level(r[idx], s[idx], m, rng)
                evals += idx.size * per
        return G * self.p.area[r], evals

    def _integrate_level(self, r, s, m, rng):
        p = self.p
        if m == 1:
            x = p.centroid[r][:, None, :]
            w = np.ones((len(r), 1))
        else:
            pts, wts = self._gauss[m]
            x, w = pts[r], wts[r]
        q = x.shape[1]
        rr, ss = np.repeat(r, q), np.repeat(s, q)
        k = point_to_polygon(x.reshape(-1, 3), p.normal[rr], p.corners[ss], p.normal[ss],
                             dtype=np.float32).reshape(-1, q)
        if self.visibility is not None:
            if m == 1:
                n_rays = self.rays_per_pair
                vis = self.visibility(None, np.repeat(r, n_rays), np.repeat(s, n_rays), rng)
                vis = vis.reshape(-1, n_rays).mean(axis=1)
                k = k * vis[:, None]
            else:
                live = k.ravel() > 0
                vis = np.zeros(k.size)
                if live.any():
                    vis[live] = self.visibility(x.reshape(-1, 3)[live], rr[live], ss[live], rng)
                k = k * vis.reshape(k.shape)
        return (k * w).sum(axis=1)
