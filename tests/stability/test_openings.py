"""Small openings and the closure tolerance (docs/stability.md, case 7).

A patch whose probe rays (hemicube weight) are lost at most rays.hemisphere.CLOSED_LOSS (0.5%) counts as
closed and its row is normalised to 1, so edge-grazing rays cannot darken a watertight enclosure.
Truth: a hole in a closed box is physically the same as a black patch (rho 0, E 0) filling it; the
second scene is watertight. A row-sum error delta changes B by about rho / (1 - rho) * delta."""
import numpy as np
import pytest

from radiosity_addon.core import Scene
from tests.support.scenes import closed_box

from .cases import quiet_bake


def box_with_hole(hole, rho, black_patch):
    """1 m box (uniform rho, E = 1, faces inward) with a hole x hole square in the ceiling centre,
    optionally filled by a black patch. The box faces come first in both versions."""
    V, F, R, E = [], [], [], []

    def add(p, r, e):
        F.append(list(range(len(V), len(V) + len(p))))
        V.extend(p)
        R.append(r)
        E.append(e)
    a, b = 0.5 - hole / 2, 0.5 + hole / 2
    for p in ([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], [(0, 0, 0), (0, 0, 1), (1, 0, 1), (1, 0, 0)],
              [(1, 1, 0), (1, 1, 1), (0, 1, 1), (0, 1, 0)], [(0, 1, 0), (0, 1, 1), (0, 0, 1), (0, 0, 0)],
              [(1, 0, 0), (1, 0, 1), (1, 1, 1), (1, 1, 0)]):
        add(p, rho, 1.0)

    def down(x0, x1, y0, y1):
        return [(x0, y0, 1), (x0, y1, 1), (x1, y1, 1), (x1, y0, 1)]
    for q in (down(0, 1, 0, a), down(0, 1, b, 1), down(0, a, a, b), down(b, 1, a, b)):
        add(q, rho, 1.0)
    if black_patch:
        add(down(a, b, a, b), 0.0, 0.0)
    return Scene(np.array(V, float), F, R, E)


def brightness_ratio(hole, rho, method):
    open_ = quiet_bake(box_with_hole(hole, rho, False), patch_size=0.2, form_factors=method, solver="direct")
    shut = quiet_bake(box_with_hole(hole, rho, True), patch_size=0.2, form_factors=method, solver="direct")
    n = open_.scene.n_faces                       # the box's faces, in both scenes

    def box_mean(result):
        box = result.patch_face < n
        return (result.radiosity[box, 0] * result.patch_area[box]).sum() / result.patch_area[box].sum()
    return box_mean(open_) / box_mean(shut) - 1


def test_watertight_box_stays_closed_despite_edge_grazing_rays():
    """The reason for the tolerance: a closed box with an occluder whose edges are hit exactly by
    hemicube pixel rays keeps rows at 1 (furnace B = 1000 at rho 0.999)."""
    box, _ = closed_box(reflectance=0.999, emission=1.0, occluders=[((0.3, 0.3, 0.3), (0.6, 0.6, 0.6))])
    result = quiet_bake(box, patch_size=0.2, form_factors="hemicube", solver="direct")
    np.testing.assert_allclose(result.radiosity, 1000.0, rtol=2e-3)


@pytest.mark.parametrize("method", ["raycast", "montecarlo", "hemicube"])
def test_tiny_hole_is_like_a_black_patch(method):
    """2 cm hole, rho 0.9: the trapped light is below 0.1% (measured 0.06%)."""
    assert abs(brightness_ratio(0.02, 0.9, method)) < 1e-3


@pytest.mark.parametrize("method", ["raycast", "hemicube"])
def test_small_hole_is_like_a_black_patch_at_high_reflectance(method):
    """5 cm hole, rho 0.99, where the amplification rho / (1 - rho) is 99. Before b3066f7 patches
    losing <= 0.5% counted as closed and this read +4.1% (+16% for a 10 cm hole)."""
    assert abs(brightness_ratio(0.05, 0.99, method)) < 0.01
