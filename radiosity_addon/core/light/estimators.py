"""Direct light at surface points: lights and bright emitting surfaces, with exact visibility.

    light_irradiance(points, normals, origins, lights, emitters, rays, rng, samples) -> (N,3) W/m^2

is the irradiance arriving at the front (normal side) of each point straight from the lights:
- PointLight of radius 0: P / (4 pi) cos / d^2 times one shadow ray; with a radius: the sphere's
  radiance P / (4 pi^2 r^2) integrated over the cone it subtends, clipped to the hemisphere (or,
  sphere=False, over a disc of that radius facing the point: Cycles' "soft falloff" lamp);
- SunLight: S cos theta times one shadow ray; with an angle: the disc's radiance S / (pi sin^2(a/2))
  over its cone;
- Emitter (AreaLight and bright emitting surfaces): the exact unoccluded form factor to its polygons
  (Lambert's contour integral) times the visible fraction, estimated by shadow rays to `samples`
  points on it and weighted by the point-to-point kernel (a ratio estimator: exact where the light
  is wholly visible or wholly hidden).
Soft lights use `samples` directions or points per receiver from a fixed low-discrepancy pattern
(the R2 sequence) shifted at random per receiver: stratified, deterministic for a seed, and free of
the banding a pattern shared by all receivers would show. Sky light is not handled here: it comes
with the hemisphere rays (bake's sample rays, gather's final-gather rays).

`origins` are the points already lifted off their surface (Scene.ray_epsilon along the normal).
"""
import numpy as np

from ..util.arrays import dot
from ..util.colour import LUMINANCE
from ..util.sampling import concentric_disc, cone_directions, shifted_pattern, tangent_frames
from .emitters import Emitter
from .sources import AreaLight, PointLight, SunLight

CHUNK = 4096      # receivers per vectorised batch


def light_irradiance(points, normals, origins, lights, emitters, rays, rng, samples=64, eps=None):
    """Irradiance (N,3) W/m^2 from `lights` (PointLight, SunLight, AreaLight; others are ignored) and
    `emitters` (Emitter) at points with unit normals; shadows by `rays` (rays.element_rays.ElementRays).
    Returns (irradiance, estimated variance (N,) of its luminance from the sampling, shadow rays)."""
    N = len(points)
    H = np.zeros((N, 3))
    V = np.zeros(N)
    cast = 0
    eps = rays.eps if eps is None else eps
    all_emitters = list(emitters) + [Emitter.from_area_light(l) for l in lights if isinstance(l, AreaLight)]
    for s0 in range(0, N, CHUNK):
        sl = slice(s0, min(N, s0 + CHUNK))
        x, n, o = points[sl], normals[sl], origins[sl]
        for light in lights:
            if isinstance(light, PointLight):
                h, v, c = _point(light, x, n, o, rays, rng, samples)
            elif isinstance(light, SunLight):
                h, v, c = _sun(light, n, o, rays, rng, samples)
            else:
                continue
            H[sl] += h
            V[sl] += v
            cast += c
        for em in all_emitters:
            h, v, c = _emitter(em, x, n, o, rays, rng, samples, eps)
            H[sl] += h
            V[sl] += v
            cast += c
    return H, V, cast


def _cone_estimate(w, vis, omega, radiance, samples):
    """Irradiance (N,3) of a cone of uniform `radiance` from per-sample weights w (cosines, masks)
    and visibilities, and the variance of its luminance."""
    y = w * vis
    m = y.mean(axis=1)
    var = np.maximum((y * y).mean(axis=1) - m * m, 0.0) / samples
    L = float(radiance @ LUMINANCE)
    return (m * omega)[:, None] * radiance[None], var * (omega * L) ** 2


def _point(light, x, n, o, rays, rng, samples):
    if light.radius > 0 and not light.sphere:
        return _disc_lamp(light, x, n, o, rays, rng, samples)
    L = light.position - x               # geometry at the point; shadow rays from the lifted origin
    d = np.sqrt(dot(L, L))
    if light.radius <= 0:
        u = L / np.maximum(d, 1e-300)[:, None]
        cos = dot(n, u)
        g = np.where(cos > 0, cos / np.maximum(d * d, 1e-300), 0.0) * light.spot_factor(-u)
        live = g > 0
        vis = np.zeros(len(o))
        vis[live] = rays.unblocked(o[live], u[live], d[live] * (1 - 1e-6))
        return (g * vis)[:, None] * (light.power / (4 * np.pi))[None], np.zeros(len(o)), int(live.sum())
    r = light.radius
    radiance = light.power / (4 * np.pi ** 2 * r * r)
    out = np.zeros((len(o), 3))
    var = np.zeros(len(o))
    inside = d <= r
    if inside.any():                 # inside the sphere: it fills the hemisphere
        out[inside] = np.pi * radiance[None]
    sel = np.flatnonzero(~inside)
    if not sel.size:
        return out, var, 0
    axis = L[sel] / d[sel, None]
    cos_max = np.sqrt(np.maximum(0.0, 1.0 - (r / d[sel]) ** 2))
    D, omega = cone_directions(axis, cos_max, shifted_pattern(sel.size, samples, rng))
    cos_n = dot(n[sel][:, None], D)
    spot = light.spot_factor(-D.reshape(-1, 3)).reshape(cos_n.shape)
    w = np.maximum(cos_n, 0.0) * spot
    ct = dot(D, axis[:, None])                                    # law of cosines: distance to sphere
    dd = d[sel][:, None]
    t = dd * ct - np.sqrt(np.maximum(0.0, r * r - dd * dd + dd * dd * ct * ct))
    live = w > 0
    vis = np.zeros(w.shape)
    oo = np.broadcast_to(o[sel][:, None], D.shape)
    vis[live] = rays.unblocked(oo[live], D[live], t[live] * (1 - 1e-6))
    out[sel], var[sel] = _cone_estimate(w, vis, omega, radiance, samples)
    return out, var, int(live.sum())


