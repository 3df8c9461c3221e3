"""Hierarchical transport (core/hierarchy.py): sparse links to patches and clusters, refined where
the light changes, against the furnace, energy balance, closed-form exchange and the dense path."""
import numpy as np
import pytest

from radiosity_addon.core import InvalidScene, PointLight, SceneTooLarge, bake, clusters, hierarchy
from radiosity_addon.core.closed_forms import parallel_rectangles, point_to_parallel_rectangle
from radiosity_addon.core.scenes import cornell_box

from .builders import SceneBuilder, random_face_points
from .test_gather import _furnace_scene

bake_module = __import__("radiosity_addon.core.bake", fromlist=["bake"])


def _links_to_region(T, rows, region):
    """sum over rows of A_i * (F of row i into the nodes of `region`)."""
    m = np.isin(T.row, rows) & (T.tree.region[T.col] == region)
    return float((T.area[T.row[m]] * T.val[m]).sum())


def test_furnace_at_every_patch_and_point():
    """Contacts, intersecting boxes, a 1 mm crevice, a box against the wall, every face emitting 1 and
    reflecting 0.5: B = 2 at every patch open to the scene and at every surface point, with links to
    clusters; uniform B opens no link."""
    scene = _furnace_scene()
    result = bake(scene, patch_size=0.25, transport="hierarchical", tolerance=1e-7)
    T = result.transport
    assert result.stats["transport"] == "hierarchical"
    assert T.stats["cluster_links"] > 0.1 * T.stats["links"]
    assert T.stats["links_opened"] == 0
    hidden = result._context["hidden"]
    inside = (hidden["valid"] == 0) & (hidden["contact"] == 0)      # wholly inside an object
    np.testing.assert_allclose(result.radiosity[~inside], 2.0, rtol=1e-3)
    np.testing.assert_allclose(result.radiosity[inside], 1.0)        # its emission only
    x, n, f = random_face_points(scene, 2000, np.random.default_rng(4))
    B, valid = result.radiosity_at(x, n, f, return_valid=True)
    assert valid.mean() > 0.9
    np.testing.assert_allclose(B[valid], 2.0, rtol=0.01)


def _closed_room_with_lamp():
    """Closed 3 x 2 x 2 room of mixed reflectances, a 0.5 m emitting square under the ceiling, a box on
    the floor (its bottom touching it)."""
    b = SceneBuilder()
    b.grid(0, 3, 0, 2, 0.0, 6, rho=(0.7, 0.5, 0.3))
    b.box((0, 0, 0), (3, 2, 2), rho=0.6, outward=False, skip=("bottom",))
    b.box((0.5, 0.5, 0.0), (1.2, 1.1, 0.8), rho=(0.2, 0.8, 0.4))
    b.face([(1.25, 0.75, 1.99), (1.25, 1.25, 1.99), (1.75, 1.25, 1.99), (1.75, 0.75, 1.99)], 0.0, 10.0)
    return b.scene()


def test_energy_balance_in_a_closed_room():
    """All light emitted is absorbed: sum A_i E_i = sum A_i (1 - rho_i) H_i over the visible patch
    areas, within 1%; and the hierarchy agrees with the dense transport per patch."""
    scene = _closed_room_with_lamp()
    result = bake(scene, patch_size=0.2, transport="hierarchical")
    A = result.patch_visible_area[:, None]
    emitted = (A * result.emission).sum(axis=0)
    absorbed = (A * (1 - result.reflectance) * result.irradiance).sum(axis=0)
    np.testing.assert_allclose(absorbed, emitted, rtol=0.01)
    dense = bake(scene, patch_size=0.2, transport="dense")
    assert dense.stats["transport"] == "dense"
    Bd, Bh = dense.radiosity.sum(axis=1), result.radiosity.sum(axis=1)
    w = A[:, 0]
    assert np.sqrt((w * (Bh - Bd) ** 2).sum() / (w * Bd ** 2).sum()) < 0.02
    assert abs((w * Bh).sum() / (w * Bd).sum() - 1) < 0.005


