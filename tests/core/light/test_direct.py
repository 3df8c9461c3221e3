"""Direct light at the patches (core.light.direct) from point, spot, sun, area lights and the sky, with
shadows, against solid angles and closed-form form factors."""
import numpy as np
import pytest

from radiosity_addon.core import AreaLight, PointLight, Scene, Sky, SunLight, bake
from tests.support.builders import square, two_polygon_scene
from tests.support.closed_forms import parallel_rectangles, perpendicular_rectangles, rectangle_solid_angle_from_corner


def plane_with(lights, extra=(), rho=0.5, patch_size=0.05):
    """Unit square at z = 0 facing up (face 0), plus optional extra polygons (black)."""
    polys = [square(0.0)] + list(extra)
    V = np.concatenate(polys)
    faces, k = [], 0
    for p in polys:
        faces.append(list(range(k, k + len(p))))
        k += len(p)
    rho_arr = np.zeros((len(polys), 3))
    rho_arr[0] = rho
    return bake(Scene(V, faces, rho_arr, np.zeros((len(polys), 3)), lights), patch_size=patch_size,
                form_factors="raycast")


def test_point_light_patch_irradiance_is_exact_for_small_patches():
    P, h = 12.0, 0.5
    r = plane_with([PointLight((0.5, 0.5, h), (P, P, P))], patch_size=0.02)
    x = r.patches.centroid
    d2 = ((x - [0.5, 0.5, h]) ** 2).sum(axis=1)
    E = P / (4 * np.pi) * h / d2 ** 1.5
    np.testing.assert_allclose(r.direct_irradiance[:, 0], E, rtol=0.01)


def test_spot_cone_masks_without_concentrating():
    P, h = 12.0, 1.0
    full = plane_with([PointLight((0.0, 0.0, h), (P, P, P))])
    spot = plane_with([PointLight((0.0, 0.0, h), (P, P, P), spot_direction=(0, 0, -1), spot_angle=np.radians(60))])
    inside = np.linalg.norm(spot.patches.centroid[:, :2], axis=1) < h * np.tan(np.radians(30)) - 0.05
    outside = np.linalg.norm(spot.patches.centroid[:, :2], axis=1) > h * np.tan(np.radians(30)) + 0.05
    np.testing.assert_allclose(spot.direct_irradiance[inside], full.direct_irradiance[inside], rtol=1e-9)
    assert (spot.direct_irradiance[outside] == 0).all()
    # mean irradiance of the whole square lies strictly between 0 and the unmasked value
    assert 0 < spot.face_irradiance[0, 0] < full.face_irradiance[0, 0]


def test_sun_irradiance_is_cosine_weighted():
    theta = np.radians(40)
    r = plane_with([SunLight((np.sin(theta), 0, -np.cos(theta)), (3, 2, 1))])
    np.testing.assert_allclose(r.face_irradiance[0], np.array([3, 2, 1]) * np.cos(theta), rtol=1e-9)
    np.testing.assert_allclose(r.face_radiosity[0], 0.5 * np.array([3, 2, 1]) * np.cos(theta), rtol=1e-9)


def test_sun_casts_a_sharp_shadow():
    """A 0.4 m square hovering at z = 0.5 shades exactly its footprint under an overhead sun."""
    blocker = square(0.5, size=0.4, x0=0.3, y0=0.3)      # facing up, towards the sun
    r = plane_with([SunLight((0, 0, -1), (1, 1, 1))], extra=[blocker], patch_size=0.1)
    on_floor = r.patch_face == 0
    c = r.patches.centroid[on_floor]
    under = (np.abs(c[:, 0] - 0.5) < 0.2) & (np.abs(c[:, 1] - 0.5) < 0.2)
    H = r.direct_irradiance[on_floor, 0]
    assert (H[under] == 0).all() and np.allclose(H[~under], 1.0)
    assert r.face_irradiance[0, 0] == pytest.approx(1 - 0.16, rel=1e-9)


def test_point_light_mean_irradiance_matches_solid_angle():
    P, h = 10.0, 0.3
    r = plane_with([PointLight((0.0, 0.0, h), (P, P, P))], patch_size=0.05)
    truth = P / (4 * np.pi) * rectangle_solid_angle_from_corner(1, 1, h)
    assert r.face_irradiance[0, 0] == pytest.approx(truth, rel=0.005)


def test_uniform_sky_on_open_plane_and_under_a_roof():
    open_plane = plane_with([Sky((0.2, 0.2, 0.2))])
    np.testing.assert_allclose(open_plane.face_irradiance[0], np.pi * 0.2, rtol=1e-9)
    # a black 2 x 2 roof at z = 1 over the plane hides the fraction F(plane -> roof) of the sky;
    # the sky is estimated by hemisphere rays, F by the contour integral (closed-form tested)
    roof = square(1.0, size=2.0, x0=-0.5, y0=-0.5, up=False)
    roofed = plane_with([Sky((1, 1, 1))], extra=[roof], patch_size=0.25)
    F = bake(two_polygon_scene(square(0.0), roof), patch_size=0.25, form_factors="analytic").face_irradiance[0, 0]
    assert 0.3 < F < 0.6
    assert roofed.face_irradiance[0, 0] / np.pi == pytest.approx(1 - F, abs=0.01)


def test_lights_are_reflected_like_other_energy():
    """A vertical sun lights the floor (rho 0.5) uniformly and misses the black wall standing on its
    edge; the wall receives only the floor's reflection: rho S F(wall -> floor), F = 0.200044."""
    wall = np.array([(0, 0, 0), (0, 1, 0), (0, 1, 1), (0, 0, 1)], float)      # x = 0, facing +x
    r = plane_with([SunLight((0, 0, -1), (2, 2, 2))], extra=[wall], patch_size=0.1)
    assert r.direct_irradiance[r.patch_face == 1].max() == 0
    np.testing.assert_allclose(r.face_radiosity[0], 0.5 * 2.0, rtol=1e-9)
    np.testing.assert_allclose(r.face_irradiance[1], 0.5 * 2.0 * perpendicular_rectangles(1, 1, 1), rtol=0.005)


def test_area_light_matches_emitting_face():
    """An AreaLight of exitance M gives the same irradiance as an emitting face: M x F."""
    light = AreaLight(square(1.0, up=False), (2.0, 2.0, 2.0))
    scene = Scene(square(0.0), [[0, 1, 2, 3]], [[0, 0, 0]], [[0, 0, 0]], lights=[light])
    result = bake(scene, patch_size=0.125, form_factors="analytic")
    assert result.face_irradiance[0, 0] == pytest.approx(2 * parallel_rectangles(1, 1, 1), rel=0.005)


def test_point_light_on_plane_matches_solid_angle():
    """Mean irradiance of a square under a point light: (P / 4 pi) * solid angle / area."""
    h, P = 0.8, 10.0
    scene = Scene(square(0.0), [[0, 1, 2, 3]], [[0.5] * 3], [[0, 0, 0]],
                  lights=[PointLight((0.0, 0.0, h), (P, P, P))])   # light above a corner
    result = bake(scene, patch_size=0.05, form_factors="analytic")
    truth = P / (4 * np.pi) * rectangle_solid_angle_from_corner(1, 1, h)
    assert result.face_irradiance[0, 0] == pytest.approx(truth, rel=0.005)
    assert result.face_radiosity[0, 0] == pytest.approx(0.5 * truth, rel=0.005)
