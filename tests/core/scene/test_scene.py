"""Scene (core.scene.scene): bad input gives a clear InvalidScene (a ValueError) naming the problem,
never a deep traceback; bent and concave faces are split exactly; the fast face reader agrees with the
slow one."""
import numpy as np
import pytest

from radiosity_addon.core import InvalidScene, RadiosityWarning, bake
from radiosity_addon.core.scene.scene import _faces_at_once, _faces_one_by_one
from tests.support.builders import UNIT_SQUARE, square_scene


@pytest.mark.parametrize("kwargs,message", [
    (dict(reflectance=[[1.0, 0.5, 0.5]]), "reflectance must be below 1"),
    (dict(reflectance=[[1.2, 0.5, 0.5]]), "reflectance must be below 1"),
    (dict(reflectance=[[-0.1, 0.5, 0.5]]), "reflectance must be >= 0"),
    (dict(reflectance=[[np.nan, 0.5, 0.5]]), "not finite"),
    (dict(emission=[[-1, 0, 0]]), "emission must be >= 0"),
    (dict(emission=[[np.inf, 0, 0]]), "not finite"),
    (dict(emission=[[1, 1]]), "shape"),
    (dict(vertices=np.where(UNIT_SQUARE == 1, np.nan, UNIT_SQUARE)), "vertex 1 is not finite"),
    (dict(vertices=np.zeros((0, 3)), faces=()), "empty"),
    (dict(faces=()), "no faces"),
    (dict(faces=([0, 1, 7],)), "outside"),
    (dict(faces=([0, 1],)), "at least 3"),
    (dict(faces=([0, 1, 1, 2],)), "repeats a vertex"),
    (dict(vertices=[[0, 0, 0], [1, 0, 0], [2, 0, 0]], faces=([0, 1, 2],)), "degenerate"),
    (dict(vertices=[[0, 0, 0], [1, 0, 0], [1, 1, 0.5], [0, 1, 0]]), "not planar"),
    (dict(lights=["sun"]), "expected one of"),
])
def test_invalid_scene(kwargs, message):
    with pytest.raises(InvalidScene, match=message) as info:
        square_scene(**kwargs)
    assert isinstance(info.value, ValueError)


def test_slightly_bent_quad_is_split_with_a_warning():
    bent = UNIT_SQUARE.copy()
    bent[2, 2] = 0.01               # 1% of the size off the plane
    with pytest.warns(RadiosityWarning, match="non-planar"):
        scene = square_scene(vertices=bent)
    result = bake(scene, patch_size=0.5, form_factors="analytic")
    assert result.patch_area.sum() == pytest.approx(scene.face_area[0], rel=1e-4)


def test_concave_face_is_triangulated_exactly():
    L = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0], [1, 2, 0], [0, 2, 0]], float)
    scene = square_scene(vertices=L, faces=([0, 1, 2, 3, 4, 5],))
    result = bake(scene, patch_size=0.3, form_factors="analytic")
    assert result.patch_area.sum() == pytest.approx(3.0)
    c = result.patches.centroid
    assert not ((c[:, 0] > 1) & (c[:, 1] > 1)).any()         # nothing in the notch


def test_faces_at_once_agree_with_one_by_one_and_refuse_what_it_refuses():
    rng = np.random.default_rng(3)
    faces = [rng.choice(50, size=k, replace=False) for k in rng.integers(3, 8, 2000)] + [[1, 2, 3], (4, 5, 6, 7)]
    fast, slow = _faces_at_once(faces, 50), _faces_one_by_one(faces, 50)
    assert len(fast) == len(slow) and all(np.array_equal(f, g) and f.dtype == g.dtype for f, g in zip(fast, slow))
    for bad in ([[0, 1, 1]], [[0, 1]], [[0, 1, 50]], [[0, 1, 2.5]], [[[0, 1, 2]]], ["012"], [[0, 1, 2], 5]):
        assert _faces_at_once(bad, 50) is None
