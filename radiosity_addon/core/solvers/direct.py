"""Direct solve: LU of (I - R F) per channel."""
import numpy as np

from ..errors import SolverDiverged
from .monitor import Monitor, Stop, check_system, exact_residual


def solve_direct(F, rho, e, area=None, x0=None, tol=1e-4, maxiter=None, callback=None):
    """LU solve of (I - R F) B = e per channel in float64; exact up to rounding."""
    check_system(F, rho, e)
    mon = Monitor("direct", tol, 1, callback)
    P = len(e)
    B = np.empty_like(e)
    for c in range(e.shape[1]):
        M = F.astype(np.float64)
        M *= -rho[:, c:c + 1]
        M[np.diag_indices(P)] += 1.0
        B[:, c] = np.linalg.solve(M, e[:, c])
        del M
    if (e >= 0).all() and (F >= 0).all() and B.min() < -1e-9 * max(np.abs(B).max(), 1e-300):
        raise SolverDiverged(
            f"direct: the exact solution has negative radiosity (min {B.min():.3g}): the spectral radius "
            "of R F is above 1, so the system describes no physical equilibrium; form factors are "
            "overestimated (row sums above 1) or reflectance is too close to 1")
    try:
        mon.step(1, exact_residual(F, rho, e, B), B)
    except Stop:
        pass
    mon.info.converged = True
    return B, mon.finish(F, rho, e, B)
