"""Hemicube aliasing: small or distant patches and sub-pixel moves (docs/stability.md, case 1).

A 0.02 m square 1 m above an equal receiver covers about 1.3 x 1.3 hemicube pixels at resolution
128: each pixel centre either hits it or not, so its form factor (1.27e-4, closed form) comes out in
steps of a pixel's delta form factor. The exact methods do not alias."""
import numpy as np
import pytest

from tests.support.builders import square
from tests.support.closed_forms import parallel_rectangles, point_to_parallel_rectangle

from .cases import form_factor, receiver_emitter

SIDE = 0.02


def small_pair(dx=0.0, side=SIDE, gap=1.0, x0=None, y0=None):
    x0 = -side / 2 + dx if x0 is None else x0
    y0 = -side / 2 if y0 is None else y0
    return receiver_emitter(square(0.0, side, True, -side / 2, -side / 2), square(gap, side, False, x0, y0))


def test_exact_methods_do_not_alias_on_a_small_distant_square():
    truth = parallel_rectangles(SIDE, SIDE, 1.0)
    for method in ("analytic", "raycast"):
        value, _ = form_factor(small_pair(), method, 1.0)
        assert value == pytest.approx(truth, rel=1e-3), method


def test_hemicube_error_on_a_small_distant_square_is_large_below_512():
    """Measured: -100% / +144% / -39% / +37% at 64 / 128 / 256 / 512 (the 0.02 m square falls between
    pixel centres at 64). The error shrinks only as fast as the pixel size: within 50% at 512."""
    truth = parallel_rectangles(SIDE, SIDE, 1.0)
    err = {}
    for res in (64, 128, 256, 512):
        value, _ = form_factor(small_pair(), "hemicube", 1.0, hemicube_resolution=res)
        err[res] = value / truth - 1
    assert err[64] == pytest.approx(-1.0)                  # missed entirely
    assert max(abs(err[128]), abs(err[256])) > 0.3          # the documented aliasing
    assert abs(err[512]) < 0.5


def test_sub_pixel_moves_change_the_hemicube_result_but_not_the_truth():
    """Moving the emitter by eighths of a pixel (2/res m at 1 m): the truth changes by < 0.1%, the
    hemicube value jumps by whole pixels (measured at 128: between +22% and +144%)."""
    res = 128
    truths, hemi, exact = [], [], []
    for f in np.arange(8) / 8:
        dx = f * 2 / res
        scene = small_pair(dx)
        # reciprocal average of both centroid directions = differential value at the receiver centre
        t = 0.5 * (point_to_parallel_rectangle(-SIDE / 2 + dx, SIDE / 2 + dx, -SIDE / 2, SIDE / 2, 1.0)
                   + point_to_parallel_rectangle(-SIDE / 2 - dx, SIDE / 2 - dx, -SIDE / 2, SIDE / 2, 1.0))
        truths.append(t)
        hemi.append(form_factor(scene, "hemicube", 1.0, hemicube_resolution=res)[0] / t - 1)
        exact.append(form_factor(scene, "analytic", 1.0)[0] / t - 1)
    assert np.ptp(truths) / np.mean(truths) < 1e-3
    assert np.abs(exact).max() < 1e-3
    assert np.ptp(hemi) > 0.5                               # sub-pixel move, whole-pixel jump


def test_off_axis_tiny_square_is_missed_at_low_resolution():
    """A 0.01 m square 0.36 m off axis at 1 m height: truth 2.47e-5; hemicube 128 reads exactly 0."""
    scene = receiver_emitter(square(0.0, 0.01, True, -0.005, -0.005), square(1.0, 0.01, False, 0.3, 0.2))
    truth = point_to_parallel_rectangle(0.3, 0.31, 0.2, 0.21, 1.0)
    assert form_factor(scene, "hemicube", 1.0, hemicube_resolution=128)[0] == 0.0
    assert form_factor(scene, "analytic", 1.0)[0] == pytest.approx(truth, rel=2e-3)
