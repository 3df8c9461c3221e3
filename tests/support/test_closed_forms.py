"""The truth itself, checked without the engine: the closed forms against the values the catalog
prints (Howell; Siegel & Howell) and against numerical quadrature of the form-factor kernel, with
reciprocity; the occlusion test against points sampled along the segments.

Every form-factor test of the engine compares with these functions, so an error here would show as
an engine error, or could be "fixed" by bending the engine to a wrong truth; these checks pin the
truth to the literature and to the kernel's definition, independently of the engine."""
import numpy as np
import pytest

from tests.support.closed_forms import (
    coaxial_discs,
    parallel_rectangles,
    perpendicular_rectangles,
    point_to_parallel_rectangle,
    rectangle_solid_angle_from_corner,
    segment_hits_box,
)


def test_the_catalog_values():
    """The values the catalog prints for unit squares and equal discs (the engine tests' anchors)."""
    assert parallel_rectangles(1, 1, 1) == pytest.approx(0.199825, abs=1e-6)
    assert perpendicular_rectangles(1, 1, 1) == pytest.approx(0.200044, abs=1e-6)
    assert parallel_rectangles(1, 1, 1e-3) == pytest.approx(0.998006, abs=1e-6)
    assert coaxial_discs(1, 1, 1) == pytest.approx(0.381966, abs=1e-6)


def _midpoints(a, b, n):
    return a + (b - a) * (np.arange(n) + 0.5) / n


def test_point_values_are_the_kernel_integrated_over_the_rectangle():
    """F(dA -> rectangle at height c) = integral of c^2 / (pi r^4), and the solid angle from above a
    corner = integral of c / r^3, by the midpoint rule on a fine grid (off-axis, straddling the
    axis, and beside it)."""
    for x0, x1, y0, y1, c in ((0.2, 1.1, -0.3, 0.4, 0.7), (-0.5, 0.5, -0.5, 0.5, 0.1), (0.3, 0.31, 0.2, 0.21, 1.0)):
        n = 2000
        x, y = np.meshgrid(_midpoints(x0, x1, n), _midpoints(y0, y1, n))
        r2 = x * x + y * y + c * c
        dA = (x1 - x0) * (y1 - y0) / n ** 2
        assert point_to_parallel_rectangle(x0, x1, y0, y1, c) == pytest.approx((c * c / (np.pi * r2 ** 2)).sum() * dA,
                                                                              rel=1e-5)
    a, b, h = 1.0, 0.6, 0.8
    x, y = np.meshgrid(_midpoints(0, a, 2000), _midpoints(0, b, 2000))
    omega = (h / (x * x + y * y + h * h) ** 1.5).sum() * a * b / 2000 ** 2
    assert rectangle_solid_angle_from_corner(a, b, h) == pytest.approx(omega, rel=1e-5)


def test_rectangle_to_rectangle_is_the_mean_of_the_point_values_and_reciprocal():
    """F(1 -> 2) is the area mean over surface 1 of the point value F(dA -> 2): parallel rectangles
    by the point formula, coaxial discs by reciprocity's swap; A1 F12 = A2 F21 for the
    perpendicular pair and the unequal discs."""
    a, b, c, n = 1.0, 2.0, 0.5, 400
    x, y = np.meshgrid(_midpoints(0, a, n), _midpoints(0, b, n))
    mean = point_to_parallel_rectangle(-x, a - x, -y, b - y, c).mean()
    assert parallel_rectangles(a, b, c) == pytest.approx(mean, rel=1e-5)
    w, h = 0.5, 2.0                                              # sharing an edge of length 1
    assert w * perpendicular_rectangles(1.0, w, h) == pytest.approx(h * perpendicular_rectangles(1.0, h, w), rel=1e-12)
    r1, r2, L = 1.0, 0.5, 1.0
    assert r1 ** 2 * coaxial_discs(r1, r2, L) == pytest.approx(r2 ** 2 * coaxial_discs(r2, r1, L), rel=1e-12)


def test_segment_box_occlusion_agrees_with_points_along_the_segments():
    """A segment passes through the box exactly when one of 4,001 points along it lies inside (for
    segments that do not graze it), also for segments parallel to an axis (zero components)."""
    rng = np.random.default_rng(0)
    lo, hi = np.array([0.4, 0.4, 0.0]), np.array([0.8, 0.8, 0.4])
    p = rng.uniform(-0.5, 1.7, (2000, 3))
    q = rng.uniform(-0.5, 1.7, (2000, 3))
    q[:300, 1:] = p[:300, 1:]                                    # parallel to x: d = 0 in y and z
    t = np.linspace(0, 1, 4001)[None, :, None]                   # steps of under 0.6 mm per axis
    deepest = np.concatenate([np.minimum(x - lo, hi - x).min(axis=2).max(axis=1)   # > 0: a point inside
                              for x in (p[k:k + 250, None] + t * (q - p)[k:k + 250, None] for k in range(0, 2000, 250))])
    clear = np.abs(deepest) > 1e-3                               # not grazing the box within 1 mm
    hits = deepest > 0
    assert clear.sum() > 1500 and hits[clear].sum() > 100 and hits[:300][clear[:300]].sum() > 5
    np.testing.assert_array_equal(segment_hits_box(p, q, lo, hi)[clear], hits[clear])
