"""Patches made of elements (core.discretize.clusters): sized by the extent, not the tessellation;
never across regions, sides or materials; smaller where the light changes."""
import numpy as np
import pytest

from radiosity_addon.core import PointLight, Scene, bake
from radiosity_addon.core.discretize import clusters
from radiosity_addon.core.discretize.clusters import cluster
from radiosity_addon.core.discretize.elements import make_elements
from tests.support.builders import SceneBuilder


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


def test_patches_are_smaller_along_the_shadow_edge(monkeypatch):
    """Patches follow the light: on a floor of 10 cm faces under a lamp and a square blocker, the
    patches within 0.2 m of the shadow's edge (the blocker's projection from the lamp) are on average
    less than 0.4 times the size of the others (cells across the edge are halved, clusters.
    SPLIT_LEVELS); without the halving only the split along the edge makes them smaller; and no
    patch straddles the edge."""
    b = SceneBuilder()
    b.grid(0, 4, 0, 4, 0.0, 40, rho=0.8)                                                       # 10 cm faces
    b.face([(1.5, 1.5, 1.0), (1.5, 2.5, 1.0), (2.5, 2.5, 1.0), (2.5, 1.5, 1.0)], 0.5)           # blocker, down
    scene = b.scene([PointLight(np.array([2.0, 2.0, 2.5]), np.full(3, 200.0))])
    half = 0.5 * 2.5 / 1.5                                  # the shadow: a square of half side 0.833 m
    edge_dist = lambda p: np.abs(np.maximum(np.abs(p[:, 0] - 2), np.abs(p[:, 1] - 2)) - half)

    def sizes(result):
        lay = result.layout
        floor = np.flatnonzero(lay.centroid[:, 2] < 0.01)
        near = edge_dist(lay.centroid[floor]) < 0.2
        return lay.area[floor][near].mean() / lay.area[floor][~near].mean(), floor

    result = bake(scene, patch_size=0.5)
    ratio, floor = sizes(result)
    assert ratio < 0.4
    monkeypatch.setattr(clusters, "SPLIT_LEVELS", 0)
    assert sizes(bake(scene, patch_size=0.5))[0] > 0.5
    lay, el = result.layout, result.elements
    # every floor patch lies on one side of the edge (its members' centres are all in or all out)
    mp = lay.member_patch
    e = lay.members[:, 0]
    c = el.centroid[e]
    inside = np.maximum(np.abs(c[:, 0] - 2), np.abs(c[:, 1] - 2)) < half
    on_floor = np.isin(mp, floor) & (edge_dist(c) > 0.06)   # element centres clear of the edge itself
    mixed = np.bincount(mp[on_floor], weights=inside[on_floor], minlength=len(lay))
    count = np.bincount(mp[on_floor], minlength=len(lay))
    assert ((mixed > 0) & (mixed < count)).sum() == 0
