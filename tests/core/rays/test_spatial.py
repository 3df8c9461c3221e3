"""The sphere index (core.rays.spatial) against brute force."""
import numpy as np

from radiosity_addon.core.rays.spatial import SphereIndex


def test_sphere_index_finds_exactly_the_pairs_within_the_radius():
    rng = np.random.default_rng(1)
    centres = rng.random((3000, 3)) * [4, 3, 2]
    radii = np.exp(rng.normal(np.log(0.1), 1.0, 3000))          # many levels, some far above the cells
    points = rng.random((700, 3)) * [4.4, 3.3, 2.2] - 0.2
    q, s = SphereIndex(centres, radii).within(points)
    d2 = ((points[:, None] - centres[None]) ** 2).sum(axis=2)
    want = np.flatnonzero((d2 < radii[None] ** 2).ravel())
    assert np.array_equal(np.sort(q * len(centres) + s), want)
