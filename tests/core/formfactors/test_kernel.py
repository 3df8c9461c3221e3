"""The exact point-to-polygon kernel (core.formfactors.kernel) against the corner formula, and its
clipping at the receiver's tangent plane."""
import numpy as np
import pytest

from radiosity_addon.core.formfactors.kernel import point_to_polygon
from tests.support.builders import square


def test_point_to_polygon_kernel_against_solid_angle_formula():
    """Differential area to a parallel rectangle: sum of corner formulas (Nusselt analogue)."""
    def corner(X, Y):
        return 1 / (2 * np.pi) * (X / np.sqrt(1 + X * X) * np.arctan(Y / np.sqrt(1 + X * X))
                                  + Y / np.sqrt(1 + Y * Y) * np.arctan(X / np.sqrt(1 + Y * Y)))
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.random(50), rng.random(50), np.zeros(50)])
    poly = np.repeat(square(0.7, up=False)[None], 50, axis=0)
    got = point_to_polygon(pts, np.tile([0, 0, 1.0], (50, 1)), poly, np.tile([0, 0, -1.0], (50, 1)))
    h = 0.7
    x, y = pts[:, 0], pts[:, 1]
    want = (corner(x / h, y / h) + corner((1 - x) / h, y / h) + corner(x / h, (1 - y) / h)
            + corner((1 - x) / h, (1 - y) / h))
    np.testing.assert_allclose(got, want, rtol=1e-10)


def test_point_to_polygon_clips_polygon_crossing_the_tangent_plane():
    """A wall through the receiver's plane: only the part above counts (clipping + chord)."""
    x = np.array([[0.5, 0.5, 0.0]])
    n = np.array([[0, 0, 1.0]])
    through = np.array([[(1, 0, -1), (1, 0, 1), (1, 1, 1), (1, 1, -1)]], float)
    above = np.array([[(1, 0, 0), (1, 0, 1), (1, 1, 1), (1, 1, 0)]], float)
    nrm = np.array([[-1.0, 0, 0]])
    a = point_to_polygon(x, n, through, nrm)
    b = point_to_polygon(x, n, above, nrm)
    assert a[0] > 0.1
    assert a[0] == pytest.approx(b[0], rel=1e-12)
    # behind the emitter (one-sided) or entirely below the tangent plane: zero
    assert point_to_polygon(x, n, through, -nrm)[0] == 0.0
    below = above - np.array([0, 0, 1.0])
    assert point_to_polygon(x, n, below, nrm)[0] == 0.0
