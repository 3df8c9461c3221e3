"""The transport operator: the dense form-factor matrix F and the operations solvers need.

F[i, j] (float32) is the fraction of the energy leaving patch i (diffusely, from its front side)
that arrives at the front of patch j, so the irradiance is H = F @ B and the radiosity system is
B = e + rho * (F @ B). Every method's matrix is made reciprocal (A_i F_ij = A_j F_ji) and its row
sums are kept <= 1 (exactly 1 for patches whose hemisphere is closed), see `finalize`.

The matrix depends on geometry only: a new emission, new lights or new reflectances re-use it
(relighting) without recomputing form factors.
"""
import numpy as np

from ..solvers import solve
from ..util.linalg import matvec


class Transport:
    """Dense form factors of one patch set. F: (P,P) float32; area: (P,) m^2."""

    def __init__(self, F, area, method, stats=None):
        self.F = F
        self.area = np.asarray(area, dtype=np.float64)
        self.method = method
        self.stats = dict(stats or {})

    def __len__(self):
        return len(self.area)

    def matvec(self, B):
        """Irradiance F @ B for radiosities B (P,3) (float64 result)."""
        return matvec(self.F, np.asarray(B, dtype=np.float64))

    def row_sums(self):
        return self.F.sum(axis=1, dtype=np.float64)

    def columns(self, cols):
        """(P,k) float64 F of every patch to the patches `cols`."""
        return self.F[:, cols].astype(np.float64)

    def region_sums(self, region):
        """(hits, same) (P,): row sums, and the part reaching the row's own region (region: (P,))."""
        F = self.F
        hits = F.sum(axis=1, dtype=np.float64)
        same = np.zeros(len(self))
        for r in np.unique(region):                    # F restricted to each region's own columns
            cols = np.flatnonzero(region == r)
            same[cols] = F[np.ix_(cols, cols)].sum(axis=1, dtype=np.float64)
        return hits, same

    def solve(self, name, rho, e, **kwargs):
        """B and SolveInfo of the radiosity system by the named solver (core.solvers)."""
        return solve(name, self.F, rho, e, self.area, **kwargs)

    def reciprocity_error(self):
        """max |A_i F_ij - A_j F_ji| / max(A_i F_ij): 0 for an exactly reciprocal matrix."""
        G = self.F * self.area[:, None].astype(np.float32)
        return float(np.abs(G - G.T).max() / max(G.max(), 1e-30))

    @property
    def nbytes(self):
        return self.F.nbytes


def symmetrize(F, area, block=1024):
    """In place: make F reciprocal by combining both estimates of G_ij = A_i F_ij = A_j F_ji.

    A ray-sampled F_ij (hemicube, Monte Carlo) has a variance of about A_i G_ij / N as an estimate
    of G_ij, so the inverse-variance mean trusts the smaller patch, whose rays hit the bigger one
    often: G_ij = A_i A_j (F_ij + F_ji) / (A_i + A_j). For equal areas this is the plain mean."""
    a = area.astype(np.float32)
    P = len(a)
    for s in range(0, P, block):                     # block pairs (I, J >= I): no second P x P array
        t = min(P, s + block)
        for u in range(s, P, block):
            v = min(P, u + block)
            S = F[s:t, u:v] + F[u:v, s:t].T
            w = a[None, u:v] / (a[s:t, None] + a[None, u:v])            # A_j / (A_i + A_j)
            np.multiply(S, w, out=F[s:t, u:v])
            if u != s:
                F[u:v, s:t] = (S * (1 - w)).T
    return F


def row_targets(hits, n_rays, closed):
    """(P,) row sums balance() should hold ray-sampled rows to: 1 for closed patches, the row's own
    hit fraction where it is precise (relative standard error sqrt((1-h)/(h N)) <= 1% for N rays),
    NaN (free, only capped at 1) elsewhere."""
    rel_err = np.sqrt((1 - np.minimum(hits, 1)) / (np.maximum(hits, 1e-12) * n_rays))
    return np.where(closed, 1.0, np.where(rel_err <= 0.01, hits, np.nan))


def balance(F, area, target, iterations=200, tol=1e-6):
    """Symmetric scaling F_ij <- d_i F_ij d_j (so A_i F_ij stays symmetric: reciprocity is kept)
    until rows with a finite `target` sum to it and no row sums above 1.
    Returns (max row-sum change, iterations used).

    target: (P,) wanted row sums, NaN where a row is free (then only capped at 1). Closed patches
    want 1; ray-sampled methods want each row's own hit fraction, which symmetrize() perturbs."""
    target = np.minimum(np.asarray(target, dtype=np.float64), 1.0)
    fixed = np.isfinite(target)
    d = np.ones(len(area))
    s0 = F.sum(axis=1, dtype=np.float64)
    s = s0.copy()
    used = 0
    for used in range(1, iterations + 1):
        want = np.where(fixed, target, np.where(s > 1.0, 1.0, s))
        err = np.abs(s - want).max() if len(s) else 0.0
        if err < tol:
            break
        step = np.sqrt(np.where((s > 0) & (want > 0), want / np.maximum(s, 1e-30), 1.0))
        d *= step
        s = d * (F @ d.astype(np.float32)).astype(np.float64)
    if not np.allclose(d, 1.0):
        df = d.astype(np.float32)
        F *= df[:, None]
        F *= df[None, :]
    # float32 rounding can leave rows a hair above 1; scale them down (breaks reciprocity by ~1e-7)
    s = F.sum(axis=1, dtype=np.float64)
    over = s > 1.0
    if over.any():
        F[over] /= s[over][:, None].astype(np.float32) * np.float32(1 + 1e-7)
    return float(np.abs(F.sum(axis=1, dtype=np.float64) - s0).max()), used
