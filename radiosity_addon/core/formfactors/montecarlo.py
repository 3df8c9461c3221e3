"""Form factors "montecarlo": cosine-weighted hemisphere rays from uniformly random points.

F_ij = (rays from i that first hit the front of j) / (rays from i). Unbiased; rows sum exactly to
the fraction of rays that hit a front face (1 in a closed scene). Directions are stratified.
"""
import numpy as np

from ..hemisphere import cosine_sample


def montecarlo_form_factors(patches, tracer, tri_owner, eps, rays_per_patch, rng, progress):
    P = len(patches)
    F = np.zeros((P, P), dtype=np.float32)
    _, closed, n = cosine_sample(patches, tracer, tri_owner, eps, rays_per_patch, rng, F, progress)
    return F, closed, {"rays_per_patch": n}
