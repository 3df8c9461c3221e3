"""Rays over the patches' hemispheres, shared by the closure probe, the sky, and the Monte Carlo and
hemicube form factors: which patch each ray hits first, and whether a patch's hemisphere is closed."""
import numpy as np

from .sampling import cosine_world, random_points
from .transport import CLOSED_LOSS

BLOCK_RAYS = 1 << 20  # rays per batch: bounds temporary memory


def first_hits(patches, tracer, tri_owner, origins, dirs):
    """For rays (N,3): the patch hit first (0 where none), and masks hit and front (hit on the
    patch's front side, the only side that receives)."""
    prim, _ = tracer.intersect(origins, dirs)
    hit = prim >= 0
    j = np.where(hit, tri_owner[np.maximum(prim, 0)], 0)
    front = hit & (np.einsum("ij,ij->i", dirs, patches.normal[j]) < 0)
    return j, hit, front


def closed_rows(rows, hit, front, weights, n):
    """(n,) bool per ray source: no ray escaped, and at most CLOSED_LOSS of the ray weight hit a back
    face (edge-grazing rays do that in watertight scenes)."""
    escaped = np.bincount(rows[~hit], minlength=n)
    lost = np.bincount(rows[~front], weights=weights[~front], minlength=n)
    return (escaped == 0) & (lost <= CLOSED_LOSS * np.bincount(rows, weights=weights, minlength=n))


def cosine_sample(patches, tracer, tri_owner, eps, n_rays, rng, F=None, progress=None):
    """Stratified cosine-weighted rays (n_rays rounded up to a square) from uniformly random points
    of every patch, origins lifted by eps along the normal.

    Returns (escaped fraction (P,), closed (P,), rays per patch). With F (P,P) given, row i receives
    the fraction of patch i's rays that first hit the front of each patch j."""
    P = len(patches)
    k = int(np.ceil(np.sqrt(n_rays)))
    n = k * k
    escaped = np.zeros(P)
    closed = np.zeros(P, dtype=bool)
    block = max(1, BLOCK_RAYS // n)
    for i0 in range(0, P, block):
        i1 = min(P, i0 + block)
        idx = np.arange(i0, i1)
        nrm = patches.normal[idx]
        o = random_points(patches.corners[idx], n, rng) + eps * nrm[:, None]
        d = cosine_world(nrm, n, rng)
        j, hit, front = first_hits(patches, tracer, tri_owner, o.reshape(-1, 3), d.reshape(-1, 3))
        rows = np.repeat(np.arange(len(idx)), n)
        escaped[idx] = np.bincount(rows[~hit], minlength=len(idx)) / n
        closed[idx] = closed_rows(rows, hit, front, np.ones(len(rows)), len(idx))
        if F is not None:
            counts = np.bincount(rows[front] * P + j[front], minlength=len(idx) * P)
            F[i0:i1] = (counts.reshape(len(idx), P) / n).astype(np.float32)
        if progress is not None:
            progress(i1 / P, "form factors (Monte Carlo)")
    return escaped, closed, n
