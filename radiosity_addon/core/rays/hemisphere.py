"""Rays over the patches' hemispheres, shared by the closure probe, the sky share and the hemicube
form factors of the pairwise methods: which patch each ray hits first, and whether a patch's hemisphere is closed."""
import numpy as np

from ..util.sampling import cosine_world, random_points

#: A patch counts as closed (its row is normalised to sum 1) when none of its probe rays (or
#: hemicube pixels) escapes the scene and at most this fraction hits a back face: a ray that
#: grazes an edge exactly can hit the back of the face behind it in a watertight scene.
CLOSED_LOSS = 0.005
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


def hemisphere_probe(patches, tracer, tri_owner, eps, n_rays, rng):
    """Stratified cosine-weighted rays (n_rays rounded up to a square) from uniformly random points
    of every patch, origins lifted by eps along the normal: (escaped fraction (P,), closed (P,),
    see closed_rows). The closure probe of the pairwise methods and their sky share."""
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
    return escaped, closed
