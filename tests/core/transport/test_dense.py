"""The dense transport (core.transport.dense) conserves energy: reciprocity, row sums, furnace and
sphere-interior analytic solutions, the open box's balance, no ray escaping a closed room."""
import numpy as np
import pytest

from radiosity_addon.core import Scene, bake
from tests.support.scenes import closed_box, cornell_box, icosphere_interior

METHODS = ["analytic", "raycast", "hemicube", "montecarlo"]


OCCLUDERS = [((0.3, 0.3, 0.2), (0.6, 0.6, 0.5)), ((0.1, 0.6, 0.1), (0.3, 0.9, 0.8))]


@pytest.mark.parametrize("method", METHODS)
def test_reciprocity_and_closed_row_sums(method):
    scene, _ = closed_box(occluders=[] if method == "analytic" else OCCLUDERS)
    result = bake(scene, patch_size=0.2, form_factors=method, hemicube_resolution=64)
    T = result.transport
    G = T.F.astype(np.float64) * T.area[:, None]
    assert np.abs(G - G.T).max() <= 1e-5 * G.max()       # A_i F_ij = A_j F_ji to float32 rounding
    np.testing.assert_allclose(T.row_sums(), 1.0, atol=1e-5)        # closed: every row sums to 1
    assert (np.diag(T.F) == 0).all()                                 # planar patches never see themselves


@pytest.mark.parametrize("rho", [0.5, 0.9, 0.99])
@pytest.mark.parametrize("method,occluded", [("analytic", False), ("raycast", True), ("hemicube", True),
                                             ("montecarlo", True)])
def test_furnace(rho, method, occluded):
    """Closed enclosure, uniform E and rho: B = E / (1 - rho) everywhere, occluders or not."""
    E = 2.0
    scene, _ = closed_box(reflectance=rho, emission=E, occluders=OCCLUDERS if occluded else [])
    result = bake(scene, patch_size=0.2, form_factors=method, solver="conjugate_gradient", tolerance=1e-7,
                  hemicube_resolution=64)
    np.testing.assert_allclose(result.radiosity, E / (1 - rho), rtol=1e-4)
    np.testing.assert_allclose(result.irradiance, E / (1 - rho), rtol=1e-4)   # H = B in a furnace


def test_sphere_interior_form_factors_and_nonuniform_emission():
    """Inside a sphere F_ij = A_j / A_total; with uniform rho, B_i = E_i + rho E_mean / (1 - rho)."""
    scene, _ = icosphere_interior(subdivisions=3, reflectance=0.6)
    rng = np.random.default_rng(3)
    E = rng.random(scene.n_faces)
    scene = Scene(scene.vertices, scene.faces, scene.reflectance, np.repeat(E[:, None], 3, axis=1))
    result = bake(scene, patch_size=10.0, form_factors="analytic", solver="direct")
    A = result.patch_area
    F = result.transport.F
    far = np.linalg.norm(result.patches.centroid[:, None] - result.patches.centroid[None], axis=2) > 1.0
    # flat facets approximate the sphere: distant pairs agree with A_j/A_total within 4%, 0.5% on average
    ratio = F[far] / np.broadcast_to(A[None] / A.sum(), F.shape)[far]
    assert np.abs(ratio - 1).max() < 0.04
    assert abs(ratio.mean() - 1) < 0.005
    E_mean = (E[result.patch_face] * A).sum() / A.sum()
    expect = E[result.patch_face] + 0.6 * E_mean / (1 - 0.6)
    np.testing.assert_allclose(result.radiosity[:, 0], expect, rtol=0.01)


def test_energy_balance_in_an_open_scene():
    """Power absorbed + power escaping = power emitted (open Cornell-like box, no occluders)."""
    scene, groups = cornell_box()
    result = bake(scene, patch_size=0.08, form_factors="raycast", solver="direct")
    A, B, H, rho = result.patch_area, result.radiosity, result.irradiance, result.reflectance
    emitted = (result.emission * A[:, None]).sum(axis=0)
    absorbed = ((1 - rho) * H * A[:, None]).sum(axis=0)
    leaving = (B * A[:, None]).sum(axis=0)
    arriving = (H * A[:, None]).sum(axis=0)
    escaped = leaving - arriving                         # energy that leaves through the open front
    assert (escaped > 0).all()
    np.testing.assert_allclose(absorbed + escaped, emitted, rtol=1e-6)
    # and the escaping fraction equals what the row-sum deficits say
    deficit = ((1 - result.transport.row_sums())[:, None] * B * A[:, None]).sum(axis=0)
    np.testing.assert_allclose(deficit, escaped, rtol=1e-4)


def test_no_ray_escapes_a_closed_room_from_its_creases():
    """Sample points within two ray epsilons of a crease (the floor at the foot of a wall, a wall at
    the ceiling) start some rays behind the other surface; those rays escaped the closed room, the
    patch's row counted as open (not normalised) and it read up to 1% dark. Now no patch of a closed
    room has an escaping ray, and the furnace holds at every patch."""
    E, rho = 2.0, 0.5
    scene, _ = closed_box(reflectance=rho, emission=E, occluders=OCCLUDERS)
    result = bake(scene, patch_size=0.1, solver="conjugate_gradient", tolerance=1e-7)
    assert result.stats["n_patches"] > 500
    assert (result._state.escaped == 0).all()
    np.testing.assert_allclose(result.radiosity, E / (1 - rho), rtol=2e-4)
