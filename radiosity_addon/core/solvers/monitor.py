"""What every solver shares: SolveInfo (the report), Monitor (residual checks, callback, stall and
divergence detection, the iteration limit), residuals and the input check."""
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidScene, RadiosityWarning, SolverDiverged
from ..util.linalg import matvec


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


class Stop(Exception):
    pass


def residual(F, rho, e, B):
    """Relative residual max_c ||e_c - B_c + rho_c (F B)_c|| / ||e_c||, float32 products (fast; its
    floor is about 2e-7 / (1 - rho))."""
    return relative(e - B + rho * matvec(F, B), e)


def exact_residual(F, rho, e, B, block=512):
    """The same relative residual with F converted to float64 block by block: the true residual of
    B for this (float32) matrix. Costs one conversion pass over F."""
    FB = np.empty_like(B)
    for s in range(0, len(F), block):
        FB[s:s + block] = F[s:s + block].astype(np.float64) @ B
    return relative(e - B + rho * FB, e)


def relative(r, e):
    en = np.linalg.norm(e, axis=0)
    live = en > 0
    if not live.any():
        return 0.0
    return float((np.linalg.norm(r, axis=0)[live] / en[live]).max())


class Monitor:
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
            raise Stop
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


def check_system(F, rho, e):
    if F.shape[0] != F.shape[1] or rho.shape != e.shape or e.shape[0] != F.shape[0]:
        raise InvalidScene(f"solver inputs disagree: F {F.shape}, rho {rho.shape}, e {e.shape}")
    if (rho >= 1).any() or (rho < 0).any():
        raise InvalidScene("reflectance must be in [0, 1) for the radiosity system to be solvable")
