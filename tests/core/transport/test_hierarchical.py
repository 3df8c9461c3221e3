"""Hierarchical transport (core.transport.hierarchical): sparse links to patches and clusters, refined
where the light changes, against the furnace, energy balance, closed-form exchange and the dense path;
its link balance and its chunked passes against the whole."""
import importlib

import numpy as np
import pytest

from radiosity_addon.core import InvalidScene, PointLight, SceneTooLarge, bake
from radiosity_addon.core.transport import hierarchical
from radiosity_addon.core.transport.hierarchical import balance_links
from radiosity_addon.core.util import threads
from tests.support.builders import SceneBuilder, furnace_scene, random_face_points
from tests.support.closed_forms import parallel_rectangles, point_to_parallel_rectangle
from tests.support.scenes import cornell_box

bake_module = importlib.import_module("radiosity_addon.core.bake")


def _links_to_region(T, rows, region):
    """sum over rows of A_i * (F of row i into the nodes of `region`)."""
    m = np.isin(T.row, rows) & (T.tree.region[T.col] == region)
    return float((T.area[T.row[m]] * T.val[m]).sum())


def test_furnace_at_every_patch_and_point():
    """Contacts, intersecting boxes, a 1 mm crevice, a box against the wall, every face emitting 1 and
    reflecting 0.5: B = 2 at every patch open to the scene and at every surface point, with links to
    clusters; uniform B opens no link."""
    scene = furnace_scene()
    result = bake(scene, patch_size=0.25, transport="hierarchical", tolerance=1e-7)
    T = result.transport
    assert result.stats["transport"] == "hierarchical"
    assert T.stats["cluster_links"] > 0.1 * T.stats["links"]
    assert T.stats["links_opened"] == 0
    hidden = result._state.hidden
    inside = (hidden.valid == 0) & (hidden.contact == 0)      # wholly inside an object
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
    monkeypatch.setattr(hierarchical, "REFINE_PASSES", 0)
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
        return int((err > hierarchical.REFINE_ERROR * result.radiosity[i].sum(axis=1)).sum()), int(cl.sum())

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


def test_balance_links_keeps_reciprocity_and_meets_the_targets():
    rng = np.random.default_rng(4)
    P = 60
    area = rng.random(P) + 0.5
    G = rng.random((P, P)) * (rng.random((P, P)) < 0.3)
    G = G + G.T                                          # A_i F_ij symmetric
    F = G / area[:, None] / G.sum(axis=1, keepdims=True).max() * 0.9
    i, j = np.nonzero(F)
    target = np.where(rng.random(P) < 0.5, 0.8, np.nan)
    v = balance_links(i, j, F[i, j], area, target, iterations=2000, tol=1e-10)
    S = np.zeros((P, P))
    S[i, j] = v
    AS = area[:, None] * S
    assert np.allclose(AS, AS.T, rtol=1e-12, atol=0)
    rows = S.sum(axis=1)
    fixed = np.isfinite(target)
    assert np.allclose(rows[fixed], 0.8, atol=1e-8) and (rows <= 1 + 1e-9).all()
    # the entries in any order: the same values
    p = rng.permutation(len(i))
    assert np.allclose(balance_links(i[p], j[p], F[i, j][p], area, target, iterations=2000, tol=1e-10), v[p])


def test_balance_links_in_chunks_is_the_same_as_whole(monkeypatch):
    rng = np.random.default_rng(8)
    P = 300
    area = rng.random(P) + 0.5
    G = rng.random((P, P)) * (rng.random((P, P)) < 0.2)
    G = G + G.T
    F = G / area[:, None] / G.sum(axis=1, keepdims=True).max() * 0.9
    i, j = np.nonzero(F)
    target = np.where(rng.random(P) < 0.5, 0.8, np.nan)
    whole = balance_links(i, j, F[i, j], area, target)
    monkeypatch.setattr(threads, "MIN_CHUNK", 100)
    assert len(threads.split(len(i), runs=i)) > 1
    assert np.array_equal(balance_links(i, j, F[i, j], area, target), whole)


def test_link_transport_in_chunks_is_the_same_as_whole(monkeypatch):
    result = bake(cornell_box()[0], patch_size=0.1, transport="hierarchical")
    T = result.transport
    B = np.random.default_rng(7).random((len(T), 3))
    whole = T._targets(np.arange(len(T.hit_row))), T.matvec(B)
    monkeypatch.setattr(threads, "MIN_CHUNK", 64)
    assert len(threads.split(len(T.hit_row), runs=T.hit_row)) > 1
    chunked = T._targets(np.arange(len(T.hit_row))), T.matvec(B)
    assert np.array_equal(whole[0], T.hit_target) and np.array_equal(chunked[0], whole[0])
    assert np.array_equal(chunked[1], whole[1])
