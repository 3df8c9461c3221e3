"""The hemicube (core.formfactors.hemicube): its aliasing on small distant patches falls with resolution."""
import pytest

from radiosity_addon.core import bake
from tests.support.builders import square, two_polygon_scene
from tests.support.closed_forms import parallel_rectangles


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
