"""bake() as a pipeline (core.bake): determinism, threads, progress and cancel, the preview, no light,
and the Cornell box against an independent reference, Cycles."""
import numpy as np
import pytest

from radiosity_addon.core import Cancelled, PointLight, RadiosityWarning, Scene, bake
from radiosity_addon.core.discretize import signature
from radiosity_addon.core.light import direct
from radiosity_addon.core.util import threads
from tests.support.builders import random_face_points, square_scene
from tests.support.scenes import cornell_box


@pytest.mark.parametrize("method", ["raycast", "montecarlo"])
def test_same_seed_same_result(cornell_scene, method):
    scene, _ = cornell_scene
    a = bake(scene, patch_size=0.1, form_factors=method, seed=5)
    b = bake(scene, patch_size=0.1, form_factors=method, seed=5)
    c = bake(scene, patch_size=0.1, form_factors=method, seed=6)
    assert np.array_equal(a.radiosity, b.radiosity)
    assert not np.array_equal(a.radiosity, c.radiosity)          # the seed matters ...
    noise = {"raycast": 0.05, "montecarlo": 0.15}[method]    # ... within the method's noise
    np.testing.assert_allclose(a.face_radiosity, c.face_radiosity, rtol=noise, atol=0.03)


@pytest.mark.parametrize("transport", ["dense", "hierarchical"])
def test_the_same_values_on_one_thread_as_on_several(cornell_scene, transport, monkeypatch):
    """Threads split work, never its random streams: a bake and its gather read the same on a
    machine with one core (threads.MAX_WORKERS = 1) as with several, to the bit."""
    scene, _ = cornell_scene
    lit = Scene(scene.vertices, scene.faces, scene.reflectance, scene.emission,
                lights=[PointLight((0.278, 0.5, 0.28), (30.0, 30.0, 30.0), radius=0.02)])
    monkeypatch.setattr(threads, "MIN_CHUNK", 64)                 # chunk even this small scene
    monkeypatch.setattr(direct, "BLOCK", 1000)                   # ... and give it several blocks
    monkeypatch.setattr(signature, "BLOCK", 500)

    def run():
        r = bake(lit, patch_size=0.1, transport=transport, seed=3)
        x, n, f = random_face_points(lit, 1000, np.random.default_rng(2))
        return r.radiosity, r.irradiance_at(x, n, f)
    several = run()
    monkeypatch.setattr(threads, "MAX_WORKERS", 1)
    one = run()
    assert threads.workers() == 1
    assert all(np.array_equal(a, b) for a, b in zip(one, several))


def test_progress_is_monotone_and_cancel_raises(cornell_scene):
    scene, _ = cornell_scene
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


def test_progressive_preview_converges_to_the_result(cornell_scene):
    """With the shooting solver the preview callback shows radiosity growing towards the answer."""
    scene, _ = cornell_scene
    frames = []
    r = bake(scene, patch_size=0.1, solver="southwell", preview=lambda B, patches: frames.append(B.copy()))
    assert len(frames) >= 3
    total = [f.sum() for f in frames]
    assert all(b >= a for a, b in zip(total, total[1:]))        # shooting only adds light
    np.testing.assert_allclose(frames[-1], r.radiosity)


def test_no_light_warns_and_gives_zero():
    scene = square_scene(emission=[[0, 0, 0]])
    with pytest.warns(RadiosityWarning, match="no emitters and no lights"):
        result = bake(scene, patch_size=0.5, form_factors="analytic")
    assert not result.radiosity.any()


# The Cornell box against an independent reference: Cycles (docs/references.md, all bounces, no clamping),
# its mean exitant radiance per surface (W m^-2 sr^-1) with the light an Emission of strength 50 in a
# 130 x 105 mm ceiling hole; our radiosity B maps to radiance B / pi.
CYCLES = {
    "back": (0.499, 0.480, 0.414),
    "red": (0.413, 0.039, 0.028),
    "green": (0.103, 0.322, 0.059),
    "ceiling": (0.300, 0.266, 0.207),          # without the hole
    "floor_visible": (0.401, 0.391, 0.338),    # the part not under the blocks
}


def surface_means(result, scene, groups):
    """Area-weighted mean radiance per surface, weighted by each patch's visible area. The floor's
    visible part: the floor under the blocks is either left out of its patches (clustered patches:
    it is buried) or reads B = 0 (pairwise methods), so its mean is the floor's total B*A over the
    floor area minus the blocks' footprints (exact polygon areas)."""
    L = result.radiosity / np.pi
    A = result.patch_visible_area
    means = {}
    for name in ("back", "red", "green", "ceiling"):
        sel = np.isin(result.patch_face, groups[name])
        means[name] = (L[sel] * A[sel, None]).sum(axis=0) / A[sel].sum()
    floor = np.isin(result.patch_face, groups["floor"])
    footprints = sum(scene.face_area[groups[b][0]] for b in ("short_block", "tall_block"))  # tops
    visible_area = scene.face_area[groups["floor"]].sum() - footprints
    means["floor_visible"] = (L[floor] * A[floor, None]).sum(axis=0) / visible_area
    return means


@pytest.mark.parametrize("method,patch_size,tol", [("raycast", 0.04, 0.015), ("montecarlo", 0.06, 0.03)])
def test_cornell_box_matches_cycles(method, patch_size, tol):
    scene, groups = cornell_box()
    result = bake(scene, patch_size=patch_size, form_factors=method)
    for name, mean in surface_means(result, scene, groups).items():
        np.testing.assert_allclose(mean, CYCLES[name], rtol=tol, atol=0.002, err_msg=name)
