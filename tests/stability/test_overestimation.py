"""Form factors that are too large: spectral radius of R F above 1 (docs/stability.md, case 4).

F is built by hand: a real, balanced F of a closed box (rows sum to 1, so the spectral radius of
R F is exactly rho for uniform rho) scaled by a factor s, giving spectral radius rho * s. The solvers
are called directly from radiosity_addon.core.solvers, bypassing bake()'s row balancing."""
import warnings

import numpy as np
import pytest

from radiosity_addon.core import RadiosityWarning, Scene, SolverDiverged
from radiosity_addon.core.solvers import SOLVERS
from tests.support.scenes import closed_box

from .cases import quiet_bake, spectral_radius

RHO = 0.98
ITERATIVE = ("jacobi", "gauss_seidel", "southwell", "conjugate_gradient")


@pytest.fixture(scope="module")
def system():
    box, _ = closed_box(reflectance=RHO, emission=0.0, occluders=[((0.3, 0.3, 0.3), (0.6, 0.6, 0.6))])
    emission = np.zeros((box.n_faces, 3))
    emission[1] = 1.0
    scene = Scene(box.vertices, box.faces, box.reflectance, emission)
    result = quiet_bake(scene, patch_size=0.2, form_factors="raycast", solver="direct")
    F = result.transport.F
    assert np.allclose(F.sum(axis=1), 1.0, atol=1e-5)                  # closed: rows sum to 1
    return F, result.reflectance, result.emission, result.patches.area


def scaled(F, s):
    return (F.astype(np.float64) * s).astype(np.float32)


@pytest.mark.parametrize("s", [1.05, 1.15])
def test_spectral_radius_is_rho_times_scale(system, s):
    F, rho, _, _ = system
    assert spectral_radius(rho[:, :1] * scaled(F, s).astype(np.float64)) == pytest.approx(RHO * s, rel=1e-4)


@pytest.mark.parametrize("s", [1.05, 1.15])
@pytest.mark.parametrize("name", ITERATIVE)
def test_iterative_solvers_never_report_convergence_above_spectral_radius_1(system, s, name):
    F, rho, e, area = system
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            _, info = SOLVERS[name](scaled(F, s), rho, e, area, tol=1e-4)
        except SolverDiverged as exc:
            assert "spectral radius" in str(exc)
            return
    assert not info.converged
    assert any(issubclass(w.category, RadiosityWarning) for w in caught)


@pytest.mark.parametrize("s", [1.05, 1.15])
def test_jacobi_raises_solver_diverged(system, s):
    F, rho, e, area = system
    with pytest.raises(SolverDiverged):
        SOLVERS["jacobi"](scaled(F, s), rho, e, area, tol=1e-4)


@pytest.mark.parametrize("s", [1.05, 1.15])
def test_direct_solver_refuses_spectral_radius_above_1(system, s):
    """The exact solution of (I - R F) B = e is negative here (measured before b3066f7: B in
    [-5.7, -4.4] at s = 1.05, returned silently); a non-negative e and F with a negative B prove
    that no physical equilibrium exists."""
    F, rho, e, area = system
    with pytest.raises(SolverDiverged):
        SOLVERS["direct"](scaled(F, s), rho, e, area, tol=1e-4)


def test_two_percent_too_large_is_still_solvable_but_slow(system):
    """s = 1.02: spectral radius 0.9996 < 1. The exact answer (LU) is finite and positive; CG gets it;
    Jacobi does not converge in 5,000 steps and says so."""
    F, rho, e, area = system
    Fs = scaled(F, 1.02)
    B_lu, _ = SOLVERS["direct"](Fs, rho, e, area)
    assert B_lu.min() > 0
    B_cg, info = SOLVERS["conjugate_gradient"](Fs, rho, e, area, tol=1e-3)
    assert info.converged                 # (its float32 products floor the true residual near 6e-5)
    assert np.abs(B_cg - B_lu).max() / B_lu.max() < 1e-3
    with pytest.warns(RadiosityWarning):
        _, info = SOLVERS["jacobi"](Fs, rho, e, area, tol=1e-4, maxiter=5000)
    assert not info.converged


def test_bake_keeps_every_row_sum_at_most_1():
    """bake()'s automatic fix: whatever the raw estimates (rows reach 1.35 with the hemicube and 1.02
    with Monte Carlo here), the transport is rescaled symmetrically so no row exceeds 1, hence the
    spectral radius is at most max rho."""
    box, _ = closed_box(reflectance=0.9, emission=1.0, occluders=[((0.45, 0.45, 0.45), (0.452, 0.452, 0.452))])
    for method in ("raycast", "hemicube", "montecarlo"):
        result = quiet_bake(box, patch_size=0.25, form_factors=method, solver="direct")
        assert result.transport.row_sums().max() <= 1.0 + 1e-6, method
        rho = result.reflectance[:, :1]
        assert spectral_radius(rho * result.transport.F.astype(np.float64), 500) <= 0.9 + 1e-5
