"""The core's array and geometry helpers against brute force: what the fast paths must give."""
import numpy as np

from radiosity_addon.core import threads
from radiosity_addon.core.arrays import row_ids, unique_inverse
from radiosity_addon.core.hierarchy import balance_links
from radiosity_addon.core.sampling import clipped_quad_points, quad_points
from radiosity_addon.core.scene import _faces_at_once, _faces_one_by_one
from radiosity_addon.core.spatial import SphereIndex


def test_row_ids_number_rows_as_unique_does():
    rng = np.random.default_rng(0)
    a = rng.integers(-3, 4, size=(5000, 4))
    expected = np.unique(a, axis=0, return_inverse=True)[1].ravel()
    assert np.array_equal(row_ids(*a.T), expected)
    # columns of different dtypes: the same rows share an id, different rows never do
    ids = row_ids(a[:, 0], a[:, 1].astype(np.float64), a[:, 2] > 0)
    key = np.unique(np.column_stack([a[:, 0], a[:, 1], a[:, 2] > 0]), axis=0, return_inverse=True)[1].ravel()
    assert np.array_equal(ids, key)


def test_sphere_index_finds_exactly_the_pairs_within_the_radius():
    rng = np.random.default_rng(1)
    centres = rng.random((3000, 3)) * [4, 3, 2]
    radii = np.exp(rng.normal(np.log(0.1), 1.0, 3000))          # many levels, some far above the cells
    points = rng.random((700, 3)) * [4.4, 3.3, 2.2] - 0.2
    q, s = SphereIndex(centres, radii).within(points)
    d2 = ((points[:, None] - centres[None]) ** 2).sum(axis=2)
    want = np.flatnonzero((d2 < radii[None] ** 2).ravel())
    assert np.array_equal(np.sort(q * len(centres) + s), want)


def test_clipped_points_lie_in_front_and_match_whole_quads_elsewhere():
    rng = np.random.default_rng(2)
    N = 4000
    base, a, b = rng.normal(size=(3, N, 3))
    quads = np.stack([base, base + a, base + a + b, base + b], axis=1)
    x = rng.normal(size=(N, 3))
    n = rng.normal(size=(N, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    u = rng.random((N, 3, 2))
    p = clipped_quad_points(quads, x, n, u)
    h = np.einsum("nkj,nj->nk", quads - x[:, None], n)
    straddle = (h < 0).any(axis=1) & (h >= 0).any(axis=1)
    in_front = np.einsum("nsj,nj->ns", p - x[:, None], n)
    assert (in_front[straddle] >= -1e-9).all()
    assert np.allclose(p[~straddle], quad_points(quads[~straddle][:, None], u[~straddle]))


def test_faces_at_once_agree_with_one_by_one_and_refuse_what_it_refuses():
    rng = np.random.default_rng(3)
    faces = [rng.choice(50, size=k, replace=False) for k in rng.integers(3, 8, 2000)] + [[1, 2, 3], (4, 5, 6, 7)]
    fast, slow = _faces_at_once(faces, 50), _faces_one_by_one(faces, 50)
    assert len(fast) == len(slow) and all(np.array_equal(f, g) and f.dtype == g.dtype for f, g in zip(fast, slow))
    for bad in ([[0, 1, 1]], [[0, 1]], [[0, 1, 50]], [[0, 1, 2.5]], [[[0, 1, 2]]], ["012"], [[0, 1, 2], 5]):
        assert _faces_at_once(bad, 50) is None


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


def test_unique_inverse_is_numpys_unique():
    rng = np.random.default_rng(5)
    for key in (rng.integers(0, 50_000, 1_500_000),                 # many repeats across the median
                np.full(1_200_000, 7), rng.integers(0, 2 ** 40, 1_100_000)):
        uk, inv = unique_inverse(key)
        want_uk, want_inv = np.unique(key, return_inverse=True)
        assert np.array_equal(uk, want_uk) and np.array_equal(inv, want_inv.ravel())


def test_split_covers_the_range_and_cuts_only_between_runs(monkeypatch):
    monkeypatch.setattr(threads, "MAX_WORKERS", 4)
    monkeypatch.setattr(threads.os, "cpu_count", lambda: 4)
    runs = np.repeat(np.arange(50), np.random.default_rng(6).integers(1, 9, 50))
    chunks = threads.split(len(runs), runs=runs, min_chunk=1)
    assert len(chunks) > 1 and chunks[0][0] == 0 and chunks[-1][1] == len(runs)
    assert all(a[1] == b[0] for a, b in zip(chunks[:-1], chunks[1:]))
    assert all(runs[s] != runs[s - 1] for s, _ in chunks[1:])
    assert threads.split(10, min_chunk=100) == [(0, 10)]
    assert threads.chunk_map(lambda a, b: b - a, len(runs), runs=runs, min_chunk=1) == [b - a for a, b in chunks]


def test_link_transport_in_chunks_is_the_same_as_whole(monkeypatch):
    from radiosity_addon.core import bake
    from radiosity_addon.core.scenes import cornell_box
    result = bake(cornell_box()[0], patch_size=0.1, transport="hierarchical")
    T = result.transport
    B = np.random.default_rng(7).random((len(T), 3))
    whole = T._targets(np.arange(len(T.hit_row))), T.matvec(B)
    monkeypatch.setattr(threads, "MIN_CHUNK", 64)
    assert len(threads.split(len(T.hit_row), runs=T.hit_row)) > 1
    chunked = T._targets(np.arange(len(T.hit_row))), T.matvec(B)
    assert np.array_equal(whole[0], T.hit_target) and np.array_equal(chunked[0], whole[0])
    assert np.array_equal(chunked[1], whole[1])


def test_contact_boxes_hold_every_point_the_convex_test_accepts():
    from radiosity_addon.core.contacts import _accept_boxes, _ccw, _inside_convex
    rng = np.random.default_rng(9)
    n, tol = 3000, 0.05
    # triangles and quads, many of them slivers with very sharp corners
    a = rng.random((n, 2))
    b = a + rng.normal(size=(n, 2))
    c = a + (b - a) * rng.random((n, 1)) + rng.normal(size=(n, 2)) * 10.0 ** rng.uniform(-4, 0, (n, 1))
    poly = np.zeros((n, 6, 2))
    poly[:, :3] = np.stack([a, b, c], axis=1)
    cnt = np.full(n, 3)
    poly = _ccw(poly, cnt)
    box = _accept_boxes(poly, cnt, tol)
    i = np.repeat(np.arange(n), 200)
    u, v = (poly[i, rng.integers(0, 3, len(i))] + rng.normal(size=(len(i), 2)) * 3 * tol).T
    ok = _inside_convex(poly[i], cnt[i], u, v, tol)
    inside_box = (u >= box[i, 0]) & (u <= box[i, 1]) & (v >= box[i, 2]) & (v <= box[i, 3])
    assert ok.sum() > 1000 and (inside_box | ~ok).all()


def test_cosine_world_is_cosine_directions_in_world_space():
    from radiosity_addon.core.sampling import cosine_directions, cosine_world, to_world
    n = np.random.default_rng(10).normal(size=(300, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    a = to_world(cosine_directions(300, 50, np.random.default_rng(11)), n)
    assert np.array_equal(cosine_world(n, 50, np.random.default_rng(11)), a)
    assert a.shape == (300, 64, 3) and np.allclose(np.linalg.norm(a, axis=2), 1.0)
    assert (np.einsum("pkj,pj->pk", a, n) >= 0).all()
