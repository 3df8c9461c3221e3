"""Reflectance near 1 (docs/stability.md, case 5): 0.999 works, 1.0 is refused.

Furnace truth: a closed enclosure with uniform E and rho has B = E / (1 - rho) everywhere (1000 E for
rho = 0.999), also with occluders. A row-sum error delta is amplified by about rho / (1 - rho)."""
import warnings

import numpy as np
import pytest

from radiosity_addon.core import InvalidScene, RadiosityWarning, Scene, bake
from radiosity_addon.core.solvers import SOLVERS
from tests.support.scenes import closed_box

from .cases import quiet_bake

OCCLUDER = [((0.3, 0.3, 0.3), (0.6, 0.6, 0.6))]


def test_reflectance_1_is_refused_by_the_scene():
    with pytest.raises(InvalidScene, match="0.999"):
        closed_box(reflectance=1.0)
    box, _ = closed_box(reflectance=0.5)
    rho = box.reflectance.copy()
    rho[3, 1] = 1.0                                   # one channel of one face is enough
    with pytest.raises(InvalidScene, match="face 3"):
        Scene(box.vertices, box.faces, rho, box.emission)


@pytest.mark.parametrize("name", list(SOLVERS))
def test_reflectance_1_is_refused_by_every_solver(name):
    F = np.full((4, 4), 0.25, dtype=np.float32)
    with pytest.raises(InvalidScene):
        SOLVERS[name](F, np.ones((4, 3)), np.ones((4, 3)), np.ones(4))


@pytest.mark.parametrize("method", ["raycast", "hemicube", "montecarlo"])
@pytest.mark.parametrize("solver", ["direct", "conjugate_gradient"])
def test_reflectance_0999_furnace(method, solver):
    box, _ = closed_box(reflectance=0.999, emission=1.0, occluders=OCCLUDER)
    # CG's float32 products floor the true residual near 2e-7 / (1 - rho) = 2e-4: ask for 1e-3
    tolerance = {"direct": 1e-6, "conjugate_gradient": 1e-3}[solver]
    result = quiet_bake(box, patch_size=0.2, form_factors=method, solver=solver, tolerance=tolerance)
    assert result.stats["converged"] and result.stats["residual"] <= tolerance * 1.5
    np.testing.assert_allclose(result.radiosity, 1000.0, rtol=2e-3)


def test_reflectance_0999_jacobi_warns_instead_of_pretending():
    """Jacobi needs about ln(1e-4)/ln(0.999) = 9,200 steps; its default limit is 5,000: it warns
    and reports converged = False (measured residual 6.7e-3)."""
    box, _ = closed_box(reflectance=0.999, emission=1.0, occluders=OCCLUDER)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = bake(box, patch_size=0.2, form_factors="raycast", solver="jacobi")
    assert not result.stats["converged"]
    assert any(issubclass(w.category, RadiosityWarning) and "converge" in str(w.message) for w in caught)
    assert result.radiosity.max() < 1000.0             # partial Neumann sums approach from below
