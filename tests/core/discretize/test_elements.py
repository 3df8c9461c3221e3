"""Elements (core.discretize.elements): the convex pieces of faces, without slivers."""
import numpy as np
import pytest

from radiosity_addon.core import Scene
from radiosity_addon.core.discretize.clusters import cluster
from radiosity_addon.core.discretize.elements import make_elements


def _min_angle(corners):
    """Smallest interior angle (radians) of each triangle element (corner 3 repeats corner 2)."""
    t = corners[:, :3]
    ang = []
    for k in range(3):
        a, b = t[:, (k + 1) % 3] - t[:, k], t[:, (k + 2) % 3] - t[:, k]
        cos = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
        ang.append(np.arccos(np.clip(cos, -1, 1)))
    return np.min(ang, axis=0)


def test_a_long_thin_triangle_is_cut_across_its_length_without_slivers():
    """1 m x 2 cm triangle, size 0.1 m: longest-edge bisection gives pieces no longer than 0.1 m,
    about as many as the length needs (54; a similar-triangle grid: m^2 = 100), and no angle below
    half the triangle's smallest."""
    tri = np.array([(0, 0, 0), (1, 0, 0), (0.5, 0.02, 0)], float)
    scene = Scene(tri, [[0, 1, 2]], 0.5, 0.0)
    el = make_elements(scene, 0.1)
    edges = np.linalg.norm(el.corners[:, [1, 2, 0]] - el.corners[:, :3], axis=2)
    assert edges.max() <= 0.1 * (1 + 1e-9)
    assert len(el) <= 64
    assert el.area.sum() == pytest.approx(scene.face_area[0], rel=1e-12)
    assert _min_angle(el.corners).min() >= 0.5 * _min_angle(tri[None, [0, 1, 2, 2]])[0] - 1e-9


def test_an_ngon_cap_becomes_a_star_and_one_patch():
    """A 32-sided cap of radius 0.1 m smaller than the patch size: 32 wedges around the centre (no
    thin fan from one corner), all in one patch of the cap's area."""
    a = 2 * np.pi * np.arange(32) / 32
    V = np.stack([0.1 * np.cos(a), 0.1 * np.sin(a), np.zeros(32)], axis=1)
    scene = Scene(V, [list(range(32))], 0.5, 0.0)
    el = make_elements(scene, 0.5)
    assert len(el) == 32
    assert np.allclose(el.corners[:, 0], 0.0)                 # every wedge starts at the centre
    patches = cluster(scene, el, 0.5)
    assert len(patches) == 1 and patches.area[0] == pytest.approx(scene.face_area[0])
