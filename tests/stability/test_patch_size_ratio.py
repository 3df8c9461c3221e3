"""Huge patch-size ratios: tiny patches next to big ones (docs/stability.md, case 6).

Truth: rows of a closed enclosure sum to 1, reciprocity A_i F_ij = A_j F_ji, the furnace
B = E / (1 - rho) on every patch, and closed forms for an open tiny/big pair."""
import numpy as np
import pytest

from tests.support.builders import square
from tests.support.closed_forms import point_to_parallel_rectangle
from tests.support.scenes import closed_box

from .cases import form_factor, quiet_bake, receiver_emitter


@pytest.mark.parametrize("tiny", [2e-3, 2e-4])
@pytest.mark.parametrize("method", ["raycast", "hemicube", "montecarlo"])
def test_tiny_cube_in_a_big_box(method, tiny):
    """1 m box at patch size 0.25 with a tiny cube (side 2 mm / 0.2 mm: area ratios 1.6e4 / 1.6e6)
    and a 1 mm thick plate: rows sum to 1, reciprocity holds, the furnace B = 10 holds everywhere."""
    occ = [((0.5 - tiny / 2,) * 3, (0.5 + tiny / 2,) * 3), ((0.1, 0.1, 0.2), (0.9, 0.9, 0.201))]
    box, _ = closed_box(reflectance=0.9, emission=1.0, occluders=occ)
    result = quiet_bake(box, patch_size=0.25, form_factors=method, solver="direct")
    area = result.patches.area
    assert area.max() / area.min() > 1e4
    rows = result.transport.row_sums()
    np.testing.assert_allclose(rows, 1.0, atol=1e-5)
    assert result.transport.reciprocity_error() < 1e-5
    np.testing.assert_allclose(result.radiosity, 10.0, rtol=1e-4)


@pytest.mark.parametrize("method,tol", [("analytic", 2e-3), ("raycast", 2e-3), ("montecarlo", 0.03),
                                        ("hemicube", 0.03)])
def test_tiny_receiver_under_a_big_emitter(method, tol):
    """1 cm receiver 0.1 m under the centre of a 1 m emitter (area ratio 1e4), one patch each:
    F_tiny->big = 0.96834 from the corner formula; F_big->tiny by reciprocity. Before b3066f7 the
    plain reciprocal average read -50% (Monte Carlo, 1024 rays) and +3.3% (hemicube)."""
    tiny = 0.01
    scene = receiver_emitter(square(0.0, tiny, True, -tiny / 2, -tiny / 2), square(0.1, 1.0, False, -0.5, -0.5))
    truth = point_to_parallel_rectangle(-0.5, 0.5, -0.5, 0.5, 0.1)
    value, result = form_factor(scene, method, 1.0, rays_per_patch=16384)
    assert value == pytest.approx(truth, rel=tol)
    F, A = result.transport.F.astype(np.float64), result.patches.area
    assert A[0] * F[0, 1] == pytest.approx(A[1] * F[1, 0], rel=1e-5)
