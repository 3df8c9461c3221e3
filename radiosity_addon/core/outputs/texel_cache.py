"""Adaptive texel gather: the irradiance gathered on a coarse lattice of a lightmap's sub-samples,
and more finely only where the light asks for it; in between, bilinear interpolation.

A lightmap's sub-samples form a regular lattice in UV space (Texels: texel (i, j), sub-sample
(a, b) sits at lattice point (i * samples + a, j * samples + b)). adaptive_irradiance() refines
cells of the lattice as a quadtree, predicting and verifying (in the spirit of Ward, Rubinstein
and Clear's irradiance cache, and of adaptive image subdivision): a cell of side p (COARSE at
first) is gathered at its corners, the midpoints of its sides and its centre; the points inside
its four halves are interpolated bilinearly from the halves' corners when
- all nine points are gathered and valid, and every lattice point of the cell is interpolable
  (`eligible`: not in a contact or inside an object, inside its island, no overlapping islands);
- the cell's own corners predict its five midpoints: no channel is off by more than TOLERANCE of
  the luminance there (or of FLOOR x the lattice's mean, in the dark), or by more than the
  gather's own noise there (NOISE x its estimated standard error, of the midpoint and of the
  corners' mean: a miss within the noise says nothing of the light's shape, and interpolating
  noisy corners averages their noise). The light is then close to bilinear across the cell, and
  the halves' interpolation errs about four times less; a shadow edge, a penumbra or a highlight
  that bends the light is refined, down to every sub-sample;
- the points lie where the bilinear map of the cell's corners puts them (GEOMETRY_TOL of its
  side: no UV seam, fold or crease crosses it) with normals within NORMAL_COS of it;
- the halves are small against what the nine points see: a half's side at most SCALE_FRACTION
  of their smallest harmonic mean distance (Ward's R: contacts, crevices, nearby objects refine).
Otherwise each half is a cell of the next level. Every value stays deterministic (the gather's
streams are keyed by the points). A feature that no gathered point falls in is not seen: the
coarse lattice's spacing (COARSE / 2 sub-samples) bounds the light's smallest unseen detail.
"""
import numpy as np

from ..progress import Progress
from ..util.colour import LUMINANCE
from .texels import slices

#: the first cells' side in sub-samples (a power of 2): light is gathered at least every COARSE / 2
COARSE = 16
#: the midpoints may differ from the corners' prediction by this share of their luminance
TOLERANCE = 0.01
#: ... or by this many of the gather's estimated standard errors (which overstate the true ones
#: about 3 times: Gather's TARGET_ERROR)
NOISE = 1.0
#: ... or by TOLERANCE x FLOOR x the mean luminance of the first gathered points, where larger
FLOOR = 0.05
#: a half cell's longest side may be this share of its points' smallest harmonic mean distance
SCALE_FRACTION = 0.5
#: points inside a cell lie within this share of its longest side of where the corners put them
GEOMETRY_TOL = 0.1
#: ... and their normals within this cosine of the corners' interpolated normal
NORMAL_COS = 0.98
#: cells x lattice points per cell tested at a time (bounds the temporaries)
CELL_BATCH = 1 << 18
#: the nine points of a cell, in units of half its side: corners (0-3), midpoints (4-8)
NINE = np.array([(0, 0), (2, 0), (0, 2), (2, 2), (1, 0), (0, 1), (1, 1), (2, 1), (1, 2)])


