"""Result (core.result): its fields agree with each other; relight reuses the form factors and matches a
fresh bake."""
import numpy as np

from radiosity_addon.core import PointLight, Scene, bake
from tests.support.scenes import closed_box


def test_result_fields_are_consistent(cornell_scene):
    scene, _ = cornell_scene
    r = bake(scene, patch_size=0.1, solver="direct")
    P = r.stats["n_patches"]
    assert r.radiosity.shape == r.irradiance.shape == (P, 3)
    assert r.patch_face.shape == r.patch_area.shape == (P,)
    np.testing.assert_allclose(r.radiosity, r.emission + r.reflectance * r.irradiance, rtol=1e-3, atol=1e-9)
    # (the red wall is slightly bent and split in two triangles: its area differs by 1e-5)
    face_area = np.bincount(r.patch_face, r.patch_area)
    np.testing.assert_allclose(face_area, scene.face_area, rtol=1e-4)
    w = r.patch_area[:, None] * r.radiosity
    face_mean = np.stack([np.bincount(r.patch_face, w[:, c]) for c in range(3)], 1) / face_area[:, None]
    np.testing.assert_allclose(r.face_radiosity, face_mean, rtol=1e-9)
    for key in ("patches", "form_factors", "solve", "total"):
        assert r.stats["timings"][key] >= 0
    assert r.stats["rays"] > 0 and r.stats["peak_rss_bytes"] > 0 and r.stats["converged"]


def test_relight_reuses_form_factors_and_matches_a_fresh_bake(cornell_scene):
    scene, groups = cornell_scene
    base = bake(scene, patch_size=0.1, solver="direct")
    emission = scene.emission * 0.5
    emission[groups["red"]] = 3.0                       # the red wall glows too
    relit = base.relight(emission=emission)
    assert relit.transport is base.transport
    fresh = bake(Scene(scene.vertices, scene.faces, scene.reflectance, emission), patch_size=0.1, solver="direct")
    np.testing.assert_allclose(relit.radiosity, fresh.radiosity, rtol=1e-5)
    # linearity: the two emissions' solutions add up
    light = base.relight(emission=np.where(scene.emission > 0, 0.5 * scene.emission, 0))
    red = base.relight(emission=np.where(scene.emission > 0, 0, emission))
    np.testing.assert_allclose(light.radiosity + red.radiosity, relit.radiosity, rtol=1e-4, atol=1e-9)


def test_relight_with_new_lights_after_an_analytic_bake():
    scene, _ = closed_box(reflectance=0.5, emission=0.0)
    base = bake(scene, patch_size=0.25, form_factors="analytic", solver="direct")
    relit = base.relight(lights=[PointLight((0.5, 0.5, 0.5), (10, 10, 10))])
    # all emitted power is absorbed in a closed box: sum (1 - rho) H A = P
    absorbed = ((1 - relit.reflectance) * relit.irradiance * relit.patch_area[:, None]).sum(axis=0)
    np.testing.assert_allclose(absorbed, 10.0, rtol=0.01)
