"""Sample points on patches, directions on the hemisphere, and the warps of soft lights' samples
(the R2 low-discrepancy pattern, the concentric disc, cones).

Patches are bilinear quads (triangles repeat their last corner), parametrised by (u, v) in [0,1]^2:
x(u,v) = (1-u)(1-v) c0 + u(1-v) c1 + uv c2 + (1-u)v c3. Points come with area weights (the Jacobian
|dx/du x dx/dv|), normalised to sum to 1 per patch, so weighted means are area means.
"""
import numpy as np


def bilinear(corners, u, v):
    """Points (P,S,3) at parameters u, v of shape (P,S) or (S,)."""
    u = np.broadcast_to(u, (len(corners),) + np.shape(u)[-1:])[..., None]
    v = np.broadcast_to(v, (len(corners),) + np.shape(v)[-1:])[..., None]
    c = corners[:, None]
    return ((1 - u) * (1 - v) * c[..., 0, :] + u * (1 - v) * c[..., 1, :]
            + u * v * c[..., 2, :] + (1 - u) * v * c[..., 3, :])


def jacobian(corners, u, v):
    """Area element |dx/du x dx/dv| (P,S) at parameters u, v."""
    u = np.broadcast_to(u, (len(corners),) + np.shape(u)[-1:])[..., None]
    v = np.broadcast_to(v, (len(corners),) + np.shape(v)[-1:])[..., None]
    c = corners[:, None]
    du = (1 - v) * (c[..., 1, :] - c[..., 0, :]) + v * (c[..., 2, :] - c[..., 3, :])
    dv = (1 - u) * (c[..., 3, :] - c[..., 0, :]) + u * (c[..., 2, :] - c[..., 1, :])
    return np.linalg.norm(np.cross(du, dv), axis=-1)


def _weighted(corners, u, v):
    pts = bilinear(corners, u, v)
    w = jacobian(corners, u, v)
    if w.ndim == 1:
        w = w[None]
    w = w * np.ones(pts.shape[:2])
    w /= w.sum(axis=1, keepdims=True)
    return pts, w


def gauss_points(corners, n, quad_weights=True):
    """n x n Gauss-Legendre points on each patch: points (P,n*n,3) and area weights (P,n*n)."""
    x, wx = np.polynomial.legendre.leggauss(n)
    x, wx = 0.5 * (x + 1), 0.5 * wx
    u, v = (a.ravel() for a in np.meshgrid(x, x, indexing="ij"))
    wq = np.outer(wx, wx).ravel()
    pts = bilinear(corners, u, v)
    w = jacobian(corners, u, v) * wq
    w /= w.sum(axis=1, keepdims=True)
    return pts, w


