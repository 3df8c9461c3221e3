"""Form factors "hemicube" (Cohen & Greenberg 1985), sampled with rays through pixel centres.

A unit hemicube on the patch centroid has a top face (res x res pixels on z = 1, x,y in [-1,1])
and four half side faces (res x res/2). Pixel delta form factors are
top: dA / (pi (x^2 + y^2 + 1)^2), side x = 1: z dA / (pi (y^2 + z^2 + 1)^2), normalised to sum to 1.
Each pixel's nearest surface takes its delta form factor, exactly as a z-buffer with point sampling
at pixel centres would, including its aliasing on small or distant patches.
"""
from functools import lru_cache

import numpy as np

from ..rays.hemisphere import BLOCK_RAYS, closed_rows, first_hits
from ..util.sampling import to_world


@lru_cache(maxsize=8)
def hemicube_table(res):
    """(D,3) local unit directions and (D,) delta form factors summing to 1 for resolution res."""
    res = int(res)
    half = res // 2
    c = (np.arange(res) + 0.5) / res * 2 - 1              # pixel centres on [-1, 1]
    z = (np.arange(half) + 0.5) / half                     # side pixel centres on [0, 1]
    dA = (2.0 / res) ** 2
    x, y = np.meshgrid(c, c, indexing="ij")
    top = np.stack([x.ravel(), y.ravel(), np.ones(x.size)], axis=1)
    w_top = dA / (np.pi * (x.ravel() ** 2 + y.ravel() ** 2 + 1) ** 2)
    u, h = np.meshgrid(c, z, indexing="ij")
    u, h = u.ravel(), h.ravel()
    w_side = h * dA / (np.pi * (u ** 2 + h ** 2 + 1) ** 2)
    sides = [np.stack(v, axis=1) for v in ((np.ones_like(u), u, h), (-np.ones_like(u), u, h),
                                            (u, np.ones_like(u), h), (u, -np.ones_like(u), h))]
    dirs = np.concatenate([top] + sides)
    w = np.concatenate([w_top] + [w_side] * 4)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    return dirs, w / w.sum()


def hemicube_form_factors(patches, tracer, tri_owner, eps, resolution, progress):
    P = len(patches)
    F = np.zeros((P, P), dtype=np.float32)
    closed = np.ones(P, dtype=bool)
    dirs, w = hemicube_table(resolution)
    D = len(dirs)
    block = max(1, BLOCK_RAYS // D)
    for i0 in range(0, P, block):
        i1 = min(P, i0 + block)
        idx = np.arange(i0, i1)
        nrm = patches.normal[idx]
        o = np.repeat(patches.centroid[idx] + eps * nrm, D, axis=0)
        d = to_world(np.broadcast_to(dirs, (len(idx), D, 3)), nrm).reshape(-1, 3)
        j, hit, front = first_hits(patches, tracer, tri_owner, o, d)
        rows = np.repeat(np.arange(len(idx)), D)
        weights = np.tile(w, len(idx))
        closed[idx] = closed_rows(rows, hit, front, weights, len(idx))
        acc = np.bincount(rows[front] * P + j[front], weights=weights[front], minlength=len(idx) * P)
        F[i0:i1] = acc.reshape(len(idx), P).astype(np.float32)
        progress(i1 / P, "form factors (hemicube)")
    return F, closed, {"hemicube_resolution": int(resolution), "rays_per_patch": D}
