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
from dataclasses import dataclass

import numpy as np

from .formfactors.kernel import point_to_polygon
from .lights import AreaLight, PointLight, SunLight
from .sampling import tangent_frames
from .tracing import dot

#: The R2 low-discrepancy sequence's step (1/plastic number, 1/plastic number^2).
_PLASTIC = 1.32471795724474602596
_R2 = np.array([1 / _PLASTIC, 1 / _PLASTIC ** 2])
CHUNK = 4096      # receivers per vectorised batch
#: Rec. 709 luminance weights: the error estimates of sampled light are measured on luminance.
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def r2_pattern(n):
    """(n,2) points of the R2 sequence in [0,1)^2."""
    return (0.5 + np.arange(1, n + 1)[:, None] * _R2[None]) % 1.0


def shifted_pattern(n_points, n, rng):
    """(n_points, n, 2) uniforms: the R2 pattern shifted at random per point (Cranley-Patterson)."""
    return (r2_pattern(n)[None] + rng.random((n_points, 1, 2))) % 1.0


def concentric_disc(u):
    """Shirley & Chiu's area-preserving map of uniforms u (...,2) to the unit disc: (radius,
    angle). Unlike a polar map it keeps strata compact, so a straight edge across the disc (a
    shadow boundary) cuts as few strata as possible."""
    a, b = 2 * u[..., 0] - 1, 2 * u[..., 1] - 1
    first = np.abs(a) > np.abs(b)
    safe_a = np.where(a == 0, 1.0, a)
    safe_b = np.where(b == 0, 1.0, b)
    r = np.where(first, a, b)
    phi = np.where(first, (np.pi / 4) * (b / safe_a), np.pi / 2 - (np.pi / 4) * (a / safe_b))
    phi = np.where((a == 0) & (b == 0), 0.0, phi)
    return np.abs(r), np.where(r < 0, phi + np.pi, phi)


def cone_directions(axis, cos_max, u):
    """Directions (N,S,3) uniform in solid angle inside cones about unit `axis` (N,3) with
    cos(half angle) cos_max (N,); u (N,S,2) uniforms, mapped through the concentric disc (the
    disc's area maps to solid angle: 1 - cos = rho^2 (1 - cos_max)).
    Returns (directions, solid angle (N,))."""
    rho, phi = concentric_disc(u)
    c = 1.0 - rho * rho * (1.0 - cos_max[:, None])
    s = np.sqrt(np.maximum(0.0, 1.0 - c * c))
    t, b = tangent_frames(axis)
    d = (s * np.cos(phi))[..., None] * t[:, None] + (s * np.sin(phi))[..., None] * b[:, None] + c[..., None] * axis[:, None]
    return d, 2 * np.pi * (1.0 - cos_max)


