"""Every solver reaches the direct solution; failures (divergence, non-convergence) are reported."""
import warnings

import numpy as np
import pytest

from radiosity_addon.core import RadiosityWarning, SolverDiverged, bake
from radiosity_addon.core.scenes import closed_box, cornell_box
from radiosity_addon.core.solvers import SOLVERS, residual, solve_jacobi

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


def test_a_small_bright_emitter_does_not_end_the_solve_early():
    """A 0.1 m square of 2000 W/m^2 lights a closed 4 x 3 x 2.5 m room: ||e|| is the emitter's alone,
    so a residual of 1e-4 relative to it left the walls 1.1% short; the bake's tolerance follows the
    reflected light (bake.solve_tolerance) and the default solve is within 0.3% of the direct one."""
    from .builders import SceneBuilder
    b = SceneBuilder()
    b.box((0, 0, 0), (4, 3, 2.5), rho=0.7, outward=False)
    b.box((1.2, 0.8, 0.0), (2.4, 1.8, 0.75), rho=0.5, skip=("bottom",))
    b.face([(1.75, 1.25, 2.45), (1.75, 1.35, 2.45), (1.85, 1.35, 2.45), (1.85, 1.25, 2.45)], 0.0, 2000.0)
    scene = b.scene()
    result = bake(scene, patch_size=0.25)
    assert result.stats["solve_tolerance"] < 1e-5
    exact = result.relight(solver="direct")
    lit = (result.emission.sum(axis=1) == 0) & (exact.radiosity.sum(axis=1) > 0)
    A = result.patch_visible_area[lit]
    B, X = result.radiosity[lit].sum(axis=1), exact.radiosity[lit].sum(axis=1)
    assert abs((A * B).sum() / (A * X).sum() - 1) < 0.003
    assert np.abs(B / X - 1).max() < 0.01
