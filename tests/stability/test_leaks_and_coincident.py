"""Near-coincident surfaces and light leaks at shared edges (docs/stability.md, case 2).

Ray origins are lifted by Scene.ray_epsilon (about 1e-5 of the scene size) above their patch: well
below a 1 mm gap, so a gap still blocks, and above float32 spacing, so no self-hits."""
import numpy as np
import pytest

from radiosity_addon.core import RadiosityWarning, Scene, bake
from tests.support.builders import square
from tests.support.closed_forms import parallel_rectangles

from .cases import form_factor, quiet_bake, receiver_emitter, wall_on_floor

RAY_METHODS = ("raycast", "hemicube", "montecarlo")


@pytest.mark.parametrize("method,tol", [("analytic", 0.005), ("raycast", 0.005), ("hemicube", 0.005),
                                        ("montecarlo", 0.01)])
def test_parallel_squares_1mm_apart(method, tol):
    """F = 0.998006 (closed form) for unit squares 1e-3 apart; rows never exceed 1."""
    truth = parallel_rectangles(1.0, 1.0, 1e-3)
    scene = receiver_emitter(square(0.0, 1.0, True), square(1e-3, 1.0, False))
    value, result = form_factor(scene, method, 0.25)
    assert value == pytest.approx(truth, rel=tol)
    assert result.transport.row_sums().max() <= 1.0 + 1e-6


def test_ray_epsilon_is_far_below_a_1mm_gap():
    scene = receiver_emitter(square(0.0, 1.0, True), square(1e-3, 1.0, False))
    assert scene.ray_epsilon < 1e-4


@pytest.mark.parametrize("method", RAY_METHODS)
@pytest.mark.parametrize("light", ["emitter", "point"])
@pytest.mark.parametrize("thickness", [0.0, 0.01])
def test_wall_on_floor_keeps_the_far_side_dark(method, light, thickness):
    """A wall standing on the floor, light on one side: the floor beyond it sees only the wall's
    black back (or its unlit far face) and the open sky, so its irradiance is exactly 0."""
    scene = wall_on_floor(light, thickness)
    result = quiet_bake(scene, patch_size=0.25, form_factors=method, solver="direct")
    p = result.layout
    lo, hi = p.bounds(result.elements)
    floor = p.face == 0
    far = floor & (lo[:, 0] >= 1.0 + thickness - 1e-9)
    near = floor & (hi[:, 0] <= 1.0 + 1e-9)
    H = result.irradiance[:, 0]
    assert H[near].mean() > 0.1
    assert H[far].max() == 0.0


def test_unaligned_grid_averages_only_the_straddling_patch():
    """Floor cells of 2/7 m: one column of cells straddles the wall. Cells wholly beyond stay at 0;
    the straddling cells, half in the dark, stay well below the brightest lit cell (measured: at
    most 0.55 of it; their lit half, next to the lit wall, is brighter than the average lit cell)."""
    scene = wall_on_floor("emitter", 0.0)
    result = quiet_bake(scene, patch_size=0.3, form_factors="raycast", solver="direct")
    p = result.patches
    floor = p.face == 0
    xmin, xmax = p.corners[:, :, 0].min(axis=1), p.corners[:, :, 0].max(axis=1)
    H = result.irradiance[:, 0]
    beyond = floor & (xmin >= 1.0)
    straddle = floor & (xmin < 1.0) & (xmax > 1.0)
    lit = floor & (xmax <= 1.0)
    assert straddle.any() and beyond.any()
    assert H[beyond].max() == 0.0
    frac = (1.0 - xmin[straddle]) / (xmax[straddle] - xmin[straddle])
    assert np.allclose(frac, 0.5)
    assert H[straddle].max() < 0.75 * H[lit].max()


def test_plate_1mm_above_the_floor_shades_it():
    """A two-sided plate 1 mm above the floor under a ceiling light: the floor under the plate's
    centre gets only what creeps in through the 1 mm slit (< 1% of the open floor's irradiance)."""
    V, faces, rho, em = [], [], [], []

    def add(poly, r, e=(0, 0, 0)):
        faces.append(list(range(len(V), len(V) + len(poly))))
        V.extend(poly)
        rho.append(r)
        em.append(list(e))
    add(square(0.0, 1.0, True), 0.5)                                  # floor
    add(square(1e-3, 0.5, True, 0.25, 0.25), 0.5)                      # plate top
    add(square(1e-3, 0.5, False, 0.25, 0.25), 0.5)                     # plate underside
    add(square(1.0, 1.0, False), 0.0, (10, 10, 10))                    # light, facing down
    scene = Scene(np.array(V, float), faces, rho, em)
    for method in RAY_METHODS:
        result = quiet_bake(scene, patch_size=0.125, form_factors=method, solver="direct")
        p = result.patches
        floor = p.face == 0
        c = p.centroid
        under = floor & (np.abs(c[:, 0] - 0.5) < 0.13) & (np.abs(c[:, 1] - 0.5) < 0.13)
        open_ = floor & ((c[:, 0] < 0.2) | (c[:, 0] > 0.8))
        H = result.irradiance[:, 0]
        assert H[under].max() < 0.01 * H[open_].mean(), method


def test_analytic_warns_when_an_open_scene_has_occlusion():
    """analytic has no shadows; before b3066f7 it warned only when rows summed above 1.02, which an
    open scene never does, so the 59% leak behind the wall went unannounced."""
    scene = wall_on_floor("emitter", 0.0)
    with pytest.warns(RadiosityWarning, match="occlu"):
        result = quiet_bake_warn(scene)
    p = result.patches
    far = (p.face == 0) & (p.corners[:, :, 0].min(axis=1) >= 1.0)
    assert result.irradiance[far, 0].max() > 0       # the leak that the warning announces


def quiet_bake_warn(scene):
    return bake(scene, patch_size=0.25, form_factors="analytic", solver="direct")
