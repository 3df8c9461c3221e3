"""Bad input gives a clear InvalidScene (a ValueError) naming the problem, never a deep traceback."""
import warnings

import numpy as np
import pytest

from radiosity_addon.core import InvalidScene, PointLight, RadiosityWarning, Scene, SceneTooLarge, bake

SQ = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)


def make(vertices=SQ, faces=([0, 1, 2, 3],), reflectance=((0.5, 0.5, 0.5),), emission=((1, 1, 1),), lights=()):
    return Scene(vertices, list(faces), reflectance, emission, lights)


@pytest.mark.parametrize("kwargs,message", [
    (dict(reflectance=[[1.0, 0.5, 0.5]]), "reflectance must be below 1"),
    (dict(reflectance=[[1.2, 0.5, 0.5]]), "reflectance must be below 1"),
    (dict(reflectance=[[-0.1, 0.5, 0.5]]), "reflectance must be >= 0"),
    (dict(reflectance=[[np.nan, 0.5, 0.5]]), "not finite"),
    (dict(emission=[[-1, 0, 0]]), "emission must be >= 0"),
    (dict(emission=[[np.inf, 0, 0]]), "not finite"),
    (dict(emission=[[1, 1]]), "shape"),
    (dict(vertices=np.where(SQ == 1, np.nan, SQ)), "vertex 1 is not finite"),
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
        make(**kwargs)
    assert isinstance(info.value, ValueError)


def test_invalid_lights():
    with pytest.raises(InvalidScene, match="power must be a finite RGB triple >= 0"):
        PointLight((0, 0, 1), (-1, 0, 0))
    with pytest.raises(InvalidScene, match="spot_angle needs a spot_direction"):
        PointLight((0, 0, 1), (1, 1, 1), spot_angle=1.0)


def test_slightly_bent_quad_is_split_with_a_warning():
    bent = SQ.copy()
    bent[2, 2] = 0.01               # 1% of the size off the plane
    with pytest.warns(RadiosityWarning, match="non-planar"):
        scene = make(vertices=bent)
    result = bake(scene, patch_size=0.5, form_factors="analytic")
    assert result.patch_area.sum() == pytest.approx(scene.face_area[0], rel=1e-4)


def test_concave_face_is_triangulated_exactly():
    L = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0], [1, 2, 0], [0, 2, 0]], float)
    scene = make(vertices=L, faces=([0, 1, 2, 3, 4, 5],))
    result = bake(scene, patch_size=0.3, form_factors="analytic")
    assert result.patch_area.sum() == pytest.approx(3.0)
    c = result.patches.centroid
    assert not ((c[:, 0] > 1) & (c[:, 1] > 1)).any()         # nothing in the notch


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
        bake(make(), **kwargs)


def test_bake_needs_a_scene():
    with pytest.raises(InvalidScene, match="needs a Scene"):
        bake({"vertices": SQ})


def test_no_light_warns_and_gives_zero():
    scene = make(emission=[[0, 0, 0]])
    with pytest.warns(RadiosityWarning, match="no emitters and no lights"):
        result = bake(scene, patch_size=0.5, form_factors="analytic")
    assert not result.radiosity.any()


def test_memory_is_checked_before_allocating():
    scene = make()
    with pytest.raises(SceneTooLarge, match=r"250000 patches need about .* GiB") as info:
        bake(scene, patch_size=0.002, form_factors="analytic")          # 500 x 500 patches: 500 GB
    assert isinstance(info.value, MemoryError)
    with pytest.raises(SceneTooLarge, match="only 0.0 GiB may be used"):
        bake(scene, patch_size=0.1, form_factors="analytic", max_memory=1e6)
