"""Conjugate gradient on the symmetric form diag(A / rho) - diag(A) F."""
import numpy as np

from ..util.linalg import matvec
from .monitor import Monitor, Stop, check_system, relative


def solve_conjugate_gradient(F, rho, e, area, x0=None, tol=1e-4, maxiter=2000, callback=None):
    """Preconditioned CG on the symmetrised system (diag(A/rho) - diag(A) F) B = diag(A/rho) e.

    Symmetric because A_i F_ij = A_j F_ji (reciprocity), positive definite because rows of F sum
    to <= 1 < 1/rho. Patches with rho = 0 have B = e and move to the right-hand side. Jacobi
    preconditioner rho/A. Each channel has its own matrix; the three run side by side."""
    check_system(F, rho, e)
    mon = Monitor("conjugate_gradient", tol, maxiter, callback, float(rho.max()))
    area = np.asarray(area, dtype=np.float64)[:, None]
    active = rho > 0
    safe_rho = np.where(active, rho, 1.0)

    def Fx(X):
        return matvec(F, X)

    def M(X):       # symmetric operator on the active unknowns (X zero elsewhere)
        return np.where(active, area / safe_rho * X - area * Fx(X), 0.0)

    fixed = np.where(active, 0.0, e)                       # B on rho = 0 patches
    b = np.where(active, area / safe_rho * e + area * Fx(fixed), 0.0)
    X = np.where(active, e if x0 is None else np.asarray(x0, dtype=np.float64), 0.0)
    r = b - M(X)
    z = np.where(active, safe_rho / area * r, 0.0)
    p = z.copy()
    rz = (r * z).sum(axis=0)
    try:
        for k in range(maxiter or 2000):
            res = relative(np.where(active, safe_rho / area * r, 0.0), e)
            if mon.step(k, res, X + fixed):
                break
            Mp = M(p)
            pMp = (p * Mp).sum(axis=0)
            alpha = np.where(pMp > 0, rz / np.where(pMp > 0, pMp, 1.0), 0.0)
            X += alpha * p
            r -= alpha * Mp
            z = np.where(active, safe_rho / area * r, 0.0)
            rz_new = (r * z).sum(axis=0)
            beta = np.where(rz > 0, rz_new / np.where(rz > 0, rz, 1.0), 0.0)
            p = z + beta * p
            rz = rz_new
    except Stop:
        pass
    B = X + fixed
    return B, mon.finish(F, rho, e, B)
