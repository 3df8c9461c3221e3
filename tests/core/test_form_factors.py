"""Form factors against closed forms, measured through the public API: a black receiver facing an
emitter of exitance 1 has face_irradiance equal to its form factor to the emitter."""
import numpy as np
import pytest

from radiosity_addon.core import bake
from radiosity_addon.core.formfactors.kernel import point_to_polygon

from .closed_forms import (coaxial_discs, disc, parallel_rectangles, perpendicular_rectangles,
                           rectangle_solid_angle_from_corner, square, two_polygon_scene)

# method -> allowed relative error (issue targets) at moderate patch sizes
TOLERANCE = {"analytic": 0.005, "raycast": 0.005, "montecarlo": 0.02, "hemicube": 0.05}


def measured(scene, method, patch_size):
    result = bake(scene, patch_size=patch_size, form_factors=method, solver="direct")
    return result.face_irradiance[0, 0], result


@pytest.mark.parametrize("method", list(TOLERANCE))
def test_parallel_unit_squares(method):
    truth = parallel_rectangles(1, 1, 1)
    assert abs(truth - 0.199825) < 1e-6
    scene = two_polygon_scene(square(0.0), square(1.0, up=False))
    value, _ = measured(scene, method, 0.125)
    assert value == pytest.approx(truth, rel=TOLERANCE[method])


@pytest.mark.parametrize("method", ["analytic", "raycast", "montecarlo"])
def test_parallel_rectangles_unequal_sides(method):
    a, b, c = 1.0, 2.0, 0.5
    rec = np.array([(0, 0, 0), (a, 0, 0), (a, b, 0), (0, b, 0)], float)
    emi = np.array([(0, 0, c), (0, b, c), (a, b, c), (a, 0, c)], float)
    value, _ = measured(two_polygon_scene(rec, emi), method, 0.1)
    assert value == pytest.approx(parallel_rectangles(a, b, c), rel=TOLERANCE[method])


@pytest.mark.parametrize("method", list(TOLERANCE))
def test_perpendicular_squares_sharing_an_edge(method):
    """The shared edge makes the kernel singular: the adaptive receiver quadrature must cope."""
    truth = perpendicular_rectangles(1, 1, 1)
    assert abs(truth - 0.200044) < 1e-6
    floor = square(0.0)                                        # z = 0, facing +z
    wall = np.array([(0, 0, 0), (0, 1, 0), (0, 1, 1), (0, 0, 1)], float)  # x = 0, facing +x
    value, _ = measured(two_polygon_scene(floor, wall), method, 0.125)
    assert value == pytest.approx(truth, rel=TOLERANCE[method])


def test_perpendicular_rectangles_unequal():
    l, w, h = 1.0, 0.5, 2.0        # floor 1 (l x w), wall 2 (l x h)
    floor = np.array([(0, 0, 0), (w, 0, 0), (w, l, 0), (0, l, 0)], float)
    wall = np.array([(0, 0, 0), (0, l, 0), (0, l, h), (0, 0, h)], float)
    value, _ = measured(two_polygon_scene(floor, wall), "analytic", 0.1)
    assert value == pytest.approx(perpendicular_rectangles(l, w, h), rel=0.005)


@pytest.mark.parametrize("method", ["analytic", "raycast"])
def test_coaxial_discs(method):
    r1, r2, L = 1.0, 0.5, 1.0
    truth = coaxial_discs(r1, r2, L)
    value, result = measured(two_polygon_scene(disc(r1, 0.0), disc(r2, L, up=False)), method, 0.5)
    # the 96-gon discs have 0.07% less area than true discs; the tolerance covers it
    assert value == pytest.approx(truth, rel=0.005)


def test_equal_coaxial_discs_closed_form_value():
    assert coaxial_discs(1, 1, 1) == pytest.approx(0.381966, abs=1e-6)


