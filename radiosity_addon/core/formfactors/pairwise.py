"""The dense transport of the pairwise methods ("analytic", "raycast", "hemicube") on one patch per
element of a uniform subdivision. All results are made reciprocal and row-balanced
(transport.dense.symmetrize / balance): no row sums above 1; rows of closed patches sum to 1;
ray-sampled rows keep their own hit fraction.
"""
import warnings

import numpy as np

from ..errors import InvalidScene, RadiosityWarning
from ..transport.dense import Transport, balance, row_targets, symmetrize
from .analytic import make_visibility, pair_form_factors
from .hemicube import hemicube_form_factors

PAIRWISE = ("analytic", "raycast", "hemicube")


def compute_transport(method, patches, scale, eps, progress, tracer=None, tri_owner=None, seed=0,
                      rays_per_pair=1, hemicube_resolution=128, closed=None):
    """Dense reciprocal form factors by `method`. closed: (P,) bool of patches whose hemisphere
    is known to be closed (used by the pairwise methods, whose rows are then normalised to 1)."""
    if method not in PAIRWISE:
        raise InvalidScene(f"unknown pairwise form_factors {method!r}; choose from " + ", ".join(PAIRWISE))
    stats = {"method": method}
    P = len(patches)
    if method in ("analytic", "raycast"):
        vis = make_visibility(tracer, patches, eps) if method == "raycast" else None
        F, s = pair_form_factors(patches, scale, progress, vis, rays_per_pair, seed)
        if closed is None:
            closed = np.zeros(P, dtype=bool)
        target = np.where(closed, 1.0, np.nan)
    else:
        F, closed, s = hemicube_form_factors(patches, tracer, tri_owner, eps, hemicube_resolution, progress)
        # A row's hit fraction h is its own best estimate of its sum, which symmetrize() perturbs;
        # hold a row to it where it is precise (relative standard error sqrt((1-h)/(h N)) <= 1%).
        hits = F.sum(axis=1, dtype=np.float64)
        target = row_targets(hits, s["rays_per_patch"], closed)
        symmetrize(F, patches.area)
    stats.update(s)
    raw = F.sum(axis=1, dtype=np.float64)
    stats["row_sum_raw_max"] = float(raw.max())
    if method == "analytic":
        blocked = _blocked_fraction(F, patches, tracer, eps, seed) if tracer is not None else 0.0
        stats["blocked_fraction"] = blocked
        if blocked > 0.01 or raw.max() > 1.02:
            warnings.warn(
                f"analytic form factors ignore occlusion, but surfaces hide each other here ({blocked:.1%} "
                f"of the exchanged light is blocked, rows sum up to {raw.max():.3f}): light leaks "
                "through walls; use form_factors='raycast'", RadiosityWarning, stacklevel=3)
    change, iters = balance(F, patches.area, target)
    stats.update(row_sum_max=float(F.sum(axis=1).max()), row_sum_min=float(F.sum(axis=1).min()),
                 closed_patches=int(closed.sum()), balance_change=change, balance_iterations=iters)
    return Transport(F, patches.area, method, stats)


def _blocked_fraction(F, patches, tracer, eps, seed, rows=64, per_row=64):
    """Share of the exchanged light (weighted by A_i F_ij) that rays find blocked, estimated on up
    to rows x per_row random pairs: tells whether ignoring occlusion is safe."""
    rng = np.random.default_rng([seed, 13])
    P = len(patches)
    pick = rng.choice(P, size=min(rows, P), replace=False)
    r_list, s_list = [], []
    for i in pick:
        j = np.flatnonzero(F[i])
        if j.size:
            j = rng.choice(j, size=min(per_row, j.size), replace=False)
            r_list.append(np.full(j.size, i))
            s_list.append(j)
    if not r_list:
        return 0.0
    r, s = np.concatenate(r_list), np.concatenate(s_list)
    w = F[r, s].astype(np.float64) * patches.area[r]
    vis = make_visibility(tracer, patches, eps)(None, r, s, rng)
    return float((w * (1 - vis)).sum() / w.sum())
