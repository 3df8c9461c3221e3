"""Lightmap texels: a mesh's UV layout rasterised into gather points (their values: texel_values.py).

Conventions (as Blender's image.pixels store them): an image is (H,W,C), row 0 is the BOTTOM of
the image (v = 0). Texel (i, j) covers u in [i/W, (i+1)/W], v in [j/H, (j+1)/H]; its centre is at
((i+0.5)/W, (j+0.5)/H); its flat index is j*W + i. UVs outside [0,1] are cut off (no wrapping).

rasterize(uv, corner_pos, corner_normal, corner_poly, triangles, W, H) -> Texels: every texel that
a UV triangle overlaps by a positive area (conservative rasterisation; the overlap area is exact,
by Green's theorem), with samples x samples sub-samples per texel at the centres of a regular grid.
A sub-sample outside every triangle is moved to the nearest point of the triangles overlapping its
texel, so border texels are evaluated on the mesh, at the island's edge (what keeps seams between
islands continuous). Work is batched over (triangle, texel) pairs of the triangles' texel bounding
boxes: memory and time grow with the texel count, not texels x triangles.
"""
from dataclasses import dataclass, fields

import numpy as np

from ..errors import InvalidScene
from .corners import PULL_EPS

#: (triangle, texel) pairs handled per NumPy batch while rasterising.
PAIR_BATCH = 1 << 18
#: Sub-samples placed on the mesh per batch while rasterising.
SAMPLE_BATCH = 1 << 16
#: A sub-sample is inside a triangle when its signed UV distance to every edge is >= -INSIDE_TOL
#: texels; two triangles overlap at a sub-sample when it lies more than INSIDE_TOL inside both.
INSIDE_TOL = 1e-9
#: Overlaps of a triangle and a texel below this fraction of the texel are rounding, not coverage.
AREA_TOL = 1e-12
@dataclass
class Texels:
    """Covered texels of one image and their sub-samples (N texels, S = samples^2 sub-samples each,
    sub-sample s = a*samples + b at texel offset ((a+0.5)/samples, (b+0.5)/samples)).

    texel (N,) int64 flat index j*W + i, ascending; coverage (N,) fraction of the texel's area
    covered by triangles (summed over triangles, at most 1); points (N,S,3) float64 m and normals
    (N,S,3) float32 unit shading normals of the sub-samples on the mesh; poly (N,S) int32 polygon;
    inside (N,S) bool: the sub-sample lay inside a triangle before clamping; overlap (N,) bool: the
    texel is covered by two triangles at different 3-D locations (or facing opposite ways), i.e. by
    overlapping UV islands; the sub-sample then takes the lowest-numbered triangle. inset: metres
    sub-samples were kept off their triangle's edges. mesh: the rasterised mesh (rasterize's inputs),
    from which texel_radiosity places finer points in texels that contacts or objects cut.
    attributes (N,S,k) float64 or None: rasterize's per-corner attributes (e.g. a texture's UVs)
    interpolated to the sub-samples as the points are; footprint (N,S,k): half the range each
    attribute spans over its sub-sample's share of the texel (a square of 1/samples texels, through
    the triangle's linear map: the box a texture is averaged over there)."""
    width: int
    height: int
    samples: int
    texel: np.ndarray
    coverage: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    poly: np.ndarray
    inside: np.ndarray
    overlap: np.ndarray
    inset: float = 0.0
    mesh: object = None
    attributes: np.ndarray = None
    footprint: np.ndarray = None

    def __len__(self):
        return len(self.texel)

    @property
    def overlaps(self):
        """Number of texels covered by overlapping UV islands (warn the user when > 0)."""
        return int(self.overlap.sum())

    @property
    def ij(self):
        """(i, j) column and row of each covered texel."""
        return self.texel % self.width, self.texel // self.width

    def select(self, rows):
        """The Texels of rows (a slice or index array) of this one."""
        per_texel = {"texel", "coverage", "points", "normals", "poly", "inside", "overlap", "attributes", "footprint"}
        return Texels(**{f.name: getattr(self, f.name)[rows]
                         if f.name in per_texel and getattr(self, f.name) is not None else getattr(self, f.name)
                         for f in fields(self)})