def test_point_to_polygon_kernel_against_solid_angle_formula():
    """Differential area to a parallel rectangle: sum of corner formulas (Nusselt analogue)."""
    def corner(X, Y):
        return 1 / (2 * np.pi) * (X / np.sqrt(1 + X * X) * np.arctan(Y / np.sqrt(1 + X * X))
                                  + Y / np.sqrt(1 + Y * Y) * np.arctan(X / np.sqrt(1 + Y * Y)))
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.random(50), rng.random(50), np.zeros(50)])
    poly = np.repeat(square(0.7, up=False)[None], 50, axis=0)
    got = point_to_polygon(pts, np.tile([0, 0, 1.0], (50, 1)), poly, np.tile([0, 0, -1.0], (50, 1)))
    h = 0.7
    x, y = pts[:, 0], pts[:, 1]
    want = (corner(x / h, y / h) + corner((1 - x) / h, y / h) + corner(x / h, (1 - y) / h)
            + corner((1 - x) / h, (1 - y) / h))
    np.testing.assert_allclose(got, want, rtol=1e-10)


def test_point_to_polygon_clips_polygon_crossing_the_tangent_plane():
    """A wall through the receiver's plane: only the part above counts (clipping + chord)."""
    x = np.array([[0.5, 0.5, 0.0]])
    n = np.array([[0, 0, 1.0]])
    through = np.array([[(1, 0, -1), (1, 0, 1), (1, 1, 1), (1, 1, -1)]], float)
    above = np.array([[(1, 0, 0), (1, 0, 1), (1, 1, 1), (1, 1, 0)]], float)
    nrm = np.array([[-1.0, 0, 0]])
    a = point_to_polygon(x, n, through, nrm)
    b = point_to_polygon(x, n, above, nrm)
    assert a[0] > 0.1
    assert a[0] == pytest.approx(b[0], rel=1e-12)
    # behind the emitter (one-sided) or entirely below the tangent plane: zero
    assert point_to_polygon(x, n, through, -nrm)[0] == 0.0
    below = above - np.array([0, 0, 1.0])
    assert point_to_polygon(x, n, below, nrm)[0] == 0.0


def test_area_light_matches_emitting_face():
    """An AreaLight of exitance M gives the same irradiance as an emitting face: M x F."""
    from radiosity_addon.core import AreaLight, Scene
    light = AreaLight(square(1.0, up=False), (2.0, 2.0, 2.0))
    scene = Scene(square(0.0), [[0, 1, 2, 3]], [[0, 0, 0]], [[0, 0, 0]], lights=[light])
    result = bake(scene, patch_size=0.125, form_factors="analytic")
    assert result.face_irradiance[0, 0] == pytest.approx(2 * parallel_rectangles(1, 1, 1), rel=0.005)


def test_point_light_on_plane_matches_solid_angle():
    """Mean irradiance of a square under a point light: (P / 4 pi) * solid angle / area."""
    from radiosity_addon.core import PointLight, Scene
    h, P = 0.8, 10.0
    scene = Scene(square(0.0), [[0, 1, 2, 3]], [[0.5] * 3], [[0, 0, 0]],
                  lights=[PointLight((0.0, 0.0, h), (P, P, P))])   # light above a corner
    result = bake(scene, patch_size=0.05, form_factors="analytic")
    truth = P / (4 * np.pi) * rectangle_solid_angle_from_corner(1, 1, h)
    assert result.face_irradiance[0, 0] == pytest.approx(truth, rel=0.005)
    assert result.face_radiosity[0, 0] == pytest.approx(0.5 * truth, rel=0.005)


def test_hemicube_aliasing_on_a_small_distant_patch():
    """Hemicube aliasing (a 0.05 m square 1 m away, straight above): at low resolution no pixel
    centre falls on it and it is missed entirely; the error only falls with resolution."""
    small = square(1.0, size=0.05, up=False, x0=0.475, y0=0.475)
    rec = square(0.0, size=0.05, x0=0.475, y0=0.475)
    truth = parallel_rectangles(0.05, 0.05, 1.0)
    errs = {}
    for res in (16, 64, 256):
        r = bake(two_polygon_scene(rec, small), patch_size=1.0, form_factors="hemicube",
                 hemicube_resolution=res)
        errs[res] = abs(r.face_irradiance[0, 0] / truth - 1)
    assert errs[16] == pytest.approx(1.0)          # missed: F = 0
    assert errs[64] > 0.3                           # one pixel too many: +56%
    assert errs[256] < 0.15
