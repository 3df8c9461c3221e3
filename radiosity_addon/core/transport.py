"""The transport operator: the dense form-factor matrix F and the operations solvers need.

F[i, j] (float32) is the fraction of the energy leaving patch i (diffusely, from its front side)
that arrives at the front of patch j, so the irradiance is H = F @ B and the radiosity system is
B = e + rho * (F @ B). Every method's matrix is made reciprocal (A_i F_ij = A_j F_ji) and its row
sums are kept <= 1 (exactly 1 for patches whose hemisphere is closed), see `finalize`.

The matrix depends on geometry only: a new emission, new lights or new reflectances re-use it
(relighting) without recomputing form factors.
"""
import os

import numpy as np

from .errors import SceneTooLarge

#: Bytes per matrix element that a bake holds at its peak, by solver: F (float32) plus a float32
#: workspace while finalising; the direct solver adds a float64 system matrix, southwell a
#: transposed copy (contiguous columns for shooting).
PEAK_BYTES_PER_ENTRY = {"direct": 4 + 4 + 8, "southwell": 4 + 4 + 4}
DEFAULT_PEAK_BYTES = 4 + 4
#: A patch counts as closed (its row is normalised to sum 1) when at most this fraction of its
#: probe rays (or hemicube weight) escapes or hits a back face. Rays that graze an edge exactly
#: can slip through or hit a back face in a watertight scene; a true opening this small changes
#: the row sum by at most this much.
CLOSED_LOSS = 0.005


def available_memory():
    """Bytes of memory available to this process now (MemAvailable on Linux), or None."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def estimate_memory(n_patches, solver="gauss_seidel"):
    """Peak bytes of the dense transport for n_patches (plus a fixed 200 MB for everything else)."""
    per = PEAK_BYTES_PER_ENTRY.get(solver, DEFAULT_PEAK_BYTES)
    return int(per * n_patches * n_patches + 200e6)


def check_memory(n_patches, solver, max_memory=None):
    """Raise SceneTooLarge before allocating when the dense matrix would not fit.

    max_memory: bytes allowed; default 80% of the memory available now."""
    need = estimate_memory(n_patches, solver)
    if max_memory is None:
        avail = available_memory()
        max_memory = None if avail is None else 0.8 * avail
    if max_memory is not None and need > max_memory:
        raise SceneTooLarge(
            f"{n_patches} patches need about {need / 2**30:.1f} GiB for the dense form-factor matrix "
            f"(solver {solver!r}), but only {max_memory / 2**30:.1f} GiB may be used; "
            f"increase patch_size (patch count falls with its square) or bake fewer objects")
    return need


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
        from .solvers import matvec
        return matvec(self.F, np.asarray(B, dtype=np.float64))

    def row_sums(self):
        return self.F.sum(axis=1, dtype=np.float64)

    def reciprocity_error(self):
        """max |A_i F_ij - A_j F_ji| / max(A_i F_ij): 0 for an exactly reciprocal matrix."""
        G = self.F * self.area[:, None].astype(np.float32)
        return float(np.abs(G - G.T).max() / max(G.max(), 1e-30))

    @property
    def nbytes(self):
        return self.F.nbytes


def symmetrize(F, area):
    """In place: F <- (A F + (A F)^T) / (2 A), the reciprocal average of both directions."""
    a = area.astype(np.float32)[:, None]
    F *= a
    F += F.T.copy()
    F *= 0.5
    F /= a
    return F


def balance(F, area, closed, iterations=200, tol=1e-6):
    """Symmetric scaling G <- D G D (G = A F, so reciprocity is kept) until rows of `closed` patches
    sum to 1 and no row sums above 1. Returns (max row-sum change, iterations used).

    closed: (P,) bool, patches whose whole hemisphere sees scene surfaces (front faces)."""
    a = area.astype(np.float64)
    d = np.ones(len(a))
    s0 = F.sum(axis=1, dtype=np.float64)
    s = s0.copy()
    used = 0
    for used in range(1, iterations + 1):
        need = closed | (s > 1.0)
        err = np.abs(s[need] - 1.0).max() if need.any() else 0.0
        if err < tol:
            break
        step = np.ones_like(d)
        step[need] = 1.0 / np.sqrt(np.maximum(s[need], 1e-30))
        d *= step
        # row sums of D F' D with F'_ij = F_ij, scaled: s_i = d_i * sum_j F_ij d_j * (A_j/A_j)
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
