"""Form factors between patches made of element sides: cosine-weighted rays from sample points.

Every patch gets M sample points (the R2 pattern shifted at random, mapped area-uniformly over its
members) and K = ORIGIN_RAYS stratified cosine-weighted directions from each. F_ij is the fraction of
patch i's rays whose first hit is a side belonging to patch j. Each sample point is also classified:
- in contact (contacts.Contacts): it touches another face side face to face. Such a point sees
  only that side, at zero distance, and that side only sees it: the two form a closed pocket of two
  parallel plates with its own exact solution (scene.contacts.pocket_irradiance), cut off from the rest of
  the scene. It is left out of the patch (a ray from it would start behind the other side and leak);
- buried: more than BURIED of its rays reach the back of one-sided faces, so it lies inside some
  closed object; it is not part of the visible surface and is left out too;
- valid otherwise. The patch's area for reciprocity is its area times its valid share.
Rows then sum to the fraction of valid rays that reach a receiving side: 1 in a closed scene, with
furniture, contacts and self-intersecting meshes, so no light is lost. The sample points, their
classes and the escaped fraction (sky) are returned for the direct light of the solve.
"""
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..discretize.patchset import sample_points, side_normals
from ..scene.contacts import pocket_irradiance
from ..util import threads
from ..util.sampling import cosine_world, shifted_pattern

ORIGIN_RAYS = 16         # directions per sample point (4 x 4 strata)
BURIED = 0.5             # share of rays reaching one-sided backs above which a point is buried
BLOCK_RAYS = 1 << 19     # rays per batch