def stratified_points(corners, n, rng):
    """n x n jittered points per patch (P,n*n,3) with area weights (P,n*n)."""
    P = len(corners)
    g = (np.arange(n * n) // n, np.arange(n * n) % n)
    u = (g[0][None] + rng.random((P, n * n))) / n
    v = (g[1][None] + rng.random((P, n * n))) / n
    return _weighted(corners, u, v)


def random_points(corners, count, rng):
    """`count` area-uniform random points per patch: (P,count,3) (see PatchSampler)."""
    P = len(corners)
    return PatchSampler(corners).sample(np.repeat(np.arange(P), count), rng).reshape(P, count, 3)


def tangent_frames(normals):
    """Orthonormal tangents (t, b) for unit normals (N,3), (t, b, n) right-handed."""
    n = np.asarray(normals, dtype=np.float64)
    helper = np.where(np.abs(n[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    t = np.cross(helper, n)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return t, np.cross(n, t)


def _cosine_grid(P, n, rng):
    """Local components (x, y, z) (P, k*k) each of stratified cosine-weighted directions, z = normal,
    k = ceil(sqrt(n)): one jittered sample per cell of a k x k grid over the unit square, mapped by
    Malley's method."""
    k = int(np.ceil(np.sqrt(n)))
    cells = np.arange(k * k)
    r1 = (cells // k + rng.random((P, k * k))) / k
    r2 = (cells % k + rng.random((P, k * k))) / k
    r = np.sqrt(r1)
    phi = 2 * np.pi * r2
    return r * np.cos(phi), r * np.sin(phi), np.sqrt(np.maximum(0.0, 1 - r1))


def cosine_directions(P, n, rng):
    """Stratified cosine-weighted local directions (P, k*k, 3), z = normal (see _cosine_grid)."""
    return np.stack(_cosine_grid(P, n, rng), axis=-1)


def cosine_world(normals, n, rng):
    """to_world(cosine_directions(len(normals), n, rng), normals), the same values with fewer
    temporaries (each world component written at once): (P, k*k, 3)."""
    lx, ly, lz = _cosine_grid(len(normals), n, rng)
    t, b = tangent_frames(normals)
    out = np.empty(lx.shape + (3,))
    for c in range(3):
        out[..., c] = lx * t[:, None, c] + ly * b[:, None, c] + lz * normals[:, None, c]
    return out


def behind_directions(normals, planes, k, rng):
    """Directions (P,k,3) cosine-distributed about unit normals (P,3) within the part of their
    hemisphere behind unit planes (P,3) (planes . normals >= 0), and that part's share (P,) of the
    cosine-weighted hemisphere, (1 - cos theta) / 2 for a tilt theta between the two.

    In the disc of Malley's method (a uniform point (u, v) of the unit disc gives the cosine
    direction (u, v, sqrt(1 - u^2 - v^2)), u towards the plane's tilt) the part behind the plane is
    the crescent u < -cos(theta) sqrt(1 - v^2): v has the disc's marginal density, 2 sqrt(1 - v^2) / pi
    (inverted by bisection, v = sin psi), and u is uniform across the crescent at that v. The
    uniforms are a shifted R2 pattern per point."""
    n = np.asarray(normals, dtype=np.float64)
    g = np.asarray(planes, dtype=np.float64)
    c = np.clip(np.einsum("ij,ij->i", g, n), 0.0, 1.0)
    x = g - c[:, None] * n
    norm = np.linalg.norm(x, axis=1)
    t, _ = tangent_frames(n)
    x = np.where((norm > 1e-12)[:, None], x / np.maximum(norm, 1e-300)[:, None], t)
    y = np.cross(n, x)
    a = shifted_pattern(len(n), k, rng)
    target = np.pi * (a[..., 0] - 0.5)                  # psi + sin(2 psi) / 2 = target, psi in [-pi/2, pi/2]
    lo, hi = np.full(target.shape, -np.pi / 2), np.full(target.shape, np.pi / 2)
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        low = mid + 0.5 * np.sin(2 * mid) < target
        lo, hi = np.where(low, mid, lo), np.where(low, hi, mid)
    psi = 0.5 * (lo + hi)
    v, w = np.sin(psi), np.cos(psi)
    u = -w * (c[:, None] + (1 - c[:, None]) * a[..., 1])
    z = np.sqrt(np.maximum(0.0, 1.0 - u * u - v * v))
    d = u[..., None] * x[:, None] + v[..., None] * y[:, None] + z[..., None] * n[:, None]
    return d, (1 - c) / 2


def to_world(local, normals):
    """Rotate local directions (P,S,3) (z along the normal) into world space."""
    t, b = tangent_frames(normals)
    return (local[..., 0:1] * t[:, None] + local[..., 1:2] * b[:, None] + local[..., 2:3] * normals[:, None])


class PatchSampler:
    """Area-uniform random points on patches chosen by index (one point per index).

    Each patch is split along its 0-2 diagonal; a point falls in either triangle in proportion to
    its area, then uniformly inside it (square-root barycentric mapping)."""

    def __init__(self, corners):
        c = np.asarray(corners, dtype=np.float64)
        e1, e2, e3 = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0], c[:, 3] - c[:, 0]
        a1 = np.linalg.norm(np.cross(e1, e2), axis=1)
        a2 = np.linalg.norm(np.cross(e2, e3), axis=1)
        # one row per patch: c0, e1, e2, e3, split fraction -> a single gather per sample
        self.table = np.concatenate([c[:, 0], e1, e2, e3, (a1 / (a1 + a2))[:, None]], axis=1)

    def sample(self, idx, rng):
        t = self.table[idx]
        r0, r1, r2 = rng.random((3, len(idx)))
        s = np.sqrt(r1)
        b1, b2 = (s * (1 - r2))[:, None], (s * r2)[:, None]
        first = (r0 < t[:, 12])[:, None]
        return t[:, 0:3] + np.where(first, b1 * t[:, 3:6] + b2 * t[:, 6:9], b1 * t[:, 6:9] + b2 * t[:, 9:12])


def quad_split(corners):
    """(...,) share of each quad's area (...,4,3) in its first triangle (0, 1, 2)."""
    c = corners
    a1 = np.linalg.norm(np.cross(c[..., 1, :] - c[..., 0, :], c[..., 2, :] - c[..., 0, :]), axis=-1)
    a2 = np.linalg.norm(np.cross(c[..., 2, :] - c[..., 0, :], c[..., 3, :] - c[..., 0, :]), axis=-1)
    return a1 / (a1 + a2)


def quad_points(corners, u, split=None):
    """Area-uniform points (...,3) on planar quads / triangles `corners` (...,4,3) for uniforms
    u (...,2), broadcast together. u[...,0] picks one of the two triangles along the 0-2 diagonal
    in proportion to its area and then a radius (square-root map), u[...,1] the position across,
    so stratified u give stratified points. split: quad_split(corners), if known."""
    c = corners
    split = quad_split(c) if split is None else split
    w = u[..., 0]
    first = w < split
    r1 = np.where(first, w / np.maximum(split, 1e-300), (w - split) / np.maximum(1 - split, 1e-300))
    s = np.sqrt(np.clip(r1, 0.0, 1.0))
    b1, b2 = (s * (1 - u[..., 1]))[..., None], (s * u[..., 1])[..., None]
    p0 = c[..., 0, :]
    pa = np.where(first[..., None], c[..., 1, :], c[..., 2, :])
    pb = np.where(first[..., None], c[..., 2, :], c[..., 3, :])
    return p0 + b1 * (pa - p0) + b2 * (pb - p0)


def clip_to_halfspace(corners, x, n):
    """Convex quads / triangles `corners` (N,4,3) clipped to the half-spaces (p - x) . n >= 0:
    (polygons (N,5,3), vertex counts (N,)) (count < 3: nothing is left)."""
    N = len(corners)
    h = np.einsum("nkj,nj->nk", corners - x[:, None], n)
    out = np.zeros((N, 8, 3))
    cnt = np.zeros(N, dtype=np.int64)
    rows = np.arange(N)
    for k in range(4):                       # one Sutherland-Hodgman pass over the four edges
        a, b = corners[:, k], corners[:, (k + 1) % 4]
        ha, hb = h[:, k], h[:, (k + 1) % 4]
        keep = ha >= 0
        out[rows[keep], cnt[keep]] = a[keep]
        cnt += keep
        cross = (ha >= 0) != (hb >= 0)
        t = np.where(cross, ha / np.where(cross, ha - hb, 1.0), 0.0)
        out[rows[cross], cnt[cross]] = (a + t[:, None] * (b - a))[cross]
        cnt += cross
    return out[:, :5], np.minimum(cnt, 5)


def clipped_quad_points(corners, x, n, u, split=None):
    """Area-uniform points (N,S,3) on the part of each quad / triangle (N,4,3) in front of the
    point x (N,3) with normal n, for uniforms u (N,S,2) (stratified u give stratified points);
    where nothing is in front, on the whole quad. Samples spent behind a receiver's horizon would
    carry no weight, so an element that straddles the horizon is sampled where it can be seen.
    Only the quads that straddle it are clipped (the others are sampled whole: the same points).
    split: (N,) quad_split(corners), if known."""
    corners = np.asarray(corners, dtype=np.float64)
    out = quad_points(corners[:, None], u, None if split is None else split[:, None])
    h = np.einsum("nkj,nj->nk", corners - x[:, None], n)
    cut = np.flatnonzero((h < 0).any(axis=1) & (h >= 0).any(axis=1))
    if cut.size:
        out[cut] = _clipped_points(corners[cut], x[cut], n[cut], u[cut], out[cut])
    return out


def _clipped_points(corners, x, n, u, whole):
    poly, cnt = clip_to_halfspace(corners, x, n)
    v0 = poly[:, :1]
    tris = np.stack([np.broadcast_to(v0, (len(poly), 3, 3)), poly[:, 1:4], poly[:, 2:5]], axis=2)   # (N,3,3,3)
    live = np.arange(3)[None] < (cnt[:, None] - 2)
    area = np.where(live, np.linalg.norm(np.cross(tris[:, :, 1] - tris[:, :, 0], tris[:, :, 2] - tris[:, :, 0]),
                                         axis=-1), 0.0)
    total = area.sum(axis=1)
    ok = total > 0
    cum = np.cumsum(area, axis=1) / np.where(ok, total, 1.0)[:, None]
    u0 = np.minimum(u[..., 0], 1 - 1e-12)
    k = np.minimum((u0[..., None] >= cum[:, None, :]).sum(axis=2), 2)              # (N,S)
    lo = np.where(k > 0, np.take_along_axis(cum, np.maximum(k - 1, 0), axis=1), 0.0)
    hi = np.take_along_axis(cum, k, axis=1)
    r1 = np.clip((u0 - lo) / np.maximum(hi - lo, 1e-300), 0.0, 1.0)
    s = np.sqrt(r1)
    t = np.take_along_axis(tris, k[..., None, None].repeat(3, axis=2).repeat(3, axis=3), axis=1)   # (N,S,3,3)
    p = t[..., 0, :] + (s * (1 - u[..., 1]))[..., None] * (t[..., 1, :] - t[..., 0, :]) \
        + (s * u[..., 1])[..., None] * (t[..., 2, :] - t[..., 0, :])
    return np.where(ok[:, None, None], p, whole)


# ------------------------------------------------------------------ warps for soft lights
#: The R2 low-discrepancy sequence's step (1/plastic number, 1/plastic number^2).
_PLASTIC = 1.32471795724474602596
_R2 = np.array([1 / _PLASTIC, 1 / _PLASTIC ** 2])


def r2_pattern(n):
    """(n,2) points of the R2 sequence in [0,1)^2."""
    return (0.5 + np.arange(1, n + 1)[:, None] * _R2[None]) % 1.0


def shifted_pattern(n_points, n, rng):
    """(n_points, n, 2) uniforms: the R2 pattern shifted at random per point (Cranley-Patterson)."""
    return (r2_pattern(n)[None] + rng.random((n_points, 1, 2))) % 1.0


def concentric_disc(u):
    """Shirley & Chiu's area-preserving map of uniforms u (...,2) to the unit disc: (radius,
    angle). Unlike a polar map it keeps strata compact, so a straight edge across the disc (a
    shadow boundary) cuts as few strata as possible."""
    a, b = 2 * u[..., 0] - 1, 2 * u[..., 1] - 1
    first = np.abs(a) > np.abs(b)
    safe_a = np.where(a == 0, 1.0, a)
    safe_b = np.where(b == 0, 1.0, b)
    r = np.where(first, a, b)
    phi = np.where(first, (np.pi / 4) * (b / safe_a), np.pi / 2 - (np.pi / 4) * (a / safe_b))
    phi = np.where((a == 0) & (b == 0), 0.0, phi)
    return np.abs(r), np.where(r < 0, phi + np.pi, phi)


def cone_directions(axis, cos_max, u):
    """Directions (N,S,3) uniform in solid angle inside cones about unit `axis` (N,3) with
    cos(half angle) cos_max (N,); u (N,S,2) uniforms, mapped through the concentric disc (the
    disc's area maps to solid angle: 1 - cos = rho^2 (1 - cos_max)).
    Returns (directions, solid angle (N,))."""
    rho, phi = concentric_disc(u)
    c = 1.0 - rho * rho * (1.0 - cos_max[:, None])
    s = np.sqrt(np.maximum(0.0, 1.0 - c * c))
    t, b = tangent_frames(axis)
    d = (s * np.cos(phi))[..., None] * t[:, None] + (s * np.sin(phi))[..., None] * b[:, None] + c[..., None] * axis[:, None]
    return d, 2 * np.pi * (1.0 - cos_max)
