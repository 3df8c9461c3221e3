"""Grids over convex quads and triangles, and the area and centroid of bilinear quads: the
subdivision rules shared by the uniform patches and the elements.

A piece is stored as a bilinear quad `corners` (n,4,3) in CCW order; a triangle repeats its last
corner (corners[:, 3] == corners[:, 2]), which keeps later code branch-free: the repeated edge has
zero length and contributes nothing to contour integrals.
"""
import numpy as np


def divisions(qv, tv, patch_size):
    def edge(a, b):
        return np.linalg.norm(b - a, axis=-1)
    m1 = np.maximum(edge(qv[:, 0], qv[:, 1]), edge(qv[:, 3], qv[:, 2]))
    m2 = np.maximum(edge(qv[:, 0], qv[:, 3]), edge(qv[:, 1], qv[:, 2]))
    mt = np.maximum.reduce([edge(tv[:, 0], tv[:, 1]), edge(tv[:, 1], tv[:, 2]), edge(tv[:, 2], tv[:, 0])]) \
        if len(tv) else np.zeros(0)
    ceil = lambda x: np.maximum(1, np.ceil(x / patch_size * (1 - 1e-9))).astype(np.int64)
    return ceil(m1), ceil(m2), ceil(mt)


def grid_quads(q, a, b):
    """(n,4,3) convex planar quads -> (n, a*b, 4, 3) bilinear sub-quads, CCW kept."""
    u = np.linspace(0.0, 1.0, a + 1)[None, :, None, None]
    v = np.linspace(0.0, 1.0, b + 1)[None, None, :, None]
    q0, q1, q2, q3 = (q[:, k][:, None, None, :] for k in range(4))
    nodes = (1 - u) * (1 - v) * q0 + u * (1 - v) * q1 + u * v * q2 + (1 - u) * v * q3  # (n,a+1,b+1,3)
    c = np.stack([nodes[:, :-1, :-1], nodes[:, 1:, :-1], nodes[:, 1:, 1:], nodes[:, :-1, 1:]], axis=3)
    return c.reshape(len(q), a * b, 4, 3)


def grid_triangles(t, m):
    """(n,3,3) triangles -> (n, m*m, 4, 3) sub-triangles (last corner repeated), CCW kept."""
    i, j = np.meshgrid(np.arange(m + 1), np.arange(m + 1), indexing="ij")
    keep = i + j <= m
    i, j = i[keep], j[keep]
    index = -np.ones((m + 1, m + 1), dtype=np.int64)
    index[i, j] = np.arange(len(i))
    up = [(index[a, b], index[a + 1, b], index[a, b + 1]) for a in range(m) for b in range(m - a)]
    down = [(index[a + 1, b], index[a + 1, b + 1], index[a, b + 1]) for a in range(m) for b in range(m - a - 1)]
    tri = np.array(up + down, dtype=np.int64)
    tri = np.concatenate([tri, tri[:, 2:3]], axis=1)  # repeat last corner
    t0, t1, t2 = t[:, 0][:, None], t[:, 1][:, None], t[:, 2][:, None]
    nodes = t0 + (i / m)[None, :, None] * (t1 - t0) + (j / m)[None, :, None] * (t2 - t0)  # (n,N,3)
    return nodes[:, tri]


def area_centroid(corners):
    """Area and area centroid of planar (possibly triangle) quads, split along the 0-2 diagonal."""
    c0, c1, c2, c3 = (corners[:, k] for k in range(4))
    a1 = 0.5 * np.linalg.norm(np.cross(c1 - c0, c2 - c0), axis=1)
    a2 = 0.5 * np.linalg.norm(np.cross(c2 - c0, c3 - c0), axis=1)
    area = a1 + a2
    cen = (a1[:, None] * (c0 + c1 + c2) + a2[:, None] * (c0 + c2 + c3)) / (3.0 * area[:, None])
    return area, cen
