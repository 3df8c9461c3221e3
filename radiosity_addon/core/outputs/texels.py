"""Lightmap texels: a mesh's UV layout rasterised into gather points, and the gathered values
turned into an image.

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

texel_radiosity(result, texels, poly_face) -> (image (H,W,3) float32 of B in W/m^2, filled (H,W)):
the gather (Result.radiosity_at) at every sub-sample, reduced per texel by resolve(): the mean of
the texel's valid sub-samples, inside ones before clamped ones, open ones before those touching
another face (a contact), so a texel cut by a wall or a contact shows its visible part; texels
whose sub-samples all lie inside objects are left unfilled. Blender radiance is B / pi (the
caller divides). dilate(image, filled, margin) then fills missing texels and the margins.
"""
import warnings
from dataclasses import dataclass, fields

import numpy as np

from ..errors import InvalidScene, RadiosityWarning
from ..progress import Progress
from .corners import PULL_EPS

#: (triangle, texel) pairs handled per NumPy batch while rasterising.
PAIR_BATCH = 1 << 18
#: Sub-samples placed on the mesh per batch while rasterising.
SAMPLE_BATCH = 1 << 16
#: Sub-samples gathered per call of Result.radiosity_at (bounds the gather's temporaries).
GATHER_BATCH = 1 << 16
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
    sub-samples were kept off their triangle's edges."""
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
        per_texel = {"texel", "coverage", "points", "normals", "poly", "inside", "overlap"}
        return Texels(**{f.name: getattr(self, f.name)[rows] if f.name in per_texel else getattr(self, f.name)
                         for f in fields(self)})


# ---------------------------------------------------------------------------------- rasterising
def rasterize(uv, corner_pos, corner_normal, corner_poly, triangles, width, height, samples=2, inset=0.0):
    """Texels of an image width x height covered by the UV triangles of a mesh.

    Per face corner (L,): uv (L,2), corner_pos (L,3) world metres, corner_normal (L,3) shading
    normals (interpolated linearly across each triangle and renormalised), corner_poly (L,) polygon
    index; triangles (T,3) corner indices (Blender's loop triangles). samples: sub-samples per texel
    along each axis. inset (m): sub-samples closer than this to an edge of their triangle are moved
    towards its centre (at most half way); texel_radiosity needs corners.PULL_EPS ray epsilons
    (texel_inset(scene)) so points on creases and contact lines leave the other surface."""
    uv, pos, nrm, cpoly, tris, W, H, n = _raster_inputs(uv, corner_pos, corner_normal, corner_poly, triangles,
                                                         width, height, samples)
    S = n * n
    edges = _UVEdges(uv[tris] * (W, H))                                 # (T,3,2) texel units
    # 1. (triangle, texel) pairs of positive overlap, and the overlap's area (exact)
    pt, pa, pf, texel, row = _overlaps(edges, W, H)
    N = len(texel)
    coverage = np.minimum(np.bincount(row, weights=pa, minlength=N), 1.0)
    # 2. each sub-sample's triangle: the lowest-numbered one containing it, else the nearest one
    off = (np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(S, 2) + 0.5) / n
    win, inside, multi = _sample_triangles(edges, pt, pf, texel, row, off, W)
    # 3. points and normals of the sub-samples on their triangles (clamped ones: the nearest point)
    tri_pos = pos[tris]
    geo = _unit(np.cross(tri_pos[:, 1] - tri_pos[:, 0], tri_pos[:, 2] - tri_pos[:, 0]))
    points, normals = _sample_points(edges.P, tri_pos, nrm[tris], geo, win, inside, texel, off, W, inset)
    poly = cpoly[tris[win, 0]].astype(np.int32)
    # 4. overlapping islands: sub-samples strictly inside two triangles at different 3-D points
    overlap = np.zeros(N, dtype=bool)
    if multi.any():
        overlap = _overlapping(edges, tri_pos, geo, pos, pt, row, texel, win, multi, off, W)
    return Texels(W, H, n, texel, coverage, points, normals, poly, inside, overlap, float(inset))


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


