"""The Cornell box against an independent reference: Cycles (references.md, all bounces, no clamping).

Cycles' mean exitant radiance per surface (W m^-2 sr^-1) with the light an Emission of strength 50
in a 130 x 105 mm ceiling hole; our radiosity B maps to radiance B / pi.
"""
import numpy as np
import pytest

from radiosity_addon.core import bake
from radiosity_addon.core.scenes import cornell_box

CYCLES = {
    "back": (0.499, 0.480, 0.414),
    "red": (0.413, 0.039, 0.028),
    "green": (0.103, 0.322, 0.059),
    "ceiling": (0.300, 0.266, 0.207),          # without the hole
    "floor_visible": (0.401, 0.391, 0.338),    # the part not under the blocks
}


def surface_means(result, scene, groups):
    """Area-weighted mean radiance per surface, weighted by each patch's visible area. The floor's
    visible part: the floor under the blocks is either left out of its patches (clustered patches:
    it is buried) or reads B = 0 (pairwise methods), so its mean is the floor's total B*A over the
    floor area minus the blocks' footprints (exact polygon areas)."""
    L = result.radiosity / np.pi
    A = result.patch_visible_area
    means = {}
    for name in ("back", "red", "green", "ceiling"):
        sel = np.isin(result.patch_face, groups[name])
        means[name] = (L[sel] * A[sel, None]).sum(axis=0) / A[sel].sum()
    floor = np.isin(result.patch_face, groups["floor"])
    footprints = sum(scene.face_area[groups[b][0]] for b in ("short_block", "tall_block"))  # tops
    visible_area = scene.face_area[groups["floor"]].sum() - footprints
    means["floor_visible"] = (L[floor] * A[floor, None]).sum(axis=0) / visible_area
    return means


@pytest.mark.parametrize("method,patch_size,tol", [("raycast", 0.04, 0.015), ("montecarlo", 0.06, 0.03)])
def test_cornell_box_matches_cycles(method, patch_size, tol):
    scene, groups = cornell_box()
    result = bake(scene, patch_size=patch_size, form_factors=method)
    for name, mean in surface_means(result, scene, groups).items():
        np.testing.assert_allclose(mean, CYCLES[name], rtol=tol, atol=0.002, err_msg=name)
