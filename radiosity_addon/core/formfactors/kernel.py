"""Exact point-to-polygon form factor (Lambert / Nusselt contour integral), vectorised.

F(dA -> polygon) = 1/(2 pi) | sum_edges gamma_k (n . u_k) |, R_k = vertex_k - x,
u_k = unit(R_k x R_k+1), gamma_k = angle between R_k and R_k+1.

The polygon is first clipped to the receiver's upper half-space (h = n.R >= 0): each edge is cut
where it crosses the tangent plane, and for a convex polygon the clipped part is closed by one chord
in that plane from the exit point to the entry point. Polygons are convex here (patches are), so
there is at most one exit and one entry per polygon. The emitter is one-sided: a receiver point
behind the polygon's plane gets zero. Edges of zero length (a triangle's repeated corner)
contribute zero. Arithmetic is written per component on (N,K) arrays, which is several times
faster in NumPy than generic cross/einsum calls.
"""
import numpy as np

TWO_PI = 2.0 * np.pi


def _edge_terms(ax, ay, az, bx, by, bz, nx, ny, nz):
    """gamma * (n . unit(a x b)) per edge; all arguments broadcast together."""
    cx = ay * bz - az * by
    cy = az * bx - ax * bz
    cz = ax * by - ay * bx
    s = np.sqrt(cx * cx + cy * cy + cz * cz)
    d = ax * bx + ay * by + az * bz
    nc = nx * cx + ny * cy + nz * cz
    gamma = np.arctan2(s, d)
    ok = s > 1e-30
    return np.where(ok, gamma * nc / np.where(ok, s, 1.0), 0.0)


def point_to_polygon(x, n, poly, poly_normal, dtype=np.float64):
    """Form factor from differential areas to convex polygons, one pair per row.

    x: (N,3) receiver points, n: (N,3) their unit normals, poly: (N,K,3) emitter corners (CCW about
    poly_normal), poly_normal: (N,3) unit. Returns (N,) float64 in [0, 1].
    dtype: arithmetic precision after subtracting x; float32 keeps about 1e-5 relative accuracy
    for a patch 50 sizes away (the contour terms cancel by about size/distance) at twice the speed.
    """
    x = np.asarray(x, dtype=np.float64)
    n = np.asarray(n, dtype=dtype)
    R = np.moveaxis((np.asarray(poly) - x[:, None, :]).astype(dtype), 2, 0)   # (3,N,K)
    nx, ny, nz = (n[:, k:k + 1] for k in range(3))
    h = R[0] * nx + R[1] * ny + R[2] * nz                                        # (N,K)
    facing = np.einsum("nc,nc->n", x - poly[:, 0], poly_normal) > 0
    out = np.zeros(len(x), dtype=np.float64)
    above = h >= 0
    full = facing & above.all(axis=1)
    if full.any():
        Rf = R[:, full]
        Rb = np.roll(Rf, -1, axis=2)
        t = _edge_terms(Rf[0], Rf[1], Rf[2], Rb[0], Rb[1], Rb[2], nx[full], ny[full], nz[full])
        out[full] = np.abs(t.sum(axis=1))
    part = facing & ~above.all(axis=1) & (h > 0).any(axis=1)
    if part.any():
        out[part] = _clipped(R[:, part].astype(np.float64), h[part].astype(np.float64),
                             n[part].astype(np.float64))
    return out / TWO_PI


def _clipped(R, h, n):
    """|contour sum| of polygons (3,N,K) clipped to h >= 0 (h: (N,K) heights)."""
    nx, ny, nz = (n[:, k:k + 1] for k in range(3))
    Rb = np.roll(R, -1, axis=2)
    hb = np.roll(h, -1, axis=1)
    up_a, up_b = h >= 0, hb >= 0
    cross = up_a != up_b
    t = np.where(cross, h / np.where(cross, h - hb, 1.0), 0.0)
    X = R + t * (Rb - R)                                  # crossing points (valid where cross)
    start = np.where(up_a, R, X)
    end = np.where(up_b, Rb, X)
    keep = up_a | up_b
    total = (_edge_terms(*start, *end, nx, ny, nz) * keep).sum(axis=1)
    exits = up_a & ~up_b                                   # chord: exit point -> entry point
    entries = ~up_a & up_b
    has_chord = exits.any(axis=1) & entries.any(axis=1)
    ex = (X * exits).sum(axis=2)
    en = (X * entries).sum(axis=2)
    chord = _edge_terms(*ex, *en, n[:, 0], n[:, 1], n[:, 2])
    return np.abs(total + np.where(has_chord, chord, 0.0))
