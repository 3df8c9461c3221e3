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
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from .errors import InvalidScene, RadiosityWarning, SolverDiverged
from .transport import matvec


@dataclass
class SolveInfo:
    solver: str
    iterations: int = 0
    residual: float = float("nan")
    converged: bool = False
    seconds: float = 0.0
    history: list = field(default_factory=list)   # (iteration, residual, seconds since start)


#: Monitor checks without a 1% improvement after which a solve counts as stalled.
STALL_STEPS = 100


class _Stop(Exception):
    pass


def residual(F, rho, e, B):
    """Relative residual max_c ||e_c - B_c + rho_c (F B)_c|| / ||e_c||, float32 products (fast; its
    floor is about 2e-7 / (1 - rho))."""
    return _relative(e - B + rho * matvec(F, B), e)


def exact_residual(F, rho, e, B, block=512):
    """The same relative residual with F converted to float64 block by block: the true residual of
    B for this (float32) matrix. Costs one conversion pass over F."""
    FB = np.empty_like(B)
    for s in range(0, len(F), block):
        FB[s:s + block] = F[s:s + block].astype(np.float64) @ B
    return _relative(e - B + rho * FB, e)


def _relative(r, e):
    en = np.linalg.norm(e, axis=0)
    live = en > 0
    if not live.any():
        return 0.0
    return float((np.linalg.norm(r, axis=0)[live] / en[live]).max())


class _Monitor:
    """Tracks residuals: history, convergence, divergence, callback."""

    def __init__(self, name, tol, maxiter, callback, rho_max=0.0):
        self.info = SolveInfo(solver=name)
        # float32 products cannot resolve residuals much below this: stalls above it are slow
        # convergence, not rounding
        self.floor = 1e-6 / max(1e-3, 1.0 - rho_max)
        self.tol, self.maxiter, self.callback = tol, maxiter, callback
        self.t0 = time.perf_counter()
        self.best = np.inf
        self.best_step = 0
        self.steps = 0
        self.first = None
        self.stalled = False

    def step(self, k, res, B):
        info = self.info
        info.iterations, info.residual = k, res
        info.history.append((k, res, time.perf_counter() - self.t0))
        growing = self.first is not None and (
            (res > 1e3 * max(self.first, 1e-300) and res > 1e3 * self.best)
            or (self.steps + 1 - self.best_step >= STALL_STEPS and res > 2 * self.best))
        if not np.isfinite(res) or growing:
            rate = _rate(info.history)
            raise SolverDiverged(
                f"{info.solver} diverged: residual grew to {res:.3g} after {k} iterations (about "
                f"x{rate:.4g} per iteration). The spectral radius of R F is >= 1: form factors are "
                "overestimated (row sums above 1) or reflectance is too close to 1")
        if self.first is None:
            self.first = res
        self.steps += 1
        if res < 0.99 * self.best:
            self.best, self.best_step = res, self.steps
        if self.callback is not None and self.callback(k, res, B) is False:
            raise _Stop
        if res <= self.tol:
            info.converged = True
            return True
        if self.steps - self.best_step >= STALL_STEPS and res < self.floor:
            self.stalled = True        # rounding floor of the float32 matrix reached
            return True
        return False

    def finish(self, F=None, rho=None, e=None, B=None):
        """Close the record; with the system given, report its exact residual, and a solve the
        float32 products took for converged but that is not counts as not converged."""
        info = self.info
        if B is not None:
            info.residual = exact_residual(F, rho, e, B)
            if info.converged and info.residual > 1.5 * self.tol:
                info.converged = False
                self.stalled = True
        info.seconds = time.perf_counter() - self.t0
        if not info.converged and self.stalled:
            warnings.warn(
                f"{info.solver} stalled at residual {info.residual:.3g} > tolerance {self.tol:.3g} after "
                f"{info.iterations} iterations: its float32 products cannot resolve a smaller residual "
                "here (about 2e-7 / (1 - rho)); loosen the tolerance or use the direct solver",
                RadiosityWarning, stacklevel=3)
        elif not info.converged:
            rate = _rate(info.history)
            warnings.warn(
                f"{info.solver} did not converge: residual {info.residual:.3g} > tolerance {self.tol:.3g} "
                f"after {info.iterations} iterations (residual falls x{rate:.6g} per iteration); "
                "the result is approximate. Use the direct or conjugate_gradient solver, or lower "
                "reflectances", RadiosityWarning, stacklevel=3)
        return info


def _rate(history, last=20):
    h = [r for _, r, _ in history[-last:] if r > 0]
    if len(h) < 2:
        return float("nan")
    return float((h[-1] / h[0]) ** (1.0 / (len(h) - 1)))