# ---------------------------------------------------------------------------------- rasterising
def rasterize(uv, corner_pos, corner_normal, corner_poly, triangles, width, height, samples=2, inset=0.0,
              attributes=None):
    """Texels of an image width x height covered by the UV triangles of a mesh.

    Per face corner (L,): uv (L,2), corner_pos (L,3) world metres, corner_normal (L,3) shading
    normals (interpolated linearly across each triangle and renormalised), corner_poly (L,) polygon
    index; triangles (T,3) corner indices (Blender's loop triangles). samples: sub-samples per texel
    along each axis. inset (m): sub-samples closer than this to an edge of their triangle are moved
    towards its centre (at most half way); texel_radiosity needs corners.PULL_EPS ray epsilons
    (texel_inset(scene)) so points on creases and contact lines leave the other surface.
    attributes: (L,k) per-corner values (e.g. a texture's UVs) interpolated linearly to every
    sub-sample (Texels.attributes), or None."""
    uv, pos, nrm, cpoly, tris, W, H, n = _raster_inputs(uv, corner_pos, corner_normal, corner_poly, triangles,
                                                         width, height, samples)
    grid = (np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(n * n, 2) + 0.5) / n
    mesh = _Mesh(uv, pos, nrm, cpoly, tris, W, H)
    if attributes is not None:
        attributes = np.asarray(attributes, dtype=np.float64).reshape(len(uv), -1)
        if not np.isfinite(attributes).all():
            raise InvalidScene("rasterize: attributes must be finite")
        mesh.tri_attr = attributes[tris]
    return _place(mesh, n, grid, inset)


class _Mesh:
    """rasterize()'s checked inputs and what every pass over them needs: the triangles' UV edges in
    texel units, corner positions and normals (T,3,3), geometric normals (T,3)."""

    def __init__(self, uv, pos, nrm, cpoly, tris, W, H):
        self.width, self.height = W, H
        self.cpoly, self.tris = cpoly, tris
        self.edges = _UVEdges(uv[tris] * (W, H))                          # (T,3,2) texel units
        self.tri_pos, self.tri_nrm = pos[tris], nrm[tris]
        tp = self.tri_pos
        self.geo = _unit(np.cross(tp[:, 1] - tp[:, 0], tp[:, 2] - tp[:, 0]))
        self.extent = float(np.ptp(pos, axis=0).max()) if len(pos) else 0.0
        self.tri_attr = None                                               # (T,3,k) or None


def _place(mesh, n, off, inset):
    """Texels of `mesh` with sub-samples at the offsets off (S,2) (in texels, from each texel's
    corner; n: Texels.samples): every covered texel."""
    # 1. (triangle, texel) pairs of positive overlap, and the overlap's area (exact)
    pairs = _overlaps(mesh.edges, mesh.width, mesh.height)
    return _sample(mesh, n, off, inset, *pairs, overlaps=True)


def place_only(mesh, off, inset, only, batch):
    """The Texels of the texels `only` (sorted flat indices) of `mesh`, `batch` texels at a time
    (a generator), with sub-samples at the offsets off (S,2); overlapping islands are not looked
    for. The texels' pairs with triangles are found in one pass."""
    pt, pa, pf, texel, row = _overlaps(mesh.edges, mesh.width, mesh.height, only)
    order = np.argsort(row, kind="stable")
    pt, pa, pf, row = pt[order], pa[order], pf[order], row[order]
    for a in range(0, len(texel), batch):
        lo, hi = np.searchsorted(row, [a, a + batch])
        yield _sample(mesh, 0, off, inset, pt[lo:hi], pa[lo:hi], pf[lo:hi], texel[a:a + batch], row[lo:hi] - a)


