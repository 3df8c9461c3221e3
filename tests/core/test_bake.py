"""bake() as a pipeline: determinism, relighting, progress and cancel, ray backends, result fields."""
import numpy as np
import pytest

from radiosity_addon.core import Cancelled, PointLight, Scene, bake
from radiosity_addon.core.scenes import closed_box, cornell_box


@pytest.fixture(scope="module")
def box():
    scene, groups = cornell_box()
    return scene, groups


@pytest.mark.parametrize("method", ["raycast", "montecarlo"])
def test_same_seed_same_result(box, method):
    scene, _ = box
    a = bake(scene, patch_size=0.1, form_factors=method, seed=5)
    b = bake(scene, patch_size=0.1, form_factors=method, seed=5)
    c = bake(scene, patch_size=0.1, form_factors=method, seed=6)
    assert np.array_equal(a.radiosity, b.radiosity)
    assert not np.array_equal(a.radiosity, c.radiosity)          # the seed matters ...
    noise = {"raycast": 0.05, "montecarlo": 0.15}[method]    # ... within the method's noise
    np.testing.assert_allclose(a.face_radiosity, c.face_radiosity, rtol=noise, atol=0.03)


@pytest.mark.parametrize("transport", ["dense", "hierarchical"])
def test_the_same_values_on_one_thread_as_on_several(box, transport, monkeypatch):
    """Threads split work, never its random streams: a bake and its gather read the same on a
    machine with one core (threads.MAX_WORKERS = 1) as with several, to the bit."""
    from radiosity_addon.core import threads
    from .builders import random_face_points
    scene, _ = box
    lit = Scene(scene.vertices, scene.faces, scene.reflectance, scene.emission,
                lights=[PointLight((0.278, 0.5, 0.28), (30.0, 30.0, 30.0), radius=0.02)])
    from radiosity_addon.core import direct, refine
    monkeypatch.setattr(threads, "MIN_CHUNK", 64)                 # chunk even this small scene
    monkeypatch.setattr(direct, "BLOCK", 1000)                   # ... and give it several blocks
    monkeypatch.setattr(refine, "BLOCK", 500)

    def run():
        r = bake(lit, patch_size=0.1, transport=transport, seed=3)
        x, n, f = random_face_points(lit, 1000, np.random.default_rng(2))
        return r.radiosity, r.irradiance_at(x, n, f)
    several = run()
    monkeypatch.setattr(threads, "MAX_WORKERS", 1)
    one = run()
    assert threads.workers() == 1
    assert all(np.array_equal(a, b) for a, b in zip(one, several))


def test_result_fields_are_consistent(box):
    scene, _ = box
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


def test_relight_reuses_form_factors_and_matches_a_fresh_bake(box):
    scene, groups = box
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


def test_progress_is_monotone_and_cancel_raises(box):
    scene, _ = box
    seen = []
    bake(scene, patch_size=0.1, progress=lambda f, m: seen.append((f, m)))
    fractions = [f for f, _ in seen]
    assert fractions[0] == 0.0 and fractions[-1] == 1.0
    assert all(b >= a - 1e-12 for a, b in zip(fractions, fractions[1:]))
    assert {"form factors", "direct light", "done"} <= {m.split(" (")[0] for _, m in seen}

    def cancel_in_form_factors(fraction, message):
        return not message.startswith("form factors")
    with pytest.raises(Cancelled, match="form factors"):
        bake(scene, patch_size=0.1, progress=cancel_in_form_factors)

    def cancel_in_solve(fraction, message):
        return not message.startswith("solving")
    with pytest.raises(Cancelled, match="solving"):
        bake(scene, patch_size=0.1, progress=cancel_in_solve)


def test_mathutils_fallback_agrees_with_embree():
    """The portable backend (mathutils.bvhtree, available once bpy is imported) traces the same rays."""
    pytest.importorskip("bpy")
    from radiosity_addon.core.rays import mathutils_available
    assert mathutils_available()
    scene, _ = cornell_box()
    a = bake(scene, patch_size=0.15, ray_backend="embree", seed=1)
    b = bake(scene, patch_size=0.15, ray_backend="mathutils", seed=1)
    assert b.stats["ray_backend"] == "mathutils"
    np.testing.assert_allclose(b.face_radiosity, a.face_radiosity, rtol=0.01)
    c = bake(scene, patch_size=0.15, form_factors="montecarlo", rays_per_patch=64, ray_backend="mathutils", seed=1)
    d = bake(scene, patch_size=0.15, form_factors="montecarlo", rays_per_patch=64, ray_backend="embree", seed=1)
    np.testing.assert_allclose(c.face_radiosity, d.face_radiosity, rtol=0.02)


def test_progressive_preview_converges_to_the_result(box):
    """With the shooting solver the preview callback shows radiosity growing towards the answer."""
    scene, _ = box
    frames = []
    r = bake(scene, patch_size=0.1, solver="southwell", preview=lambda B, patches: frames.append(B.copy()))
    assert len(frames) >= 3
    total = [f.sum() for f in frames]
    assert all(b >= a for a, b in zip(total, total[1:]))        # shooting only adds light
    np.testing.assert_allclose(frames[-1], r.radiosity)