def test_parallel_plates_exchange_the_closed_form_through_cluster_links_both_ways():
    """Two 1 m squares 1 m apart, facing, each cut into 64 patches: the links from one plate into the
    other carry A F_12 of the closed form (within 3%, the rays' noise is about 1%), both ways
    (reciprocity of the link transport), a good part of it through links to clusters."""
    b = SceneBuilder()
    b.grid(0, 1, 0, 1, 0.0, 8, up=True)
    b.grid(0, 1, 0, 1, 1.0, 8, up=False, emission=1.0)
    scene = b.scene()
    result = bake(scene, patch_size=0.125, transport="hierarchical")
    T = result.transport
    lower = np.flatnonzero(result.patches.centroid[:, 2] < 0.5)
    upper = np.flatnonzero(result.patches.centroid[:, 2] > 0.5)
    assert len(lower) == len(upper) == 64
    r_low, r_up = T.tree.region[lower[0]], T.tree.region[upper[0]]
    exact = parallel_rectangles(1.0, 1.0, 1.0)
    g12 = _links_to_region(T, lower, r_up)
    g21 = _links_to_region(T, upper, r_low)
    assert g12 == pytest.approx(exact, rel=0.03)
    assert g21 == pytest.approx(exact, rel=0.03)
    assert g12 == pytest.approx(g21, rel=0.03)
    assert T.reciprocity_error() < 1e-5                # open scene: no row rescaled after the balance
    # a good part of the exchange goes through links to clusters of the other plate
    m = np.isin(T.row, lower) & (T.tree.region[T.col] == r_up) & (T.col >= T.tree.n_patches)
    assert (T.area[T.row[m]] * T.val[m]).sum() > 0.2 * g12


def test_a_far_finely_cut_plate_is_a_few_links():
    """A 1 m plate of 1024 faces 6 m away, facing a small receiver: the receiver's rays hit many of its
    patches, but its links to it are a handful of clusters."""
    b = SceneBuilder()
    b.face([(0, 0, 0), (0.1, 0, 0), (0.1, 0.1, 0), (0, 0.1, 0)])          # receiver, up
    b.grid(-0.45, 0.55, -0.45, 0.55, 6.0, 32, up=False, emission=1.0)      # far plate, down
    scene = b.scene()
    result = bake(scene, patch_size=0.03, transport="hierarchical", rays_per_patch=4096)
    T = result.transport
    recv = np.flatnonzero(result.patches.centroid[:, 2] < 1)
    hits = np.isin(T.hit_row, recv)
    assert len(np.unique(T.hit_col[hits])) > 50
    links = np.isin(T.row, recv)
    assert links.sum() <= 4 * len(recv)
    # and carry the plate's form factor (the receiver is small: about the point value at its centre)
    exact = point_to_parallel_rectangle(-0.5, 0.5, -0.5, 0.5, 6.0)
    assert T.row_sums()[recv].mean() == pytest.approx(exact, rel=0.2)


def _shadowed_floor():
    """A 4 x 4 m floor (16 x 16 faces) under a point lamp with a 1 m square blocker between them,
    and a wall at x = 4 that sees the floor: the floor has a hard shadow edge."""
    b = SceneBuilder()
    b.grid(0, 4, 0, 4, 0.0, 16, rho=0.8)
    b.face([(1.5, 1.5, 1.0), (1.5, 2.5, 1.0), (2.5, 2.5, 1.0), (2.5, 1.5, 1.0)], 0.5)          # blocker, down
    b.face([(4, 0, 0), (4, 0, 3), (4, 4, 3), (4, 4, 0)], 0.5)                                     # wall, -x
    return b.scene([PointLight(np.array([2.0, 2.0, 2.5]), np.full(3, 200.0))])


