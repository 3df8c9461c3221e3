"""Jacobi iteration: B <- e + R F B (the Neumann series, one bounce per iteration)."""
import numpy as np

from ..util.linalg import matvec
from .monitor import Monitor, Stop, check_system, relative


def solve_jacobi(F, rho, e, area=None, x0=None, tol=1e-4, maxiter=5000, callback=None):
    """B_{k+1} = e + R F B_k from B_0 = e (the series solution, one bounce per iteration)."""
    check_system(F, rho, e)
    mon = Monitor("jacobi", tol, maxiter, callback, float(rho.max()))
    B = e.copy() if x0 is None else np.array(x0, dtype=np.float64)
    try:
        for k in range(maxiter or 5000):
            Bn = e + rho * matvec(F, B)
            if mon.step(k, relative(Bn - B, e), B):
                break
            B = Bn
        else:
            B = Bn
    except Stop:
        pass
    return B, mon.finish(F, rho, e, B)
