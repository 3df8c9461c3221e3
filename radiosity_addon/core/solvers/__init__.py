"""Solvers of the radiosity system B = e + rho * (F @ B), i.e. (I - R F) B = e with R = diag(rho).

All solvers share one calling convention (as scipy.sparse.linalg does):

    B, info = solve(F, rho, e, area, x0=None, tol=1e-4, maxiter=None, callback=None)

F: (P,P) float32 form factors; rho: (P,3) reflectance; e: (P,3) emitted radiosity plus reflected
direct light (W/m^2); area: (P,) m^2. The three colour channels are solved together. `tol` bounds
the relative residual max_c ||e_c - (I - R_c F) B_c||_2 / ||e_c||_2, the same measure for every
solver; the error in B is at most about residual / (1 - rho_max) of ||B||.

callback(iteration, residual, B) is called after each iteration (each batch of shots for southwell);
returning False stops the solve (the caller raises Cancelled). Failure is reported, never hidden:
a growing residual raises SolverDiverged; hitting maxiter warns (RadiosityWarning) and returns
info.converged = False.

The lecture's series view: Jacobi started from B = e produces the partial sums of the Neumann
series B = e + RFe + (RF)^2 e + ...; iteration k has added the k-th bounce of light. It converges
because the spectral radius of RF is at most max rho < 1 when rows of F sum to at most 1.
"""
from ..errors import InvalidScene
from .conjugate_gradient import solve_conjugate_gradient
from .direct import solve_direct
from .gauss_seidel import solve_gauss_seidel
from .jacobi import solve_jacobi
from .monitor import SolveInfo, exact_residual, residual
from .southwell import solve_southwell

__all__ = ["SOLVERS", "SolveInfo", "exact_residual", "residual", "solve"]


SOLVERS = {
    "direct": solve_direct,
    "jacobi": solve_jacobi,
    "gauss_seidel": solve_gauss_seidel,
    "southwell": solve_southwell,
    "conjugate_gradient": solve_conjugate_gradient,
}


def solve(name, F, rho, e, area, **kwargs):
    if name not in SOLVERS:
        raise InvalidScene(f"unknown solver {name!r}; choose from " + ", ".join(SOLVERS))
    return SOLVERS[name](F, rho, e, area, **kwargs)