def _sample(mesh, n, off, inset, pt, pa, pf, texel, row, overlaps=False):
    """Texels of the covered texels `texel` (N,) from their pairs with triangles (_overlaps), with
    sub-samples at the offsets off (S,2); overlaps: look for overlapping islands."""
    W, edges, N = mesh.width, mesh.edges, len(texel)
    coverage = np.minimum(np.bincount(row, weights=pa, minlength=N), 1.0)
    # 2. each sub-sample's triangle: the lowest-numbered one containing it, else the nearest one
    win, inside, multi = _sample_triangles(edges, pt, pf, texel, row, off, W)
    # 3. points and normals of the sub-samples on their triangles (clamped ones: the nearest point)
    points, normals, attrs = _sample_points(edges.P, mesh.tri_pos, mesh.tri_nrm, mesh.geo, win, inside, texel,
                                            off, W, inset, mesh.tri_attr)
    footprint = None if attrs is None else _footprint(edges.P, mesh.tri_attr, win, len(off))
    poly = mesh.cpoly[mesh.tris[win, 0]].astype(np.int32)
    # 4. overlapping islands: sub-samples strictly inside two triangles at different 3-D points
    overlap = np.zeros(N, dtype=bool)
    if overlaps and multi.any():
        overlap = _overlapping(edges, mesh.tri_pos, mesh.geo, mesh.extent, pt, row, texel, win, multi, off, W)
    return Texels(W, mesh.height, n, texel, coverage, points, normals, poly, inside, overlap, float(inset), mesh,
                  attrs, footprint)


def _raster_inputs(uv, corner_pos, corner_normal, corner_poly, triangles, width, height, samples):
    """rasterize()'s inputs as float64 / int64 arrays, checked (InvalidScene on a bad one)."""
    uv = np.asarray(uv, dtype=np.float64)
    pos = np.asarray(corner_pos, dtype=np.float64)
    nrm = np.asarray(corner_normal, dtype=np.float64)
    cpoly = np.asarray(corner_poly, dtype=np.int64)
    tris = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    W, H, n = int(width), int(height), int(samples)
    L = len(uv)
    if W < 1 or H < 1 or n < 1:
        raise InvalidScene(f"image size and samples must be positive, got {W} x {H}, samples {n}")
    if uv.shape != (L, 2) or pos.shape != (L, 3) or nrm.shape != (L, 3) or cpoly.shape != (L,):
        raise InvalidScene("rasterize needs uv (L,2), corner_pos (L,3), corner_normal (L,3), corner_poly (L,)")
    if not (np.isfinite(uv).all() and np.isfinite(pos).all() and np.isfinite(nrm).all()):
        raise InvalidScene("rasterize: uv, positions and normals must be finite")
    if len(tris) and (tris.min() < 0 or tris.max() >= L):
        raise InvalidScene(f"rasterize: triangle corner indices must lie in 0..{L - 1}")
    return uv, pos, nrm, cpoly, tris, W, H, n


class _UVEdges:
    """The edges of UV triangles P (T,3,2) in texel units: orientation, and the signed distance of a
    point x to edge k (corner k -> k+1), >= 0 on the triangle's side: En[t,k] . x - Ec[t,k]."""

    def __init__(self, P):
        self.P = P
        edge = np.roll(P, -1, axis=1) - P
        self.orient = np.sign(_cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]))
        En = self.orient[:, None, None] * np.stack([-edge[..., 1], edge[..., 0]], -1)
        En /= np.maximum(np.linalg.norm(edge, axis=2), 1e-300)[..., None]
        self.En, self.Ec = En, (En * P).sum(axis=2)

    def dist(self, t, origin, x):
        """(m,3,k) distances of triangles t (m,) to the points origin (m,2) + offsets x (k,2)."""
        base = np.einsum("mec,mc->me", self.En[t], origin) - self.Ec[t]
        return base[..., None] + np.einsum("mec,kc->mek", self.En[t], x)


