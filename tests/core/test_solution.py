"""The light and the solve (core.solution): the solve's tolerance follows the reflected light."""
import numpy as np

from radiosity_addon.core import bake
from tests.support.builders import SceneBuilder


def test_a_small_bright_emitter_does_not_end_the_solve_early():
    """A 0.1 m square of 2000 W/m^2 lights a closed 4 x 3 x 2.5 m room: ||e|| is the emitter's alone,
    so a residual of 1e-4 relative to it left the walls 1.1% short; the bake's tolerance follows the
    reflected light (solution.solve_tolerance) and the default solve is within 0.3% of the direct one."""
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
