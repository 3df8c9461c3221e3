"""Polygon geometry helpers (pure NumPy, float64).

Conventions: a polygon is a sequence of 3-D points; its front side is the one from which the
vertices appear counter-clockwise (right-hand rule), and its normal points to that side.
"""
import numpy as np


def newell_normal(poly):
    """Unnormalised Newell normal of a polygon (n,3); its length is twice the polygon's area."""
    p = np.asarray(poly, dtype=np.float64)
    q = np.roll(p, -1, axis=0)
    return np.cross(p, q).sum(axis=0)


def plane_basis(normal):
    """Two unit tangents (t, b) with (t, b, normal) right-handed and orthonormal. normal: (...,3)."""
    n = np.asarray(normal, dtype=np.float64)
    helper = np.where(np.abs(n[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    t = np.cross(helper, n)
    t /= np.linalg.norm(t, axis=-1, keepdims=True)
    b = np.cross(n, t)
    return t, b


def project_2d(poly, normal):
    """Coordinates (n,2) of a polygon in its own plane, orientation preserved (CCW stays CCW)."""
    t, b = plane_basis(normal)
    p = np.asarray(poly, dtype=np.float64)
    return np.stack([p @ t, p @ b], axis=-1)


def _cross2(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def is_convex_2d(p2):
    """True if the CCW 2-D polygon is convex (collinear vertices allowed)."""
    n = len(p2)
    for k in range(n):
        if _cross2(p2[k], p2[(k + 1) % n], p2[(k + 2) % n]) < -1e-12 * _scale2(p2):
            return False
    return True


def _scale2(p2):
    ext = np.ptp(p2, axis=0)
    return float(ext.max() ** 2) if ext.size else 1.0


def triangulate_2d(p2):
    """Ear-clipping triangulation of a simple CCW polygon; returns (n-2,3) local vertex indices."""
    idx = list(range(len(p2)))
    tris = []
    eps = 1e-12 * _scale2(p2)
    guard = 0
    while len(idx) > 3 and guard < 10 * len(p2) ** 2:
        guard += 1
        m = len(idx)
        for k in range(m):
            i0, i1, i2 = idx[(k - 1) % m], idx[k], idx[(k + 1) % m]
            if _cross2(p2[i0], p2[i1], p2[i2]) <= eps:
                continue  # reflex or collinear corner: not an ear
            inside = False
            for j in idx:
                if j in (i0, i1, i2):
                    continue
                if (_cross2(p2[i0], p2[i1], p2[j]) >= -eps and _cross2(p2[i1], p2[i2], p2[j]) >= -eps
                        and _cross2(p2[i2], p2[i0], p2[j]) >= -eps):
                    inside = True
                    break
            if not inside:
                tris.append((i0, i1, i2))
                del idx[k]
                break
        else:
            break  # no ear found: self-intersecting polygon
    if len(idx) == 3:
        tris.append(tuple(idx))
    if len(tris) != len(p2) - 2:
        raise ValueError("polygon is not simple (self-intersecting)")
    return np.array(tris, dtype=np.int64)


def convex_hull(p):
    """Indices of the 2-D convex hull of points p (n,2), counter-clockwise (monotone chain)."""
    order = np.lexsort((p[:, 1], p[:, 0]))
    pts = p[order]
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = (np.abs(np.diff(pts, axis=0)) > 1e-12 * (np.ptp(p) + 1e-300)).any(axis=1)
    pts, order = pts[keep], order[keep]

    def half(idx):
        out = []
        for i in idx:              # a Python loop over hull candidates: a few hundred points at most
            while len(out) >= 2:
                a, b = pts[out[-2]], pts[out[-1]]
                if (b[0] - a[0]) * (pts[i][1] - a[1]) - (b[1] - a[1]) * (pts[i][0] - a[0]) <= 0:
                    out.pop()
                else:
                    break
            out.append(i)
        return out
    lower = half(range(len(pts)))
    upper = half(range(len(pts) - 1, -1, -1))
    return order[np.array(lower[:-1] + upper[:-1])]
