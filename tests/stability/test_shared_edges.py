"""Shared edges and the singular kernel (docs/stability.md, case 3).

The point-to-polygon kernel is singular where receiver and emitter touch: a centroid rule gives
0.318 instead of 0.200 for adjacent unit-cube faces (row sum 1.59). The pairwise integrator refines
its receiver quadrature near contact; the truth is Howell's closed form."""
import numpy as np
import pytest

from tests.support.closed_forms import perpendicular_rectangles
from tests.support.scenes import closed_box

from .cases import form_factor, quiet_bake, receiver_emitter

EXACT = perpendicular_rectangles(1.0, 1.0, 1.0)          # 0.200044


def perpendicular(w=1.0, h=1.0, l=1.0):
    """Receiver floor (width w along y, facing +z) and emitting wall (height h, facing +y), sharing
    the edge y = z = 0 of length l."""
    return receiver_emitter([(0, 0, 0), (l, 0, 0), (l, w, 0), (0, w, 0)],
                            [(0, 0, 0), (0, 0, h), (l, 0, h), (l, 0, 0)])


@pytest.mark.parametrize("method", ["analytic", "raycast"])
@pytest.mark.parametrize("patch_size", [1.0, 0.5, 0.25, 0.1])
def test_exact_methods_at_a_shared_edge(method, patch_size):
    value, result = form_factor(perpendicular(), method, patch_size)
    assert value == pytest.approx(EXACT, rel=1e-3)
    assert result.transport.row_sums().max() <= 1.0 + 1e-6


@pytest.mark.parametrize("method,tol", [("hemicube", 0.01), ("montecarlo", 0.02)])
def test_sampling_methods_at_a_shared_edge(method, tol):
    value, _ = form_factor(perpendicular(), method, 0.25, seed=1)
    assert value == pytest.approx(EXACT, rel=tol)


def test_unequal_perpendicular_rectangles():
    """w = 0.5, h = 2, l = 1: a long thin wall next to a narrow floor strip."""
    truth = perpendicular_rectangles(1.0, 0.5, 2.0)
    value, _ = form_factor(perpendicular(w=0.5, h=2.0), "analytic", 0.25)
    assert value == pytest.approx(truth, rel=1e-3)


def test_unit_cube_one_patch_per_face_is_not_the_centroid_rule():
    """Adjacent faces 0.200044 (centroid rule: 0.318), opposite 0.199825, each row sums to 1."""
    scene, _ = closed_box(reflectance=0.5, emission=1.0)
    result = quiet_bake(scene, patch_size=1.0, form_factors="analytic", solver="direct")
    F = result.transport.F.astype(np.float64)
    n = result.patches.normal
    adjacent = np.abs(n @ n.T) < 0.5
    opposite = (n @ n.T) < -0.5
    assert np.allclose(F[adjacent], EXACT, rtol=1e-3)
    assert np.allclose(F[opposite], 0.199825, rtol=1e-3)
    assert np.allclose(F.sum(axis=1), 1.0, atol=1e-5)
    # furnace: B = E / (1 - rho)
    assert np.allclose(result.radiosity, 2.0, rtol=1e-4)
