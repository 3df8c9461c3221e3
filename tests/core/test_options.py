"""bake()'s options (core.options): every bad value gives a clear InvalidScene naming it."""
import pytest

from radiosity_addon.core import InvalidScene, bake
from tests.support.builders import UNIT_SQUARE, square_scene


@pytest.mark.parametrize("kwargs,message", [
    (dict(form_factors="radiance"), "unknown form_factors"),
    (dict(solver="lu"), "unknown solver"),
    (dict(tolerance=0), "tolerance"),
    (dict(patch_size=-1.0), "patch_size"),
    (dict(patch_size=float("nan")), "patch_size"),
    (dict(hemicube_resolution=33), "even"),
    (dict(rays_per_patch=0), "positive integer"),
    (dict(colour="red"), "unknown bake option"),
])
def test_invalid_bake_options(kwargs, message):
    with pytest.raises(InvalidScene, match=message):
        bake(square_scene(), **kwargs)


def test_bake_needs_a_scene():
    with pytest.raises(InvalidScene, match="needs a Scene"):
        bake({"vertices": UNIT_SQUARE})