@dataclass
class Emitter:
    """Convex polygons (k,K,3), counter-clockwise about their normals (k,3), emitting `exitance`
    ((k,3) W/m^2) from that side. For emitting surfaces, `sides` (k,2) are the (element, side)
    pairs the polygons are and `patch` (k,) their patches. Triangles (T,3,3) of the same area serve
    for sampling points."""
    polygons: np.ndarray
    normals: np.ndarray
    exitance: np.ndarray
    sides: np.ndarray = None
    patch: np.ndarray = None
    triangles: np.ndarray = None
    tri_normal: np.ndarray = None

    def __post_init__(self):
        if self.triangles is None:
            P = self.polygons
            k, K = P.shape[:2]
            tris = np.stack([np.repeat(P[:, :1], K - 2, axis=1), P[:, 1:-1], P[:, 2:]], axis=2).reshape(-1, 3, 3)
            nrm = np.repeat(self.normals, K - 2, axis=0)
            area = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
            keep = area > 0
            self.triangles, self.tri_normal = tris[keep], nrm[keep]
        t = self.triangles
        a = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
        self.area = float(a.sum())
        self._cum = np.cumsum(a) / a.sum()

    def merged(self, values=None):
        """One convex polygon for the whole emitter when its polygons tile a convex region of one
        plane (a tessellated lamp): the same form factor for a fraction of the work. values (k,3):
        per-polygon quantities to average into one (default: the exitance). Returns (emitter,
        values (k',3)); itself when the polygons do not form one convex region."""
        values = self.exitance if values is None else values
        n0 = self.normals[0]
        P = self.polygons.reshape(-1, 3)
        if len(self.polygons) == 1 or not (self.normals @ n0 > 1 - 1e-9).all():
            return self, values
        span = float(np.ptp(P, axis=0).max())
        if np.abs((P - P[0]) @ n0).max() > 1e-7 * span:
            return self, values
        t, b = tangent_frames(n0[None])
        uv = np.stack([P @ t[0], P @ b[0]], axis=1)
        hull = _convex_hull(uv)
        hull_area = 0.5 * abs(np.sum(uv[hull, 0] * np.roll(uv[hull, 1], -1) - np.roll(uv[hull, 0], -1) * uv[hull, 1]))
        if abs(hull_area - self.area) > 1e-6 * self.area:
            return self, values
        w = self._polygon_areas()
        mean = (values * w[:, None]).sum(axis=0) / w.sum()
        corners = P[hull]
        if np.cross(corners[1] - corners[0], corners[2] - corners[0]) @ n0 < 0:
            corners = corners[::-1]
        em = Emitter(corners[None], n0[None], ((self.exitance * w[:, None]).sum(axis=0) / w.sum())[None],
                     sides=self.sides)
        return em, mean[None]

    def _polygon_areas(self):
        P = self.polygons
        nv = np.cross(P, np.roll(P, -1, axis=1)).sum(axis=1)
        return 0.5 * np.einsum("kj,kj->k", nv, self.normals)

    @classmethod
    def from_area_light(cls, light):
        return cls(light.corners[None], light.normal[None], light.exitance[None])

    def sample(self, u):
        """Area-uniform points (N,S,3) and their normals for uniforms u (N,S,2): u[...,0] runs along
        the cumulative area (picks the triangle and one barycentric coordinate), u[...,1] across."""
        u0 = np.minimum(u[..., 0], 1 - 1e-12)
        k = np.minimum(np.searchsorted(self._cum, u0, side="right"), len(self._cum) - 1)
        lo = np.where(k > 0, self._cum[np.maximum(k - 1, 0)], 0.0)
        r1 = (u0 - lo) / (self._cum[k] - lo)
        r2 = u[..., 1]
        s = np.sqrt(r1)
        t = self.triangles[k]
        p = t[..., 0, :] + (s * (1 - r2))[..., None] * (t[..., 1, :] - t[..., 0, :]) + (s * r2)[..., None] * (t[..., 2, :] - t[..., 0, :])
        return p, self.tri_normal[k]

    def form_factors(self, x, n):
        """Exact unoccluded form factors (N,k) from points x (N,3) with normals n to each polygon."""
        k, K = self.polygons.shape[:2]
        N = len(x)
        xx = np.repeat(x, k, axis=0)
        nn = np.repeat(n, k, axis=0)
        poly = np.broadcast_to(self.polygons[None], (N, k, K, 3)).reshape(-1, K, 3)
        pn = np.broadcast_to(self.normals[None], (N, k, 3)).reshape(-1, 3)
        return point_to_polygon(xx, nn, poly, pn).reshape(N, k)

    def visible_fraction(self, x, n, o, rays, rng, samples, eps):
        """(N,) visible fraction of the emitter from points x (origins o, lifted), by shadow rays to
        `samples` stratified points (see visible_ratio). Returns (fraction, its variance, rays)."""
        y, ny = self.sample(shifted_pattern(len(x), samples, rng))      # (N,S,3)
        return visible_ratio(x, n, o, y, ny, rays, eps)