def clustered_form_factors(scene, elements, patches, rays, contacts, rays_per_patch, seed, progress,
                           workers=None, sparse=False):
    """Dense F (P,P) float32 and a dict: valid (P,) share of sample points that are valid or in
    contact, escaped (P,) and lost (P,) shares of the valid rays, closed (P,) bool, samples
    (points, normals, origins (P,M,3); valid, contact (P,M) bool), rays_per_patch.
    sparse: return F = None and info["hits"] = (row, col, F_row_col) of the nonzero entries
    (int64, int64, float32; rows ascending), never holding a P x P array."""
    P = len(patches)
    K = ORIGIN_RAYS
    M = max(1, int(np.ceil(rays_per_patch / K)))
    tally = _Tally(P, M, sparse)
    normals = side_normals(elements)
    block = max(1, BLOCK_RAYS // (M * K))
    blocks = [(b, i0, min(P, i0 + block)) for b, i0 in enumerate(range(0, P, block))]

    def run(job):
        b, i0, i1 = job
        rng = np.random.default_rng([seed, 11, b])
        x, n, touching = _sample(scene, elements, patches, contacts, normals, i0, i1, M, rng, tally)
        o, target, lost, miss = _trace(rays, patches, x, n, K, rng)
        ok = ~touching & (lost.sum(axis=2) <= BURIED * K)
        tally.add_rows(b, i0, i1, target, lost, miss, ok)
        tally.pts[i0:i1], tally.nrm[i0:i1], tally.valid[i0:i1], tally.contact[i0:i1] = x, n, ok, touching
        tally.org[i0:i1] = o.reshape(x.shape)
        return i1 - i0

    workers = workers or threads.workers()
    done = 0
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for k in pool.map(run, blocks):
            done += k
            progress(done / P, "form factors (patch rays)")
    return tally.F, tally.info(M * K)


def _flat(a):
    return a.reshape(-1, *a.shape[2:])


def _sample(scene, elements, patches, contacts, normals, i0, i1, M, rng, tally):
    """M sample points (i1-i0,M,3) on each of the patches i0:i1, their side normals, and which touch
    another face side (i1-i0,M) bool; the pockets' irradiance goes to tally.pocket."""
    x, e, s = sample_points(_Rows(patches, i0, i1), elements, shifted_pattern(i1 - i0, M, rng))
    n = normals[e, s]
    fe, fs = elements.face[_flat(e)], _flat(s)
    pf, ps = contacts.partner(_flat(x), fe, fs)
    touching = (pf >= 0).reshape(i1 - i0, M)
    t = pf >= 0
    if t.any():
        rows = np.repeat(np.arange(i1 - i0), M)[t]
        h = pocket_irradiance(scene, fe[t], fs[t], pf[t], ps[t])
        tally.pocket[i0:i1] = np.stack([np.bincount(rows, weights=h[:, c], minlength=i1 - i0) for c in range(3)],
                                       1) / np.maximum(touching.sum(axis=1), 1)[:, None]
    return x, n, touching


def _trace(rays, patches, x, n, K, rng):
    """K cosine-weighted rays from each sample point x (b,M,3) with normals n, from lifted origins.
    Returns (origins (b*M,3), the patch each ray reaches first (b,M,K) or -1, lost (b,M,K): the ray
    reached a one-sided back, miss (b,M,K): it escaped)."""
    b, M = x.shape[:2]
    o, off = rays.lift(_flat(x), _flat(n))                                # (b*M,3): wedges lift less
    d = cosine_world(_flat(n), K, rng)         # (b*M,K,3)
    ray_point = np.repeat(np.arange(len(o)), K)
    oo = np.take(o, ray_point, axis=0)                 # (np.repeat of rows holds the GIL)
    dd, offs = d.reshape(-1, 3), np.take(off, ray_point)
    he, hs, _, hl = rays.first_hit(oo, dd, offs)
    # rays from a wall's foot may start behind the floor (escaping a closed room, the patch's
    # row would count as open and read dark): they reach the floor at once
    rays.settle_crossed(_flat(x), _flat(n), ray_point, oo, dd, offs, he, hs, hl)
    target = np.where((he >= 0) & ~hl, patches.side_patch[np.maximum(he, 0), hs], -1)
    return o, target.reshape(b, M, K), hl.reshape(b, M, K), (he < 0).reshape(b, M, K)


class _Tally:
    """What the rays of every block of patches leave behind: F's rows (dense, or the sparse hits of
    each block), the escaped and lost shares, the sample points and their classes."""

    def __init__(self, P, M, sparse):
        self.P = P
        self.F = None if sparse else np.zeros((P, P), dtype=np.float32)
        self.hits = {}
        self.pts = np.zeros((P, M, 3))
        self.nrm = np.zeros((P, M, 3))
        self.org = np.zeros((P, M, 3))
        self.valid = np.zeros((P, M), dtype=bool)
        self.contact = np.zeros((P, M), dtype=bool)
        self.escaped = np.zeros(P)
        self.lost = np.zeros(P)
        self.pocket = np.zeros((P, 3))

    def add_rows(self, b, i0, i1, target, lost, miss, ok):
        """Rows i0:i1 from their rays' targets (i1-i0,M,K); only the valid points `ok` (i1-i0,M) count."""
        P, K = self.P, target.shape[2]
        row = np.broadcast_to(np.arange(i1 - i0)[:, None, None], target.shape)
        use = ok[..., None] & (target >= 0)
        denom = K * ok.sum(axis=1)
        safe = np.maximum(denom, 1)
        # the (row, column) pairs the rays found, counted by sorting the rays' keys: a dense count
        # of every entry of the block's rows cost more than the rays (the block's rows x P)
        key, counts = np.unique(row[use] * P + target[use], return_counts=True)
        r = key // P
        values = (counts / safe[r]).astype(np.float32)
        if self.F is None:
            self.hits[b] = (r + i0, key - r * P, values)
        else:
            self.F[i0:i1].reshape(-1)[key] = values
        self.escaped[i0:i1] = (ok[..., None] & miss).sum(axis=(1, 2)) / safe
        self.lost[i0:i1] = (ok[..., None] & lost).sum(axis=(1, 2)) / safe

    def info(self, rays_per_patch):
        share = self.valid.mean(axis=1)
        closed = (share > 0) & (self.escaped == 0) & (self.lost <= 0.005)
        info = {"valid": share, "escaped": self.escaped, "lost": self.lost, "closed": closed,
                "rays_per_patch": rays_per_patch, "contact": self.contact.mean(axis=1), "pocket": self.pocket,
                "origins_per_patch": self.pts.shape[1],
                "samples": {"points": self.pts, "normals": self.nrm, "origins": self.org, "valid": self.valid,
                            "contact": self.contact}}
        if self.F is None:
            parts = [self.hits[b] for b in sorted(self.hits)]
            info["hits"] = tuple(np.concatenate([p[k] for p in parts]) if parts else np.zeros(0) for k in range(3))
        return info


class _Rows:
    """The patches i0:i1 of a PatchSet, as sample_points needs them."""

    def __init__(self, patches, i0, i1):
        lo, hi = patches.first[i0], patches.first[i1]
        self.members = patches.members[lo:hi]
        self.first = patches.first[i0:i1 + 1] - lo
        self.area = patches.area[i0:i1]