def lattice_coordinates(texels):
    """(gx, gy) (N*S,) int64: the lattice point of every sub-sample (rows texel-major, as
    texels.points.reshape(-1, 3))."""
    n = texels.samples
    i, j = texels.ij
    s = np.arange(n * n)
    gx = (i[:, None] * n + s[None] // n).ravel()
    gy = (j[:, None] * n + s[None] % n).ravel()
    return gx, gy


class _Lattice:
    """Lookup of the sub-sample at a lattice point (-1: none) by a sorted key gy * width + gx."""

    def __init__(self, gx, gy, width, height):
        self.width, self.height = int(width), int(height)
        key = gy * self.width + gx
        self.order = np.argsort(key, kind="stable")
        self.keys = key[self.order]

    def at(self, x, y):
        x, y = np.asarray(x, dtype=np.int64), np.asarray(y, dtype=np.int64)
        inside = (x >= 0) & (y >= 0) & (x < self.width) & (y < self.height)
        key = np.where(inside, y * self.width + x, -1)
        pos = np.minimum(np.searchsorted(self.keys, key), max(len(self.keys) - 1, 0))
        found = inside & (self.keys[pos] == key) if len(self.keys) else np.zeros(key.shape, dtype=bool)
        return np.where(found, self.order[pos], -1)


def adaptive_irradiance(gather, texels, eligible, progress=None, coarse=COARSE, tolerance=TOLERANCE):
    """(H (N*S,3) W/m^2 at every sub-sample, gathered (N*S,) bool) of `texels`.

    gather(rows, progress) -> (H (k,3), valid (k,) bool, scale (k,) m, error (k,)) gathers at the
    sub-samples `rows` (flat indices into texels.points.reshape(-1, 3)); scale: their harmonic
    mean distance to the surfaces they see, error: H's estimated relative standard error
    (Gather.irradiance(return_details)). eligible (N*S,) bool: sub-samples that may be
    interpolated (the others are all gathered). The others get the bilinear interpolation of the
    four corners of the half cell around them (module docstring). coarse: the first cells' side
    (a power of 2; 1 or 2 gathers every sub-sample). progress(fraction, message): a callback or
    a Progress."""
    pts = texels.points.reshape(-1, 3)
    nrm = np.asarray(texels.normals, dtype=np.float64).reshape(-1, 3)
    M = len(pts)
    eligible = np.asarray(eligible, dtype=bool)
    H, valid, scale, sigma = np.zeros((M, 3)), np.zeros(M, dtype=bool), np.zeros(M), np.zeros(M)
    done = np.zeros(M, dtype=bool)                       # gathered
    read = np.zeros(M, dtype=bool)                       # gathered or interpolated
    prog = progress if isinstance(progress, Progress) else Progress(progress)

    def run(rows):
        rows = np.unique(rows[rows >= 0])
        rows = rows[~done[rows]]
        if rows.size:
            lo = done.sum() / max(M, 1)
            h, v, r, e = gather(rows, prog.sub(lo, min(1.0, lo + rows.size / max(M, 1))))
            H[rows], valid[rows], scale[rows], done[rows], read[rows] = h, v, r, True, True
            sigma[rows] = e * (h @ LUMINANCE)                # W/m^2

    coarse = int(coarse)
    if coarse <= 2 or M == 0:
        run(np.arange(M))
        return H, done
    gx, gy = lattice_coordinates(texels)
    n = texels.samples
    lat = _Lattice(gx, gy, texels.width * n, texels.height * n)
    run(np.flatnonzero(~eligible))
    cells = np.unique(np.stack([gx // coarse, gy // coarse], axis=1), axis=0)
    floor, p = None, coarse
    while p >= 4 and len(cells):
        h = p // 2
        nine = np.stack([lat.at(cells[:, 0] * p + a * h, cells[:, 1] * p + b * h) for a, b in NINE], axis=1)
        run(nine.ravel())
        if floor is None:
            seen = done & eligible & valid
            floor = FLOOR * float((H[seen] @ LUMINANCE).mean()) if seen.any() else 0.0
        rejected = []
        for part in slices(len(cells), CELL_BATCH // (p + 1) ** 2):
            ok, inner = _cell_test(lat, cells[part] * p, p, nine[part], pts, nrm, H, valid, scale, sigma,
                                   eligible, tolerance, floor)
            a = np.flatnonzero(ok)
            if a.size:
                _interpolate(H, read, done, inner[a], nine[part][a], p)
            rejected.append(part.start + np.flatnonzero(~ok))
        r = np.concatenate(rejected)
        kids = np.concatenate([np.stack([2 * cells[r, 0] + dx, 2 * cells[r, 1] + dy], axis=1)
                               for dx in (0, 1) for dy in (0, 1)])
        du, dv = _offsets(h)                            # the halves that hold a sub-sample go on
        has = (lat.at(kids[:, :1] * h + du[None], kids[:, 1:] * h + dv[None]) >= 0).any(axis=1)
        cells, p = kids[has], h
    if len(cells):                                      # cells of side 2: every point gathered
        du, dv = _offsets(p)
        run(lat.at(cells[:, :1] * p + du[None], cells[:, 1:] * p + dv[None]).ravel())
    # every sub-sample lies in a cell that was accepted (interpolated) or split down to side 2
    assert read.all(), "adaptive_irradiance left sub-samples without a value"
    prog(1.0, "texels gathered")
    return H, done


def _bilinear(u, v):
    """(K,4) weights of the corners (0,0), (1,0), (0,1), (1,1) at offsets u, v (K,) in [0,1]."""
    return np.stack([(1 - u) * (1 - v), u * (1 - v), (1 - u) * v, u * v], axis=1)


def _offsets(p):
    du, dv = np.meshgrid(np.arange(p + 1), np.arange(p + 1), indexing="ij")
    return du.ravel(), dv.ravel()


def _cell_test(lat, origin, p, nine, pts, nrm, H, valid, scale, sigma, eligible, tolerance, floor):
    """For cells of side p with lower-left lattice points origin (C,2) and their NINE points nine
    (C,9): (ok (C,) bool, inner (C,K) the sub-samples at the cell's K = (p+1)^2 lattice points,
    -1 where none)."""
    du, dv = _offsets(p)
    inner = lat.at(origin[:, :1] + du[None], origin[:, 1:] + dv[None])      # (C,K)
    ok = (nine >= 0).all(axis=1)
    c = np.maximum(nine, 0)
    ok &= valid[c].all(axis=1) & eligible[c].all(axis=1)
    has = inner >= 0
    ok &= (eligible[np.maximum(inner, 0)] | ~has).all(axis=1)
    k = np.flatnonzero(ok)
    if not k.size:
        return ok, inner
    c = c[k]
    H9, P9, N4 = H[c], pts[c], nrm[c[:, :4]]
    # the corners predict the midpoints
    w = _bilinear(NINE[4:, 0] / 2.0, NINE[4:, 1] / 2.0)                         # (5,4)
    guess = np.einsum("jc,mcd->mjd", w, H9[:, :4])
    miss = np.abs(H9[:, 4:] - guess).max(axis=2)                                # (m,5)
    s9 = sigma[c]
    noise = np.sqrt(s9[:, 4:] ** 2 + 0.5 * (s9[:, :4] ** 2).mean(axis=1, keepdims=True))
    allowed = np.maximum(tolerance * np.maximum(H9[:, 4:] @ LUMINANCE, floor), NOISE * noise)
    good = (miss <= allowed).all(axis=1)
    # the halves are small against what the points see
    side = np.max([np.linalg.norm(P9[:, a] - P9[:, b], axis=1) for a, b in ((0, 1), (0, 2), (1, 3), (2, 3))], axis=0)
    good &= 0.5 * side <= SCALE_FRACTION * scale[c].min(axis=1)
    # every point where the corners put it, facing as they do
    wk = _bilinear(du / p, dv / p)                                              # (K,4)
    rows = inner[k]
    there = rows >= 0
    r = np.maximum(rows, 0)
    off = np.linalg.norm(pts[r] - np.einsum("kc,mcd->mkd", wk, P9[:, :4]), axis=2)
    good &= ((off <= GEOMETRY_TOL * np.maximum(side, 1e-300)[:, None]) | ~there).all(axis=1)
    en = np.einsum("kc,mcd->mkd", wk, N4)
    en /= np.maximum(np.linalg.norm(en, axis=2, keepdims=True), 1e-300)
    good &= ((np.einsum("mkd,mkd->mk", nrm[r], en) >= NORMAL_COS) | ~there).all(axis=1)
    ok[k] = good
    return ok, inner


def _interpolate(H, read, done, inner, nine, p):
    """Give every sub-sample of accepted cells that is not gathered (inner (A,K), the cells' NINE
    points nine (A,9)) the bilinear interpolation of the corners of the half cell it lies in; H and
    read are changed in place (a point on an edge two accepted cells share reads the same from both)."""
    h = p // 2
    du, dv = _offsets(p)
    hx, hy = np.minimum(du // h, 1), np.minimum(dv // h, 1)            # which half (0/1 each way)
    grid = np.full((len(nine), 3, 3), -1, dtype=np.int64)
    grid[:, NINE[:, 0], NINE[:, 1]] = nine
    corners = np.stack([grid[:, hx + a, hy + b] for a, b in ((0, 0), (1, 0), (0, 1), (1, 1))], axis=-1)  # (A,K,4)
    w = np.broadcast_to(_bilinear((du - hx * h) / h, (dv - hy * h) / h), inner.shape + (4,))    # (A,K,4)
    sel = (inner >= 0) & ~done[np.maximum(inner, 0)]
    H[inner[sel]] = np.einsum("mk,mkc->mc", w[sel], H[corners[sel]])
    read[inner[sel]] = True
