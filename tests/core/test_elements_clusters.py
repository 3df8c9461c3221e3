"""Elements (convex pieces of faces), patches made of them, and contacts between faces."""
import numpy as np
import pytest

from radiosity_addon.core import Scene, bake
from radiosity_addon.core.clusters import cluster
from radiosity_addon.core.contacts import Contacts, polygon_area
from radiosity_addon.core.elements import make_elements

from .builders import SceneBuilder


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


@pytest.mark.parametrize("cuts", [1, 10, 50])
def test_patch_count_follows_the_extent_not_the_tessellation(cuts):
    """A 2 x 2 m floor as 1, 100 or 2,500 faces: about (2 / 0.2)^2 = 100 patches each time."""
    b = SceneBuilder()
    b.grid(0, 2, 0, 2, 0.0, cuts)
    scene = b.scene()
    patches = cluster(scene, make_elements(scene, 0.2), 0.2)
    assert 80 <= len(patches) <= 150
    assert patches.area.sum() == pytest.approx(4.0)


def test_patches_keep_regions_sides_and_materials_apart():
    """A rug (its own mesh) lying 5 mm above a floor, a different material on half the floor and the
    back of a two-sided plate never share a patch with anything else."""
    b = SceneBuilder()
    floor = b.grid(0, 1, 0, 1, 0.0, 10, rho=0.5)
    rug = b.grid(0.2, 0.8, 0.2, 0.8, 0.005, 6, rho=0.5)
    scene = b.scene()
    rho = scene.reflectance.copy()
    rho[floor[:50]] = 0.2
    two = np.zeros(scene.n_faces, bool)
    two[rug] = True
    scene = Scene(scene.vertices, scene.faces, rho, 0.0, two_sided=two)
    el = make_elements(scene, 0.3)
    patches = cluster(scene, el, 0.3)
    for p in range(len(patches)):
        m = patches.members[patches.first[p]:patches.first[p + 1]]
        faces = el.face[m[:, 0]]
        assert len(np.unique(m[:, 1])) == 1                    # one side
        assert np.isin(faces, rug).all() or not np.isin(faces, rug).any()
        assert len(np.unique(scene.reflectance[faces, 0])) == 1
    assert (patches.side == 1).sum() > 0


def test_contacts_cover_exactly_the_footprint():
    """A box standing on a 4 x 4 grid floor (bottom face on the floor): the contact pieces of the
    floor add up to the footprint's area, and those of the box's bottom too; a plate 1 mm up
    touches nothing; a sheet modelled as two back-to-back faces is not a contact."""
    b = SceneBuilder()
    b.grid(0, 2, 0, 2, 0.0, 4)
    box = b.box((0.3, 0.7, 0.0), (1.1, 1.2, 0.5))
    b.face([(1.3, 1.3, 1e-3), (1.8, 1.3, 1e-3), (1.8, 1.8, 1e-3), (1.3, 1.8, 1e-3)])
    sheet = [(0.2, 1.5, 0.6), (0.6, 1.5, 0.6), (0.6, 1.9, 0.6), (0.2, 1.9, 0.6)]
    b.face(sheet)
    b.face(sheet[::-1])
    scene = b.scene()
    c = Contacts(scene, 1e-5)
    area = np.abs(polygon_area(c.poly, c.count))
    on_floor = c.face < 16
    assert area[on_floor].sum() == pytest.approx(0.8 * 0.5, rel=1e-9)
    assert area[c.face == box["bottom"]].sum() == pytest.approx(0.8 * 0.5, rel=1e-9)
    assert set(c.face) <= set(range(16)) | {box["bottom"]}
    pf, _ = c.partner(np.array([[0.5, 1.0, 0.0], [1.5, 1.5, 0.0]]), np.array([4 * 2 + 1, 3 * 4 + 3]), np.zeros(2, int))
    assert pf[0] == box["bottom"] and pf[1] == -1


def test_a_tessellated_mesh_bakes_faster_with_patches_than_faces():
    """A 2 x 2 m floor of 2,500 faces under an emitter: one patch per about 0.2 x 0.2 m (not per
    face), and the floor's mean irradiance matches the single-face floor's within 1%."""
    means = []
    for cuts in (1, 50):
        b = SceneBuilder()
        b.grid(0, 2, 0, 2, 0.0, cuts, rho=0.5)
        b.face([(0.5, 0.5, 1), (0.5, 1.5, 1), (1.5, 1.5, 1), (1.5, 0.5, 1)], rho=0.0, emission=10.0)
        scene = b.scene()
        r = bake(scene, patch_size=0.2)
        assert r.stats["n_patches"] < 200
        floor = r.patch_face < scene.n_faces - 1
        means.append((r.irradiance[floor, 0] * r.patch_area[floor]).sum() / r.patch_area[floor].sum())
    assert means[1] == pytest.approx(means[0], rel=0.01)
