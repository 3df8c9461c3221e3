"""Every solver (core.solvers) reaches the direct solution; failures (divergence, non-convergence)
are reported."""
import warnings

import numpy as np
import pytest

from radiosity_addon.core import RadiosityWarning, SolverDiverged, bake
from radiosity_addon.core.solvers import SOLVERS
from radiosity_addon.core.solvers.jacobi import solve_jacobi
from radiosity_addon.core.solvers.monitor import residual
from tests.support.scenes import closed_box, cornell_box

ITERATIVE = ["jacobi", "gauss_seidel", "southwell", "conjugate_gradient"]


@pytest.fixture(scope="module")
def cornell():
    scene, _ = cornell_box()
    reference = bake(scene, patch_size=0.09, solver="direct")
    return scene, reference


@pytest.mark.parametrize("solver", ITERATIVE)
def test_solver_reaches_direct_solution(cornell, solver):
    scene, reference = cornell
    tol = 1e-6
    result = reference.relight(solver=solver, tolerance=tol)
    assert result.stats["converged"]
    assert result.stats["residual"] <= tol
    # error <= residual / (1 - rho_max) in the residual's norm
    err = np.linalg.norm(result.radiosity - reference.radiosity, axis=0) / np.linalg.norm(reference.radiosity, axis=0)
    assert err.max() <= tol / (1 - 0.73) * 1.5


def test_direct_solution_satisfies_the_radiosity_equation(cornell):
    _, ref = cornell
    B, rho = ref.radiosity, ref.reflectance
    e = ref.emission + rho * ref.direct_irradiance
    assert residual(ref.transport.F, rho, e, B) < 1e-7     # float32 products


def test_jacobi_is_the_series_solution():
    """Jacobi from B0 = e after k steps equals e + RFe + ... + (RF)^k e (lecture's series view)."""
    rng = np.random.default_rng(0)
    P = 30
    F = rng.random((P, P)).astype(np.float32)
    np.fill_diagonal(F, 0)
    F /= F.sum(axis=1, keepdims=True) * 1.1
    rho = np.full((P, 3), 0.8)
    e = rng.random((P, 3))
    series, term = e.copy(), e.copy()
    for _ in range(5):
        term = rho * (F.astype(np.float64) @ term)
        series += term
    B, info = solve_jacobi(F, rho, e, maxiter=5, tol=1e-300)   # 5 iterations = 5 bounces
    np.testing.assert_allclose(B, series, rtol=1e-6)


def _overestimated(factor):
    """A real closed-box F scaled by `factor` (> 1: spectral radius of RF can exceed 1)."""
    scene, _ = closed_box(reflectance=0.9)
    r = bake(scene, patch_size=0.25, form_factors="analytic", solver="direct")
    return r.transport.F * np.float32(factor), r.reflectance, r.emission, r.patch_area


@pytest.mark.parametrize("solver", ["jacobi", "gauss_seidel", "southwell"])
def test_divergence_is_detected(solver):
    F, rho, e, A = _overestimated(1.2)         # spectral radius 0.9 * 1.2 = 1.08
    with pytest.raises(SolverDiverged, match="diverged"):
        SOLVERS[solver](F, rho, e, A, tol=1e-6, maxiter=20000)


def test_non_convergence_is_reported():
    F, rho, e, A = _overestimated(1.0)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        B, info = SOLVERS["jacobi"](F, rho, e, A, tol=1e-9, maxiter=10)
    assert not info.converged
    assert any(issubclass(x.category, RadiosityWarning) and "did not converge" in str(x.message) for x in w)
