"""Direct light at the patches of the solve: the mean over each patch's sample points of the
point irradiance (light.estimators.light_irradiance), plus the sky through the patch's escaping rays.

Returns irradiance in W/m^2 per patch; see light/estimators.py for the light models and their sampling.
"""
import numpy as np

from ..util import threads
from .estimators import light_irradiance
from .sources import Sky

BLOCK = 16384          # sample points per block of patch_direct


def patch_direct(lights, emitters, points, normals, weights, rays, rng, samples, escaped=None):
    """Irradiance (P,3) from `lights` and `emitters` averaged over sample points (P,S,3) with
    normals (P,S,3) and weights (P,S) (0 for points that do not count; rows sum to 1 where any
    counts), plus pi L_sky times the escaped fraction (P,) of each patch's hemisphere.
    Returns (irradiance, shadow rays cast)."""
    P, S = weights.shape
    H = np.zeros((P, 3))
    cast = 0
    live = weights > 0
    if live.any() and (emitters or any(not isinstance(l, Sky) for l in lights)):
        x = points[live]
        n = normals[live]
        # blocks of a fixed size, each its own stream drawn from rng, in threads: the same values
        # whatever the number of cores
        seeds = rng.integers(0, 2 ** 63 - 1, size=-(-len(x) // BLOCK))

        def run(a, b):
            return light_irradiance(x[a:b], n[a:b], x[a:b] + rays.eps * n[a:b], lights, emitters, rays,
                                    np.random.default_rng(seeds[a // BLOCK]), samples)
        parts = threads.block_map(run, len(x), BLOCK)
        h = np.concatenate([p[0] for p in parts])
        cast = sum(p[2] for p in parts)
        row = np.broadcast_to(np.arange(P)[:, None], (P, S))[live]
        w = weights[live]
        H = np.stack([np.bincount(row, weights=h[:, c] * w, minlength=P) for c in range(3)], axis=1)
    for light in lights:
        if isinstance(light, Sky) and escaped is not None:
            H += (np.pi * escaped)[:, None] * light.radiance[None]
    return H, cast