def _check(F, rho, e):
    if F.shape[0] != F.shape[1] or rho.shape != e.shape or e.shape[0] != F.shape[0]:
        raise InvalidScene(f"solver inputs disagree: F {F.shape}, rho {rho.shape}, e {e.shape}")
    if (rho >= 1).any() or (rho < 0).any():
        raise InvalidScene("reflectance must be in [0, 1) for the radiosity system to be solvable")


def solve_direct(F, rho, e, area=None, x0=None, tol=1e-4, maxiter=None, callback=None):
    """LU solve of (I - R F) B = e per channel in float64; exact up to rounding."""
    _check(F, rho, e)
    mon = _Monitor("direct", tol, 1, callback)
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
    except _Stop:
        pass
    mon.info.converged = True
    return B, mon.finish(F, rho, e, B)


def solve_jacobi(F, rho, e, area=None, x0=None, tol=1e-4, maxiter=5000, callback=None):
    """B_{k+1} = e + R F B_k from B_0 = e (the series solution, one bounce per iteration)."""
    _check(F, rho, e)
    mon = _Monitor("jacobi", tol, maxiter, callback, float(rho.max()))
    B = e.copy() if x0 is None else np.array(x0, dtype=np.float64)
    try:
        for k in range(maxiter or 5000):
            Bn = e + rho * matvec(F, B)
            if mon.step(k, _relative(Bn - B, e), B):
                break
            B = Bn
        else:
            B = Bn
    except _Stop:
        pass
    return B, mon.finish(F, rho, e, B)


def solve_gauss_seidel(F, rho, e, area=None, x0=None, tol=1e-4, maxiter=5000, callback=None, block=128):
    """Point Gauss-Seidel (immediate updates, patches in index order), computed block-wise.

    Within a block of `block` patches the forward substitution (I - R L_bb)^-1 is applied as a
    precomputed matrix, so each sweep costs one pass over F, as a Jacobi step does."""
    _check(F, rho, e)
    mon = _Monitor("gauss_seidel", tol, maxiter, callback, float(rho.max()))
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
            res = _relative(r, e)
        else:
            mon.step(maxiter, res, B)
    except _Stop:
        pass
    return B, mon.finish(F, rho, e, B)


def solve_southwell(F, rho, e, area, x0=None, tol=1e-4, maxiter=None, callback=None, check_every=None):
    """Progressive refinement (Cohen et al. 1988): repeatedly shoot the patch with the most unshot
    power A_i * sum_c U_i. The unshot radiosity U is exactly the residual of the system.

    One iteration = one shot; the callback runs every `check_every` shots (default P/8), which is
    what the progressive preview shows."""
    _check(F, rho, e)
    P = len(e)
    area = np.asarray(area, dtype=np.float64)
    maxiter = maxiter or 200 * P + 1000
    check_every = check_every or max(1, P // 8)
    mon = _Monitor("southwell", tol, maxiter, callback, float(rho.max()))
    if x0 is None:
        B = e.copy()
        U = e.copy()
    else:
        B = np.array(x0, dtype=np.float64)
        U = e - B + rho * matvec(F, B)
    power = (np.abs(U) * area[:, None]).sum(axis=1)
    FT = np.ascontiguousarray(F.T)     # columns of F as rows: a shot reads contiguous memory
    en = np.linalg.norm(e, axis=0)
    live = en > 0
    shots = 0
    try:
        while True:
            if shots % check_every == 0:
                res = float((np.linalg.norm(U, axis=0)[live] / en[live]).max()) if live.any() else 0.0
                if mon.step(shots, res, B) or shots >= maxiter:
                    break
            i = int(np.argmax(power))
            u = U[i].copy()
            U[i] = 0.0
            power[i] = 0.0
            col = FT[i]
            dB = col[:, None] * u[None, :]
            dB *= rho
            B += dB
            U += dB
            power += area * col * (rho @ np.abs(u))
            shots += 1
    except _Stop:
        pass
    return B, mon.finish(F, rho, e, B)


def solve_conjugate_gradient(F, rho, e, area, x0=None, tol=1e-4, maxiter=2000, callback=None):
    """Preconditioned CG on the symmetrised system (diag(A/rho) - diag(A) F) B = diag(A/rho) e.

    Symmetric because A_i F_ij = A_j F_ji (reciprocity), positive definite because rows of F sum
    to <= 1 < 1/rho. Patches with rho = 0 have B = e and move to the right-hand side. Jacobi
    preconditioner rho/A. Each channel has its own matrix; the three run side by side."""
    _check(F, rho, e)
    mon = _Monitor("conjugate_gradient", tol, maxiter, callback, float(rho.max()))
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
            res = _relative(np.where(active, safe_rho / area * r, 0.0), e)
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
    except _Stop:
        pass
    B = X + fixed
    return B, mon.finish(F, rho, e, B)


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