def visible_ratio(x, n, o, y, ny, rays, eps):
    """Visible fraction (N,) of a surface from points x (N,3) with normals n, by shadow rays from
    the lifted origins o to its sample points y (N,S,3) (normals ny, lifted by eps), weighted by
    the point-to-point kernel cos cos / r^2: a ratio estimator, exact where the surface is wholly
    visible or wholly hidden. Returns (fraction, its estimated variance (N,), rays cast)."""
    v = y - x[:, None]
    r2 = dot(v, v)
    w = np.maximum(dot(v, n[:, None]), 0.0) * np.maximum(-dot(v, ny), 0.0) / np.maximum(r2 * r2, 1e-300)
    live = w > 0
    vis = np.zeros(w.shape)
    oo = np.broadcast_to(o[:, None], y.shape)
    vis[live] = rays.visible(oo[live], (y + eps * ny)[live])
    ws = w.sum(axis=1)
    safe = np.where(ws > 0, ws, 1.0)
    frac = np.where(ws > 0, (w * vis).sum(axis=1) / safe, 0.0)
    var = (w * w * (vis - frac[:, None]) ** 2).sum(axis=1) / (safe * safe)
    return frac, var, int(live.sum())


def light_irradiance(points, normals, origins, lights, emitters, rays, rng, samples=64, eps=None):
    """Irradiance (N,3) W/m^2 from `lights` (PointLight, SunLight, AreaLight; others are ignored) and
    `emitters` (Emitter) at points with unit normals; shadows by `rays` (tracing.ElementRays).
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


#: Emitting surfaces whose connected region emits from less than this share of the scene's surface
#: area, and from at most MAX_POLYGONS convex pieces (after merging coplanar tiles), count as lights.
LIGHT_AREA = 0.05
MAX_POLYGONS = 64


def bright_emitters(scene, elements, patches):
    """Small emitters: emitting patches whose connected region (faces sharing vertices) emits from
    less than LIGHT_AREA of the total surface area. Their light is computed exactly at the
    receivers, like an area light's, instead of through form factors whose rays find a small
    emitter only by chance; large emitters (a glowing wall, a furnace) stay in the form factors.
    The choice depends on where light is emitted, not on how much, so results stay linear in the
    emission (relighting adds up). A region of more than MAX_POLYGONS pieces (a glowing curved
    mesh) stays in the form factors too: its exact form factor would cost that many contour
    integrals at every point. One Emitter per region. Returns (emitters, is_light (P,) bool)."""
    from .clusters import regions
    E, A = patches.emission, patches.area
    emits = E.max(axis=1) > 0
    face_region = regions(scene)
    region = face_region[patches.face]
    emitting_area = np.bincount(region, weights=np.where(emits, A, 0.0), minlength=scene.n_faces)
    is_light = emits & (emitting_area[region] < LIGHT_AREA * A.sum())
    mp = patches.member_patch
    sel = is_light[mp]
    e, s, p = patches.members[sel, 0], patches.members[sel, 1], mp[sel]
    emitters = []
    for g in np.unique(face_region[elements.face[e]]):
        k = face_region[elements.face[e]] == g
        corners = elements.corners[e[k]].copy()
        back = s[k] == 1
        corners[back] = corners[back][:, ::-1]
        normal = np.where(back[:, None], -elements.normal[e[k]], elements.normal[e[k]])
        em = Emitter(corners, normal, E[p[k]], sides=np.stack([e[k], s[k]], axis=1), patch=p[k])
        if len(em.merged()[0].polygons) > MAX_POLYGONS:
            is_light[p[k]] = False
            continue
        emitters.append(em)
    return emitters, is_light


#: the gather computes an emitter's light exactly (rather than reading it with its rays and near
#: field, like any other surface) when it is this many times brighter than the scene's mean
BRIGHT = 4.0


def bright_for_gather(emitters, patches, radiosity):
    """The emitters much brighter than the scene's mean radiosity (BRIGHT): a lamp, not a furnace's
    walls. Only they are worth their exact form factors and shadow rays at every gathered point;
    dim emitters are seen by the rays as exactly as every other surface."""
    lum = radiosity @ LUMINANCE
    mean = float((lum * patches.area).sum() / max(patches.area.sum(), 1e-300))
    return [em for em in emitters if (em.exitance @ LUMINANCE).max() > BRIGHT * mean]


def exact_light_columns(F, area, emitters, points, normals, valid, rays, rng, samples=16, points_per_patch=16):
    """In place: replace F's columns of small-emitter patches by exact form factors (point-to-polygon
    kernel times visible fraction, averaged over up to `points_per_patch` of each receiver's valid
    sample points (P,M,3)), and their rows by the reciprocal values A_i F_ij / A_j (area (P,): the
    patches' visible areas). Rays find a small
    emitter only by chance; with exact columns the solve's direct light from it is noise-free and
    stays consistent with the rest of F (rows are balanced afterwards)."""
    cast = 0
    for cols, exact, c in exact_columns(emitters, points, normals, valid, rays, rng, samples, points_per_patch):
        F[:, cols] = exact.astype(np.float32)
        F[cols, :] = (exact * area[:, None] / area[cols][None]).T.astype(np.float32)
        cast += c
    return cast


def exact_columns(emitters, points, normals, valid, rays, rng, samples=16, points_per_patch=16):
    """For each small emitter: (its patches (k,), exact F (P,k) of every patch to them, rays cast);
    see exact_light_columns."""
    P, M = valid.shape
    step = max(1, M // points_per_patch)
    pts, nrm, ok = points[:, ::step], normals[:, ::step], valid[:, ::step]
    row = np.broadcast_to(np.arange(P)[:, None], ok.shape)[ok]
    x, n = pts[ok], nrm[ok]
    count = np.maximum(np.bincount(row, minlength=P), 1)
    for em in emitters:
        cols = np.unique(em.patch)
        # (N,k), in chunks: the kernel's temporaries are (N,k,corners,3)
        step_k = max(1, (1 << 20) // max(1, len(em.polygons) * em.polygons.shape[1]))
        Fk = np.concatenate([em.form_factors(x[a:a + step_k], n[a:a + step_k]) for a in range(0, len(x), step_k)]) \
            if len(x) else em.form_factors(x, n)
        frac = np.zeros(len(x))
        live = np.flatnonzero(Fk.sum(axis=1) > 0)
        cast = 0
        if live.size:
            frac[live], _, cast = em.visible_fraction(x[live], n[live], x[live] + rays.eps * n[live], rays, rng,
                                                      samples, rays.eps)
        per_patch = np.zeros((len(x), len(cols)))
        np.add.at(per_patch.T, np.searchsorted(cols, em.patch), (Fk * frac[:, None]).T)
        exact = np.stack([np.bincount(row, weights=per_patch[:, c], minlength=P) for c in range(len(cols))], 1)
        exact /= count[:, None]
        yield cols, exact, cast


def _convex_hull(p):
    """Indices of the 2-D convex hull of points p (n,2), counter-clockwise (monotone chain)."""
    order = np.lexsort((p[:, 1], p[:, 0]))
    pts = p[order]
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = (np.abs(np.diff(pts, axis=0)) > 1e-12 * (np.ptp(p) + 1e-300)).any(axis=1)
    pts, order = pts[keep], order[keep]

    def half(idx):
        out = []
        for i in idx:              # a Python loop over hull candidates: a few hundred points at most
            while len(out) >= 2:
                a, b = pts[out[-2]], pts[out[-1]]
                if (b[0] - a[0]) * (pts[i][1] - a[1]) - (b[1] - a[1]) * (pts[i][0] - a[0]) <= 0:
                    out.pop()
                else:
                    break
            out.append(i)
        return out
    lower = half(range(len(pts)))
    upper = half(range(len(pts) - 1, -1, -1))
    return order[np.array(lower[:-1] + upper[:-1])]