def _overlaps(edges, W, H):
    """(triangle, texel) pairs of positive overlap: triangles (n,) int32, overlap areas (n,), whole
    (n,) bool (the texel lies inside the triangle); the covered texels (N,) (row-major indices) and
    each pair's row (n,) int32 in them."""
    P, orient = edges.P, edges.orient
    lo = np.maximum(np.floor(P.min(axis=1)).astype(np.int64), 0)
    hi = np.minimum(np.ceil(P.max(axis=1)).astype(np.int64) - 1, [W - 1, H - 1])
    live = np.flatnonzero((orient != 0) & (hi >= lo).all(axis=1))
    square = np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)])
    kept = []
    for t, ij in _pairs(live, lo, hi):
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
    for sl in _slices(len(pt), PAIR_BATCH // S):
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


def _sample_points(P, tri_pos, tri_nrm, geo, win, inside, texel, off, W, inset):
    """Points (N,S,3) and unit normals (N,S,3) float32 of the sub-samples on their triangles `win`:
    the nearest point of the triangle for those outside it, pulled `inset` metres off its edges."""
    N, S = win.shape
    if inset > 0:         # barycentric distance to the edge facing each corner, per metre
        twice = np.linalg.norm(np.cross(tri_pos[:, 1] - tri_pos[:, 0], tri_pos[:, 2] - tri_pos[:, 0]), axis=1)
        reach = np.linalg.norm(np.roll(tri_pos, -2, axis=1) - np.roll(tri_pos, -1, axis=1), axis=2)
        reach /= np.maximum(twice, 1e-300)[:, None]
    points, normals = np.zeros((N, S, 3)), np.zeros((N, S, 3), dtype=np.float32)
    for sl in _slices(N, SAMPLE_BATCH // S):
        w, out = win[sl].ravel(), np.flatnonzero(~inside[sl].ravel())
        q = (_origin(texel[sl], W)[:, None] + off).reshape(-1, 2)
        Q = P[w]
        q[out] = _closest(Q[out] - q[out, None], np.zeros((len(out), 2)))[0] + q[out]
        lam = _barycentric(Q, q)
        if inset > 0:
            lam = _pull(lam, inset * reach[w])
        points[sl] = np.einsum("mk,mkc->mc", lam, tri_pos[w]).reshape(-1, S, 3)
        nv = np.einsum("mk,mkc->mc", lam, tri_nrm[w])
        length = np.linalg.norm(nv, axis=1, keepdims=True)
        normals[sl] = np.where(length > 1e-12, nv / np.maximum(length, 1e-300), geo[w]).reshape(-1, S, 3)
    return points, normals


def _overlapping(edges, tri_pos, geo, pos, pt, row, texel, win, multi, off, W):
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
    tol = 1e-6 * np.ptp(pos, axis=0).max()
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


def _slices(total, step):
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


# ---------------------------------------------------------------------------------- values
def resolve(values, valid, texels, contact=None):
    """(value (N,C), missing (N,) bool) per texel from per-sub-sample values (N,S,C).

    The value is the mean over the texel's best sub-samples, in this order of preference: valid
    and open inside ones, valid and open clamped ones, then (contact (N,S) bool: the sub-sample
    touches another face face to face, and reads that pocket's value) valid contact inside ones,
    valid contact clamped ones. So a texel cut by a wall or a contact takes the visible part's
    value, and one wholly under a contact the contact's. A texel without a valid sub-sample (all
    inside objects) is missing (value 0): leave it to dilate()."""
    values = np.asarray(values, dtype=np.float64)
    valid = np.asarray(valid, dtype=bool)
    touch = np.zeros(valid.shape, bool) if contact is None else np.asarray(contact, dtype=bool)
    rank = np.where(valid, 2 * touch + ~texels.inside, 4)
    top = rank.min(axis=1)
    use = (rank == top[:, None]) & (top < 4)[:, None]
    count = use.sum(axis=1)
    out = np.einsum("ns,nsc->nc", use.astype(np.float64), np.where(use[..., None], values, 0.0))
    return out / np.maximum(count, 1)[:, None], count == 0


def dilate(image, filled, margin, background=0.0):
    """(image, filled) with unfilled texels of image (H,W,C) filled, ring by ring for `margin`
    rings, by the mean of their filled 8-neighbours (filled (H,W) bool). Filled texels never
    change; texels out of reach stay `background`; no NaNs from unfilled input. Returns copies."""
    img = np.array(image, copy=True)
    done = np.array(filled, dtype=bool, copy=True)
    img[~done] = background
    for _ in range(int(margin)):
        if done.all():
            break
        w = done.astype(img.dtype)
        s = _box3(img * w[..., None])
        c = _box3(w[..., None])[..., 0]
        new = ~done & (c > 0)
        if not new.any():
            break
        img[new] = s[new] / c[new][:, None]
        done |= new
    return img, done


def _box3(a):
    """Sum over each texel's 3 x 3 neighbourhood (zero outside the image) of a (H,W,C)."""
    p = np.pad(a, ((1, 1), (1, 1), (0, 0)))
    r = p[:, :-2] + p[:, 1:-1] + p[:, 2:]
    return r[:-2] + r[1:-1] + r[2:]


def texel_radiosity(result, texels, poly_face, progress=None, poly_reflectance=None, poly_emission=None):
    """(image (H,W,3) float32 W/m^2, filled (H,W) bool): B leaving each covered texel on the side
    its normals point to (Blender radiance: divide by pi), from Result.radiosity_at at every
    sub-sample, reduced by resolve(). filled is False outside the islands and for missing texels
    (every sub-sample inside an object): dilate() fills those. poly_face (n_polys,) maps mesh
    polygons to core faces (-1: none; such polygons' sub-samples are gathered with
    Result.irradiance_at as free points and use poly_reflectance / poly_emission (n_polys,3), as
    core/outputs/corners.py does). Texels should be rasterised with inset=texel_inset(result.scene).
    The gather runs GATHER_BATCH sub-samples at a time. progress(fraction, message) returning
    False cancels (Cancelled)."""
    scene = result.scene
    W, H, N, S = texels.width, texels.height, len(texels), texels.samples ** 2
    if texels.inset < 0.5 * texel_inset(scene):
        warnings.warn("texels rasterised with inset below texel_inset(scene): points on creases and contact "
                      "lines may start rays inside other surfaces", RadiosityWarning, stacklevel=2)
    poly_face = np.asarray(poly_face, dtype=np.int64)
    if (poly_face >= scene.n_faces).any():
        raise InvalidScene("texel_radiosity: poly_face refers to a face the scene does not have")
    if (poly_face < 0).any() and (poly_reflectance is None or poly_emission is None):
        raise InvalidScene("texel_radiosity: polygons without a core face need poly_reflectance and poly_emission")
    if poly_reflectance is not None:
        poly_reflectance, poly_emission = (np.asarray(a, dtype=np.float64) for a in (poly_reflectance, poly_emission))
    prog = Progress(progress)
    image = np.zeros((H * W, 3), dtype=np.float32)
    filled = np.zeros(H * W, dtype=bool)
    contacts = result.gatherer().contacts
    chunks = _slices(N, GATHER_BATCH // S)
    for c, rows in enumerate(chunks):
        sub = texels.select(rows)
        x, nrm = sub.points.reshape(-1, 3), sub.normals.reshape(-1, 3)
        p = sub.poly.ravel()
        f = poly_face[p]
        B, valid, touch = np.zeros((len(x), 3)), np.ones(len(x), bool), np.zeros(len(x), bool)
        sp = prog.sub(c / len(chunks), (c + 1) / len(chunks))
        k = np.flatnonzero(f >= 0)
        if k.size:
            B[k], valid[k] = result.radiosity_at(x[k], nrm[k], f[k], return_valid=True, progress=sp)
            side = (np.einsum("ij,ij->i", nrm[k], scene.face_normal[f[k]]) < 0).astype(np.int64)
            touch[k] = contacts.partner(x[k], f[k], side)[0] >= 0
        k = np.flatnonzero(f < 0)
        if k.size:
            h, valid[k] = result.irradiance_at(x[k], nrm[k], None, return_valid=True, progress=sp)
            B[k] = poly_emission[p[k]] + poly_reflectance[p[k]] * h
        value, missing = resolve(B.reshape(-1, S, 3), valid.reshape(-1, S), sub, touch.reshape(-1, S))
        image[sub.texel[~missing]] = value[~missing]
        filled[sub.texel[~missing]] = True
    prog(1.0, "texels gathered")
    return image.reshape(H, W, 3), filled.reshape(H, W)