def test_refinement_opens_the_links_to_clusters_across_the_shadow_edge(monkeypatch):
    """Without refinement some links go to floor clusters that straddle the shadow edge; refinement
    opens exactly those (each kept cluster link's error estimate is below the threshold), keeps the
    links to clusters wholly in light or shadow, and moves the wall closer to the dense result."""
    scene = _shadowed_floor()
    dense = bake(scene, patch_size=0.25, transport="dense")
    monkeypatch.setattr(hierarchy, "REFINE_PASSES", 0)
    coarse = bake(scene, patch_size=0.25, transport="hierarchical")
    monkeypatch.undo()
    fine = bake(scene, patch_size=0.25, transport="hierarchical")
    assert fine.transport.stats["links_opened"] > 0
    assert coarse.transport.stats["links_opened"] == 0

    def straddling(result):
        T = result.transport
        spread = T.tree.spread(result.radiosity)
        cl = T.col >= T.tree.n_patches
        i, C = T.row[cl], T.col[cl]
        err = T.val[cl] * result.reflectance[i].max(axis=1) * spread[C]
        return int((err > hierarchy.REFINE_ERROR * result.radiosity[i].sum(axis=1)).sum()), int(cl.sum())

    bad_coarse, n_coarse = straddling(coarse)
    bad_fine, n_fine = straddling(fine)
    assert bad_coarse > 0 and bad_fine <= 0.01 * bad_coarse
    assert n_fine > 0.5 * n_coarse                 # most cluster links stay: only the edge opens
    wall = np.flatnonzero(dense.patches.centroid[:, 0] > 3.99)
    assert wall.size
    err = lambda r: np.abs(r.radiosity[wall].sum(1) - dense.radiosity[wall].sum(1)).mean() / dense.radiosity[wall].sum(1).mean()
    assert err(fine) < 0.02
    assert err(fine) <= err(coarse) + 1e-3


def test_hierarchical_agrees_with_dense_on_the_cornell_box():
    scene, _ = cornell_box()
    d = bake(scene, transport="dense")
    h = bake(scene, transport="hierarchical")
    A = d.patch_visible_area
    Bd, Bh = d.radiosity.sum(axis=1), h.radiosity.sum(axis=1)
    lit = Bd > 1e-3 * Bd.max()
    assert np.sqrt((A[lit] * (Bh - Bd)[lit] ** 2).sum() / (A[lit] * Bd[lit] ** 2).sum()) < 0.01
    np.testing.assert_allclose(h.face_radiosity, d.face_radiosity, rtol=0.01, atol=1e-3 * Bd.max())
    assert h.stats["transport_bytes"] < d.stats["transport_bytes"] * 2


def test_auto_transport_and_bad_input(monkeypatch):
    scene = _closed_room_with_lamp()
    assert bake(scene, patch_size=0.5).stats["transport"] == "dense"
    monkeypatch.setattr(bake_module, "AUTO_HIERARCHICAL_PATCHES", 10)
    assert bake(scene, patch_size=0.5).stats["transport"] == "hierarchical"
    assert bake(scene, patch_size=0.5, solver="direct").stats["transport"] == "dense"
    with pytest.raises(InvalidScene, match="dense"):
        bake(scene, patch_size=0.5, transport="hierarchical", solver="direct")
    with pytest.raises(InvalidScene, match="clustered"):
        bake(scene, patch_size=0.5, transport="hierarchical", form_factors="raycast")
    with pytest.raises(InvalidScene, match="unknown transport"):
        bake(scene, patch_size=0.5, transport="sparse")
    with pytest.raises(SceneTooLarge, match="hierarchical transport's links"):
        bake(scene, patch_size=0.5, transport="hierarchical", max_memory=int(2.005e8))    # elements fit


def test_patches_are_smaller_along_the_shadow_edge(monkeypatch):
    """Patches follow the light: on a floor of 10 cm faces under a lamp and a square blocker, the
    patches within 0.2 m of the shadow's edge (the blocker's projection from the lamp) are on average
    less than 0.4 times the size of the others (cells across the edge are halved, clusters.
    REFINE_LEVELS); without the halving only the split along the edge makes them smaller; and no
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
    monkeypatch.setattr(clusters, "REFINE_LEVELS", 0)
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
