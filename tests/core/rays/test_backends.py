"""Ray backends (core.rays.backends): the portable mathutils.bvhtree backend traces what Embree does."""
import numpy as np
import pytest

from radiosity_addon.core import bake
from tests.support.scenes import cornell_box


def test_mathutils_fallback_agrees_with_embree():
    """The portable backend (mathutils.bvhtree, available once bpy is imported) traces the same rays."""
    pytest.importorskip("bpy")
    from radiosity_addon.core.rays.backends import mathutils_available
    assert mathutils_available()
    scene, _ = cornell_box()
    a = bake(scene, patch_size=0.15, ray_backend="embree", seed=1)
    b = bake(scene, patch_size=0.15, ray_backend="mathutils", seed=1)
    assert b.stats["ray_backend"] == "mathutils"
    np.testing.assert_allclose(b.face_radiosity, a.face_radiosity, rtol=0.01)
    c = bake(scene, patch_size=0.15, form_factors="montecarlo", rays_per_patch=64, ray_backend="mathutils", seed=1)
    d = bake(scene, patch_size=0.15, form_factors="montecarlo", rays_per_patch=64, ray_backend="embree", seed=1)
    np.testing.assert_allclose(c.face_radiosity, d.face_radiosity, rtol=0.02)
