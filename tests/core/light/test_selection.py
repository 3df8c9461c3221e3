"""Which emitting surfaces are sampled like lights (core/light/selection.py), against closed forms."""
import numpy as np
import pytest

from radiosity_addon.core import Scene, bake
from radiosity_addon.core.discretize.clusters import cluster
from radiosity_addon.core.discretize.elements import make_elements
from radiosity_addon.core.light.selection import LIGHT_AREA, bright_emitters
from tests.support.closed_forms import point_to_parallel_rectangle


def _grid(V, F, x0, y0, x1, y1, z, n, down=False):
    """An n x n grid of quads over [x0,x1] x [y0,y1] at height z, facing +z (or -z)."""
    base = len(V)
    xs, ys = np.linspace(x0, x1, n + 1), np.linspace(y0, y1, n + 1)
    V.extend((x, y, z) for y in ys for x in xs)
    for j in range(n):
        for i in range(n):
            a = base + j * (n + 1) + i
            q = [a, a + 1, a + n + 2, a + n + 1]
            F.append(q[::-1] if down else q)


def _panel_over_floor(floor_grid=8, panel_grid=1, exitance=10.0, height=0.8, side=0.6, floor=2.0):
    """A black emitting square panel (side m, facing down) `height` m over a grey floor (floor x floor
    m, 8% of the scene's area for the defaults), nothing else: the floor's irradiance is exactly
    exitance x the point-to-rectangle form factor (no light comes back from the black panel)."""
    V, F = [], []
    _grid(V, F, -floor / 2, -floor / 2, floor / 2, floor / 2, 0.0, floor_grid)
    n_floor = len(F)
    _grid(V, F, -side / 2, -side / 2, side / 2, side / 2, height, panel_grid, down=True)
    n_panel = len(F) - n_floor
    rho = [[0.5] * 3] * n_floor + [[0.0] * 3] * n_panel
    emit = [[0.0] * 3] * n_floor + [[exitance] * 3] * n_panel
    return Scene(np.array(V, float), F, rho, emit)


@pytest.mark.parametrize("floor_grid, panel_grid", [(1, 1), (8, 4)])
def test_a_large_emitter_lights_the_floor_as_its_closed_form(floor_grid, panel_grid):
    """A 0.6 m panel 0.8 m over a 2 m floor is 8% of the scene's area, more than LIGHT_AREA: it is
    still sampled like a light (its exitance is far above the scene's mean), so the floor's
    irradiance at 200 points is its exact form factor times the exitance. Read by the gather's rays
    it was 2.2% rms and 9% at worst off."""
    M, h, s, L = 10.0, 0.8, 0.6, 2.0
    scene = _panel_over_floor(floor_grid, panel_grid, M, h, s, L)
    assert s * s / (s * s + L * L) > LIGHT_AREA
    res = bake(scene)
    xy = np.random.default_rng(0).uniform(-0.95 * L / 2, 0.95 * L / 2, (200, 2))
    H = res.irradiance_at(np.column_stack([xy, np.zeros(200)]), np.tile([0.0, 0.0, 1.0], (200, 1)))
    exact = np.array([M * point_to_parallel_rectangle(-s / 2 - x, s / 2 - x, -s / 2 - y, s / 2 - y, h) for x, y in xy])
    rel = H / exact[:, None] - 1
    assert np.sqrt(np.mean(rel ** 2)) < 0.002
    assert np.abs(rel).max() < 0.01
    # the solve's patches see it too: the floor's mean radiosity is rho times its mean irradiance
    floor = res.patches.normal[:, 2] > 0.5
    mean_H = (res.irradiance[floor, 0] * res.patches.area[floor]).sum() / res.patches.area[floor].sum()
    xs = np.linspace(-L / 2, L / 2, 101)
    xm = 0.5 * (xs[1:] + xs[:-1])
    grid = np.array([[point_to_parallel_rectangle(-s / 2 - x, s / 2 - x, -s / 2 - y, s / 2 - y, h) for x in xm]
                     for y in xm])
    assert mean_H == pytest.approx(M * grid.mean(), rel=0.01)


def test_emission_spread_over_the_scene_stays_in_the_form_factors():
    """Every surface glowing alike (a furnace): no emitter is brighter than the scene's mean, so none
    large is taken for a light (their exact columns would cost rays for nothing); a small one is."""
    V, F = [], []
    _grid(V, F, 0, 0, 1, 1, 0.0, 4)
    _grid(V, F, 0.4, 0.4, 0.6, 0.6, 0.5, 1, down=True)
    n = len(F)
    scene = Scene(np.array(V, float), F, np.full((n, 3), 0.5), np.full((n, 3), 1.0))
    elements = make_elements(scene, 0.1)
    patches = cluster(scene, elements, 0.1)
    emitters, is_light = bright_emitters(scene, elements, patches)
    small = patches.face >= 16
    assert len(emitters) == 1 and is_light[small].all() and not is_light[~small].any()
