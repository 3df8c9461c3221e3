"""Form factors "montecarlo": cosine-weighted hemisphere rays from uniformly random points.

F_ij = (rays from i that first hit the front of j) / (rays from i). Unbiased; rows sum exactly to
the fraction of rays that hit a front face (1 in a closed scene). Directions are stratified.
"""
import numpy as np

from ..sampling import cosine_directions, random_points, to_world
from ..transport import CLOSED_LOSS


def montecarlo_form_factors(patches, tracer, tri_owner, eps, rays_per_patch, rng, progress):
    P = len(patches)
    F = np.zeros((P, P), dtype=np.float32)
    closed = np.ones(P, dtype=bool)
    k = int(np.ceil(np.sqrt(rays_per_patch)))
    n_rays = k * k
    block = max(1, (1 << 20) // n_rays)
    for i0 in range(0, P, block):
        i1 = min(P, i0 + block)
        idx = np.arange(i0, i1)
        nrm = patches.normal[idx]
        o = random_points(patches.corners[idx], n_rays, rng) + eps * nrm[:, None]
        d = to_world(cosine_directions(len(idx), n_rays, rng), nrm)
        prim, _ = tracer.intersect(o.reshape(-1, 3), d.reshape(-1, 3))
        rows = np.repeat(np.arange(len(idx)), n_rays)
        hit = prim >= 0
        j = np.where(hit, tri_owner[np.maximum(prim, 0)], 0)
        front = hit & (np.einsum("ij,ij->i", d.reshape(-1, 3), patches.normal[j]) < 0)
        escaped = np.bincount(rows[~hit], minlength=len(idx))
        closed[idx] = (escaped == 0) & (np.bincount(rows[~front], minlength=len(idx)) <= CLOSED_LOSS * n_rays)
        counts = np.bincount(rows[front] * P + j[front], minlength=len(idx) * P)
        F[i0:i1] = (counts.reshape(len(idx), P) / n_rays).astype(np.float32)
        progress(i1 / P, "form factors (Monte Carlo)")
    return F, closed, {"rays_per_patch": n_rays}
