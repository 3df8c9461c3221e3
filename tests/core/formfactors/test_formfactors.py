"""Form factors of every method against closed forms, measured through the public API: a black receiver
facing an emitter of exitance 1 has face_irradiance equal to its form factor to the emitter."""
import numpy as np
import pytest

from radiosity_addon.core import bake
from tests.support.builders import disc, square, two_polygon_scene
from tests.support.closed_forms import coaxial_discs, parallel_rectangles, perpendicular_rectangles

# method -> allowed relative error (issue targets) at moderate patch sizes
TOLERANCE = {"analytic": 0.005, "raycast": 0.005, "montecarlo": 0.02, "hemicube": 0.05}


def measured(scene, method, patch_size):
    result = bake(scene, patch_size=patch_size, form_factors=method, solver="direct")
    return result.face_irradiance[0, 0], result


@pytest.mark.parametrize("method", list(TOLERANCE))
def test_parallel_unit_squares(method):
    truth = parallel_rectangles(1, 1, 1)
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
