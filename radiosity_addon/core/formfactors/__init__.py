"""Form-factor methods. Each returns the dense transport (see ..transport) for a patch set.

- "analytic":  exact point-to-polygon contour integral with adaptive receiver quadrature; no
               occlusion (exact for convex enclosures and unobstructed configurations).
- "raycast":   the same kernel times visibility estimated by embree rays between the patches.
- "hemicube":  Cohen & Greenberg's hemicube at the patch centroid (rays through pixel centres).
- "montecarlo": cosine-weighted hemisphere rays from random points on each patch.

All results are made reciprocal and row-balanced (transport.symmetrize / transport.balance).
"""
import warnings

import numpy as np

from ..errors import InvalidScene, RadiosityWarning
from ..transport import Transport, balance, symmetrize
from .analytic import make_visibility, pair_form_factors
from .hemicube import hemicube_form_factors
from .montecarlo import montecarlo_form_factors

METHODS = ("analytic", "raycast", "hemicube", "montecarlo")
NEEDS_RAYS = {"raycast", "hemicube", "montecarlo"}


def compute_transport(method, patches, scale, eps, progress, tracer=None, tri_owner=None, seed=0,
                      rays_per_pair=1, hemicube_resolution=128, rays_per_patch=1024, closed=None):
    """Dense reciprocal form factors by `method`. closed: (P,) bool of patches whose hemisphere
    is known to be closed (used by the pairwise methods, whose rows are then normalised to 1)."""
    if method not in METHODS:
        raise InvalidScene(f"unknown form_factors {method!r}; choose from " + ", ".join(METHODS))
    stats = {"method": method}
    P = len(patches)
    if method in ("analytic", "raycast"):
        vis = make_visibility(tracer, patches, eps) if method == "raycast" else None
        F, s = pair_form_factors(patches, scale, progress, vis, rays_per_pair, seed)
        if closed is None:
            closed = np.zeros(P, dtype=bool)
    elif method == "hemicube":
        F, closed, s = hemicube_form_factors(patches, tracer, tri_owner, eps, hemicube_resolution, progress)
        symmetrize(F, patches.area)
    else:
        rng = np.random.default_rng([seed, 11])
        F, closed, s = montecarlo_form_factors(patches, tracer, tri_owner, eps, rays_per_patch, rng, progress)
        symmetrize(F, patches.area)
    stats.update(s)
    raw = F.sum(axis=1, dtype=np.float64)
    stats["row_sum_raw_max"] = float(raw.max())
    excess = raw.max() - 1.0
    if method == "analytic" and excess > 0.02:
        warnings.warn(
            f"analytic form factors ignore occlusion, and here some rows sum to {raw.max():.4f} > 1: "
            "surfaces hide each other in this scene. They were scaled down to 1; use "
            "form_factors='raycast' for correct shadows", RadiosityWarning, stacklevel=3)
    change, iters = balance(F, patches.area, closed)
    stats.update(row_sum_max=float(F.sum(axis=1).max()), row_sum_min=float(F.sum(axis=1).min()),
                 closed_patches=int(closed.sum()), balance_change=change, balance_iterations=iters)
    return Transport(F, patches.area, method, stats)
