"""Sample points and directions (core.util.sampling) against brute force."""
import numpy as np

from radiosity_addon.core.util.sampling import (behind_directions, clipped_quad_points, cosine_directions, cosine_world,
                                               quad_points, to_world)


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


def test_cosine_world_is_cosine_directions_in_world_space():
    n = np.random.default_rng(10).normal(size=(300, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    a = to_world(cosine_directions(300, 50, np.random.default_rng(11)), n)
    assert np.array_equal(cosine_world(n, 50, np.random.default_rng(11)), a)
    assert a.shape == (300, 64, 3) and np.allclose(np.linalg.norm(a, axis=2), 1.0)
    assert (np.einsum("pkj,pj->pk", a, n) >= 0).all()


def test_behind_directions_are_the_cosine_directions_behind_the_plane():
    """Against rejection from the whole cosine hemisphere: the same share, (1 - cos theta) / 2, every
    direction in front of the normal and behind the plane, and the same distribution there (the means
    of the direction's components agree within the rejection sample's noise)."""
    rng = np.random.default_rng(4)
    n = rng.normal(size=(3, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    theta = np.radians([8.0, 37.0, 85.0])
    t = np.cross(n, rng.normal(size=(3, 3)))
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    g = np.cos(theta)[:, None] * n + np.sin(theta)[:, None] * t
    d, share = behind_directions(n, g, 4096, rng)
    np.testing.assert_allclose(share, (1 - np.cos(theta)) / 2, rtol=1e-12)
    assert np.allclose(np.linalg.norm(d, axis=2), 1.0)
    assert (np.einsum("pkj,pj->pk", d, n) >= 0).all() and (np.einsum("pkj,pj->pk", d, g) <= 1e-9).all()
    whole = cosine_world(n, 2048, rng)                                   # (3, 2025, 3)
    for i in range(3):
        keep = whole[i][whole[i] @ g[i] <= 0]
        np.testing.assert_allclose(len(keep) / len(whole[i]), share[i], atol=3e-3)
        spread = keep.std(axis=0) / np.sqrt(len(keep))
        assert (np.abs(d[i].mean(axis=0) - keep.mean(axis=0)) < 4 * spread + 2e-3).all()