def _overlaps(edges, W, H, only=None):
    """(triangle, texel) pairs of positive overlap: triangles (n,) int32, overlap areas (n,), whole
    (n,) bool (the texel lies inside the triangle); the covered texels (N,) (row-major indices) and
    each pair's row (n,) int32 in them. only: sorted flat texel indices, the only texels wanted."""
    P, orient = edges.P, edges.orient
    lo = np.maximum(np.floor(P.min(axis=1)).astype(np.int64), 0)
    hi = np.minimum(np.ceil(P.max(axis=1)).astype(np.int64) - 1, [W - 1, H - 1])
    if only is not None and len(only):                 # the triangles' boxes cut to the wanted texels' box
        lo = np.maximum(lo, [int((only % W).min()), int(only[0] // W)])
        hi = np.minimum(hi, [int((only % W).max()), int(only[-1] // W)])
    live = np.flatnonzero((orient != 0) & (hi >= lo).all(axis=1))
    if only is not None and not len(only):
        live = live[:0]
    square = np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)])
    kept = []
    for t, ij in _pairs(live, lo, hi):
        if only is not None:
            px = ij[:, 1] * W + ij[:, 0]
            wanted = only[np.minimum(np.searchsorted(only, px), len(only) - 1)] == px
            t, ij = t[wanted], ij[wanted]
        o = ij.astype(np.float64)
        D = edges.dist(t, o, square)
        full = (D >= 0).all(axis=(1, 2))
        part = np.flatnonzero(~full & ~(D <= 0).all(axis=2).any(axis=1))
        area = full.astype(np.float64)
        area[part] = orient[t[part]] * _square_overlap(P[t[part]] - o[part, None])
        ok = area > AREA_TOL
        kept.append((t[ok].astype(np.int32), ij[ok, 1] * W + ij[ok, 0], area[ok], full[ok]))
    pt, px, pa, pf = (np.concatenate(a) for a in zip(*kept)) if kept else (
        np.zeros(0, np.int32), np.zeros(0, np.int64), np.zeros(0), np.zeros(0, bool))
    texel, row = np.unique(px, return_inverse=True)
    return pt, pa, pf, texel, row.ravel().astype(np.int32)


def _sample_triangles(edges, pt, pf, texel, row, off, W):
    """Each sub-sample's triangle (N,S): the lowest-numbered one containing it, else the nearest
    one; whether it lies inside that one (N,S); whether two or more contain it strictly (N,S)."""
    N, S, P = len(texel), len(off), edges.P
    best = np.full(N * S, np.iinfo(np.int64).max, dtype=np.int64)   # (distance as float32 bits, triangle)
    n_in = np.zeros(N * S, dtype=np.int32)                            # triangles strictly containing it
    for sl in slices(len(pt), PAIR_BATCH // S):
        t, r, full = pt[sl].astype(np.int64), row[sl].astype(np.int64), pf[sl]
        d = np.zeros((len(t), S), dtype=np.float32)
        strict = np.repeat(full[:, None], S, axis=1)
        part = np.flatnonzero(~full)
        if part.size:
            o = _origin(texel[r[part]], W)
            D = edges.dist(t[part], o, off)                                # (p,3,S)
            strict[part] = (D > INSIDE_TOL).all(axis=1)
            k, s = np.nonzero((D < -INSIDE_TOL).any(axis=1))
            d[part[k], s] = np.sqrt(_closest(P[t[part[k]]] - o[k, None], off[s])[1])
        key = (r[:, None] * S + np.arange(S)).ravel()
        np.minimum.at(best, key, ((d.view(np.int32).astype(np.int64) << 32) | t[:, None]).ravel())
        np.add.at(n_in, key[strict.ravel()], 1)
    win = (best & 0xFFFFFFFF).astype(np.int32).reshape(N, S)
    inside = ((best >> 32) == 0).reshape(N, S)
    return win, inside, (n_in > 1).reshape(N, S)


def _sample_points(P, tri_pos, tri_nrm, geo, win, inside, texel, off, W, inset, tri_attr=None):
    """Points (N,S,3) and unit normals (N,S,3) float32 of the sub-samples on their triangles `win`:
    the nearest point of the triangle for those outside it, pulled `inset` metres off its edges; and
    the attributes tri_attr (T,3,k) interpolated there (N,S,k), or None."""
    N, S = win.shape
    if inset > 0:         # barycentric distance to the edge facing each corner, per metre
        twice = np.linalg.norm(np.cross(tri_pos[:, 1] - tri_pos[:, 0], tri_pos[:, 2] - tri_pos[:, 0]), axis=1)
        reach = np.linalg.norm(np.roll(tri_pos, -2, axis=1) - np.roll(tri_pos, -1, axis=1), axis=2)
        reach /= np.maximum(twice, 1e-300)[:, None]
    points, normals = np.zeros((N, S, 3)), np.zeros((N, S, 3), dtype=np.float32)
    attrs = None if tri_attr is None else np.zeros((N, S, tri_attr.shape[2]))
    for sl in slices(N, SAMPLE_BATCH // S):
        w, out = win[sl].ravel(), np.flatnonzero(~inside[sl].ravel())
        q = (_origin(texel[sl], W)[:, None] + off).reshape(-1, 2)
        Q = P[w]
        q[out] = _closest(Q[out] - q[out, None], np.zeros((len(out), 2)))[0] + q[out]
        lam = _barycentric(Q, q)
        if inset > 0:
            lam = _pull(lam, inset * reach[w])
        points[sl] = np.einsum("mk,mkc->mc", lam, tri_pos[w]).reshape(-1, S, 3)
        if attrs is not None:
            attrs[sl] = np.einsum("mk,mkc->mc", lam, tri_attr[w]).reshape(len(attrs[sl]), S, -1)
        nv = np.einsum("mk,mkc->mc", lam, tri_nrm[w])
        length = np.linalg.norm(nv, axis=1, keepdims=True)
        normals[sl] = np.where(length > 1e-12, nv / np.maximum(length, 1e-300), geo[w]).reshape(-1, S, 3)
    return points, normals, attrs


def _footprint(P, tri_attr, win, S):
    """(N,S,k) half-ranges of the attributes tri_attr (T,3,k) over a square of 1/sqrt(S) texels
    around each sub-sample, through its triangle win (N,S) (P: (T,3,2) UVs in texel units)."""
    d = np.stack([P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]], axis=2)               # (T,2,2): columns dP1, dP2
    det = d[:, 0, 0] * d[:, 1, 1] - d[:, 0, 1] * d[:, 1, 0]
    ok = np.abs(det) > 1e-300
    inv = np.zeros_like(d)
    inv[ok] = np.linalg.inv(d[ok])
    dA = np.stack([tri_attr[:, 1] - tri_attr[:, 0], tri_attr[:, 2] - tri_attr[:, 0]], axis=2)   # (T,k,2)
    J = dA @ inv                                                                 # (T,k,2): d attr / d texel
    half = 0.5 / np.sqrt(S)
    return (half * np.abs(J).sum(axis=2))[win]


def _overlapping(edges, tri_pos, geo, extent, pt, row, texel, win, multi, off, W):
    """(N,) bool: texels with a sub-sample strictly inside two triangles at different 3-D points
    (UV islands that overlap)."""
    P = edges.P
    overlap = np.zeros(len(texel), dtype=bool)
    sel = np.flatnonzero(multi.any(axis=1)[row])
    t, r = pt[sel].astype(np.int64), row[sel].astype(np.int64)
    mine = (edges.dist(t, _origin(texel[r], W), off) > INSIDE_TOL).all(axis=1) & multi[r] & (t[:, None] != win[r])
    k, s = np.nonzero(mine)
    r, t, w = r[k], t[k], win[r[k], s]
    q = _origin(texel[r], W) + off[s]
    here, there = (np.einsum("mk,mkc->mc", _barycentric(P[x], q), tri_pos[x]) for x in (t, w))
    tol = 1e-6 * extent
    apart = (np.linalg.norm(here - there, axis=1) > tol) | (np.einsum("ij,ij->i", geo[t], geo[w]) < 0)
    overlap[r[apart]] = True
    return overlap


def texel_inset(scene):
    """The inset (m) texel_radiosity needs: corners.PULL_EPS ray epsilons of the scene."""
    return PULL_EPS * scene.ray_epsilon


def _pairs(live, lo, hi):
    """Batches (t, ij (m,2)) of every texel (i, j) in the bounding boxes of the triangles `live`."""
    bw = hi[live, 0] - lo[live, 0] + 1
    size = bw * (hi[live, 1] - lo[live, 1] + 1)
    end = np.cumsum(size)
    total = int(end[-1]) if len(end) else 0
    for p0 in range(0, total, PAIR_BATCH):
        p = np.arange(p0, min(p0 + PAIR_BATCH, total), dtype=np.int64)
        k = np.searchsorted(end, p, side="right")
        o = p - (end[k] - size[k])
        t = live[k]
        yield t, lo[t] + np.stack([o % bw[k], o // bw[k]], axis=1)


def slices(total, step):
    step = max(1, int(step))
    return [slice(s, min(s + step, total)) for s in range(0, total, step)]


def _origin(texel, W):
    return np.stack([texel % W, texel // W], axis=-1).astype(np.float64)


def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _closest(Q, q):
    """Nearest points (m,2) of the boundaries of triangles Q (m,3,2) to points q (m,2), and the
    squared distances (m,)."""
    best_c, best_d2 = None, None
    for k in range(3):
        a, b = Q[:, k], Q[:, (k + 1) % 3]
        ex, ey = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
        rx, ry = q[:, 0] - a[:, 0], q[:, 1] - a[:, 1]
        t = np.clip((rx * ex + ry * ey) / np.maximum(ex * ex + ey * ey, 1e-300), 0.0, 1.0)
        dx, dy = rx - t * ex, ry - t * ey
        d2 = dx * dx + dy * dy
        c = np.stack([a[:, 0] + t * ex, a[:, 1] + t * ey], axis=1)
        if best_c is None:
            best_c, best_d2 = c, d2
        else:
            closer = d2 < best_d2
            best_c[closer], best_d2 = c[closer], np.where(closer, d2, best_d2)
    return best_c, best_d2


def _barycentric(Q, q):
    """Barycentric coordinates (m,3) of points q (m,2) in triangles Q (m,3,2), clipped to >= 0."""
    d = _cross(Q[:, 1] - Q[:, 0], Q[:, 2] - Q[:, 0])
    l1 = np.maximum(_cross(q - Q[:, 0], Q[:, 2] - Q[:, 0]) / d, 0.0)
    l2 = np.maximum(_cross(Q[:, 1] - Q[:, 0], q - Q[:, 0]) / d, 0.0)
    l0 = np.maximum(1 - l1 - l2, 0.0)
    total = l0 + l1 + l2
    return np.stack([l0, l1, l2], axis=1) / total[:, None]


def _pull(lam, need):
    """Barycentrics (m,3) moved towards the centroid until each is at least `need` (m,3) (the
    barycentric distance of the inset from the edge facing that corner); at most half way."""
    low = need > lam
    if not low.any():
        return lam
    gap = 1.0 / 3.0 - lam
    t = np.where(low, np.where(gap > 1e-12, (need - lam) / np.maximum(gap, 1e-12), 0.5), 0.0)
    t = np.minimum(t.max(axis=1), 0.5)[:, None]
    return (1 - t) * lam + t / 3.0


def _square_overlap(Q):
    """Signed area (n,) of triangles Q (n,3,2) inside the unit square [0,1]^2 (positive for
    counter-clockwise triangles), exactly: by Green's theorem the area of T within the square is
    the boundary integral of clamp(x, 0, 1) dy over the parts of T's edges with 0 <= y <= 1, and
    the integrand is linear between the points where x or y cross 0 or 1."""
    a, b = Q, np.roll(Q, -1, axis=1)
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        def cut(v0, dv, level):
            return np.where(dv != 0, (level - v0) / dv, 0.0)
        ty0, ty1 = cut(a[..., 1], dy, 0.0), cut(a[..., 1], dy, 1.0)
        ta = np.clip(np.minimum(ty0, ty1), 0.0, 1.0)
        tb = np.clip(np.maximum(ty0, ty1), 0.0, 1.0)
        tx0, tx1 = cut(a[..., 0], dx, 0.0), cut(a[..., 0], dx, 1.0)
    ts = np.sort(np.stack([ta, tb, np.clip(tx0, ta, tb), np.clip(tx1, ta, tb)], axis=-1), axis=-1)
    ts = np.where((dy != 0)[..., None], ts, 0.0)
    x = np.clip(a[..., 0, None] + ts * dx[..., None], 0.0, 1.0)
    y = a[..., 1, None] + ts * dy[..., None]
    return (0.5 * (x[..., 1:] + x[..., :-1]) * np.diff(y, axis=-1)).sum(axis=(1, 2))
