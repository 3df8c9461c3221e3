"""Direct light at the patches: point/spot, sun, area lights and the sky, with ray-traced shadows.

Each patch is sampled at n x n stratified points (area-weighted), so soft shadow edges and light
fall-off across a patch are averaged rather than read at one point. Returns irradiance in W/m^2.
"""
import numpy as np

from .formfactors.kernel import point_to_polygon
from .lights import AreaLight, PointLight, Sky, SunLight
from .hemisphere import cosine_sample
from .sampling import random_points, stratified_points


def hemisphere_probe(patches, tracer, tri_owner, eps, n_rays, rng):
    """Cosine-weighted rays from random points of each patch: (escaped fraction, closed mask);
    see hemisphere.cosine_sample and hemisphere.closed_rows."""
    escaped, closed, _ = cosine_sample(patches, tracer, tri_owner, eps, n_rays, rng)
    return escaped, closed


def direct_irradiance(lights, patches, tracer, tri_owner, eps, rng, samples=4, area_light_rays=16,
                      sky_rays=256, escaped=None):
    """Irradiance (P,3) from `lights` at the patches, averaged over samples x samples points."""
    P = len(patches)
    H = np.zeros((P, 3))
    stats = {"shadow_rays": 0}
    if not lights:
        return H, stats
    pts, w = stratified_points(patches.corners, samples, rng)          # (P,S,3), (P,S)
    S = pts.shape[1]
    nrm = np.repeat(patches.normal[:, None], S, axis=1)                 # (P,S,3)
    x = (pts + eps * nrm).reshape(-1, 3)
    nflat = nrm.reshape(-1, 3)
    wflat = w.reshape(-1)
    owner = np.repeat(np.arange(P), S)

    def accumulate(value):
        return np.bincount(owner, weights=value * wflat, minlength=P)

    for light in lights:
        if isinstance(light, PointLight):
            L = light.position - x
            d = np.linalg.norm(L, axis=1)
            u = L / np.maximum(d, 1e-300)[:, None]
            cos = np.einsum("ij,ij->i", nflat, u)
            g = np.where(cos > 0, cos / np.maximum(d * d, 1e-300), 0.0) * light.spot_factor(-u)
            live = g > 0
            vis = np.zeros(len(x))
            vis[live] = ~tracer.occluded(x[live], u[live], d[live] * (1 - 1e-6))
            stats["shadow_rays"] += int(live.sum())
            H += accumulate(g * vis)[:, None] * (light.power / (4 * np.pi))[None]
        elif isinstance(light, SunLight):
            cos = -(nflat @ light.direction)
            live = cos > 0
            vis = np.zeros(len(x))
            dirs = np.broadcast_to(-light.direction, (int(live.sum()), 3))
            vis[live] = ~tracer.occluded(x[live], dirs, np.full(int(live.sum()), np.inf))
            stats["shadow_rays"] += int(live.sum())
            H += accumulate(np.where(live, cos, 0.0) * vis)[:, None] * light.irradiance[None]
        elif isinstance(light, AreaLight):
            k = len(light.corners)
            poly = np.broadcast_to(light.corners, (len(x), k, 3))
            f = point_to_polygon(x, nflat, poly, np.broadcast_to(light.normal, (len(x), 3)))
            live = np.flatnonzero(f > 0)
            vis = np.zeros(len(x))
            if live.size:
                tgt = _light_points(light, live.size * area_light_rays, rng)
                o = np.repeat(x[live], area_light_rays, axis=0)
                dvec = tgt - o
                dist = np.linalg.norm(dvec, axis=1)
                dvec /= np.maximum(dist, 1e-300)[:, None]
                facing = dvec @ light.normal < 0
                ok = ~tracer.occluded(o, dvec, dist * (1 - 1e-6)) & facing
                vis[live] = ok.reshape(-1, area_light_rays).mean(axis=1)
                stats["shadow_rays"] += int(o.shape[0])
            H += accumulate(f * vis)[:, None] * light.exitance[None]
        elif isinstance(light, Sky):
            if escaped is None:
                escaped, _ = hemisphere_probe(patches, tracer, tri_owner, eps, sky_rays, rng)
                stats["shadow_rays"] += P * int(np.ceil(np.sqrt(sky_rays))) ** 2
            H += (np.pi * escaped)[:, None] * light.radiance[None]
    return H, stats


def _fan_quads(corners):
    """Triangles of a convex polygon as degenerate quads (T,4,3)."""
    k = len(corners)
    tris = np.stack([np.repeat(corners[:1], k - 2, axis=0), corners[1:-1], corners[2:]], axis=1)
    return np.concatenate([tris, tris[:, 2:3]], axis=1)


def _light_points(light, count, rng):
    """`count` area-uniform random points on a convex polygon light."""
    quads = _fan_quads(light.corners)
    c0, c1, c2 = quads[:, 0], quads[:, 1], quads[:, 2]
    areas = 0.5 * np.linalg.norm(np.cross(c1 - c0, c2 - c0), axis=1)
    pick = rng.choice(len(quads), size=count, p=areas / areas.sum())
    return random_points(quads[pick], 1, rng)[:, 0]
