"""Block Gauss-Seidel: each block of patches updated with the newest values of the others."""
import numpy as np

from ..util.linalg import matvec
from .monitor import Monitor, Stop, check_system, relative, residual


def solve_gauss_seidel(F, rho, e, area=None, x0=None, tol=1e-4, maxiter=5000, callback=None, block=128):
    """Point Gauss-Seidel (immediate updates, patches in index order), computed block-wise.

    Within a block of `block` patches the forward substitution (I - R L_bb)^-1 is applied as a
    precomputed matrix, so each sweep costs one pass over F, as a Jacobi step does."""
    check_system(F, rho, e)
    mon = Monitor("gauss_seidel", tol, maxiter, callback, float(rho.max()))
    P, C = e.shape
    B = e.copy() if x0 is None else np.array(x0, dtype=np.float64)
    blocks = [(s, min(P, s + block)) for s in range(0, P, block)]
    inv, lower, upper = [], [], []
    for s, t in blocks:
        Fb = F[s:t, s:t].astype(np.float64)
        Lb = np.tril(Fb)                                        # lower part incl. diagonal
        lower.append(Lb)
        upper.append(np.triu(Fb, 1))
        # all channels in one stacked call (one LAPACK dispatch instead of C)
        inv.append(np.linalg.inv(np.eye(t - s)[None] - rho[s:t, :].T[:, :, None] * Lb[None]))
    try:
        res = residual(F, rho, e, B)
        for k in range(maxiter or 5000):
            if mon.step(k, res, B):
                break
            B_old = B.copy()
            for (s, t), Lb, Tb in zip(blocks, lower, inv):
                y = matvec(F[s:t], B) - Lb @ B[s:t]
                rhs = e[s:t] + rho[s:t] * y
                for c in range(C):
                    B[s:t, c] = Tb[c] @ rhs[:, c]
            # after a sweep the residual is exactly rho * (strictly upper part of F) @ (B - B_old):
            # half a pass over F instead of a whole one
            dB = B - B_old
            r = np.empty_like(B)
            for (s, t), Ub in zip(blocks, upper):
                r[s:t] = rho[s:t] * ((matvec(F[s:t, t:], dB[t:]) if t < P else 0.0) + Ub @ dB[s:t])
            res = relative(r, e)
        else:
            mon.step(maxiter, res, B)
    except Stop:
        pass
    return B, mon.finish(F, rho, e, B)