def _disc_lamp(light, x, n, o, rays, rng, samples):
    """Cycles' 'soft falloff' lamp: a disc of radius r through the lamp's centre, turned to face the
    receiving point, of the sphere lamp's radiance P / (4 pi^2 r^2): the same irradiance far from
    it, no hard cut where a surface passes close to the lamp."""
    r = light.radius
    radiance = light.power / (4 * np.pi ** 2 * r * r)
    facing = x - light.position
    dist = np.sqrt(dot(facing, facing))
    axis = facing / np.maximum(dist, 1e-300)[:, None]                  # the disc's normal, towards x
    rho, phi = concentric_disc(shifted_pattern(len(x), samples, rng))
    t, b = tangent_frames(axis)
    y = light.position + r * ((rho * np.cos(phi))[..., None] * t[:, None] + (rho * np.sin(phi))[..., None] * b[:, None])
    v = y - x[:, None]
    d2 = dot(v, v)
    dd = np.sqrt(d2)
    D = v / np.maximum(dd, 1e-300)[..., None]
    w = (np.maximum(dot(n[:, None], D), 0.0) * np.maximum(-dot(axis[:, None], D), 0.0) / np.maximum(d2, 1e-300)
         * light.spot_factor(-D.reshape(-1, 3)).reshape(d2.shape))
    live = w > 0
    vis = np.zeros(w.shape)
    oo = np.broadcast_to(o[:, None], D.shape)
    vis[live] = rays.unblocked(oo[live], D[live], dd[live] * (1 - 1e-6))
    h, var = _cone_estimate(w, vis, np.pi * r * r, radiance, samples)
    return h, var, int(live.sum())


def _sun(light, n, o, rays, rng, samples):
    to_sun = -light.direction
    if light.angle <= 0:
        cos = n @ to_sun
        live = cos > 0
        vis = np.zeros(len(o))
        vis[live] = rays.unblocked(o[live], np.broadcast_to(to_sun, (int(live.sum()), 3)))
        return (np.where(live, cos, 0.0) * vis)[:, None] * light.irradiance[None], np.zeros(len(o)), int(live.sum())
    h = 0.5 * light.angle
    radiance = light.irradiance / (np.pi * np.sin(h) ** 2)
    axis = np.broadcast_to(to_sun, (len(o), 3))
    D, omega = cone_directions(np.ascontiguousarray(axis), np.full(len(o), np.cos(h)),
                               shifted_pattern(len(o), samples, rng))
    w = np.maximum(dot(n[:, None], D), 0.0)
    live = w > 0
    vis = np.zeros(w.shape)
    oo = np.broadcast_to(o[:, None], D.shape)
    vis[live] = rays.unblocked(oo[live], D[live])
    out, var = _cone_estimate(w, vis, omega, radiance, samples)
    # where the whole disc is above the horizon its unoccluded irradiance is exactly S cos: scale
    # by the visible share of the samples' weight (a ratio estimator, exact when nothing is in the way)
    cos = n @ to_sun
    above = cos > np.sin(h)
    if above.any():
        frac = (w * vis)[above].sum(axis=1) / np.maximum(w[above].sum(axis=1), 1e-300)
        out[above] = (cos[above] * frac)[:, None] * light.irradiance[None]
    return out, var, int(live.sum())


def _emitter(em, x, n, o, rays, rng, samples, eps):
    E0 = em.form_factors(x, n) @ em.exitance
    out = np.zeros((len(x), 3))
    var = np.zeros(len(x))
    sel = np.flatnonzero(E0.max(axis=1) > 0)
    if not sel.size:
        return out, var, 0
    frac, fvar, cast = em.visible_fraction(x[sel], n[sel], o[sel], rays, rng, samples, eps)
    out[sel] = E0[sel] * frac[:, None]
    var[sel] = fvar * (E0[sel] @ LUMINANCE) ** 2
    return out, var, cast
