"""Final gather: the irradiance at any surface point, computed at the point from the solution.

The solve gives one radiosity per patch; what a user sees is a value per vertex corner or texel.
Gather.irradiance(points, normals) computes, at each point x with unit normal n (W/m^2 arriving at
the side n points to):
1. direct light from every light (light.estimators.light_irradiance): exact form factors and shadow rays
   to stratified samples, deterministic for a seed;
2. small emitting surfaces (light.selection.bright_emitters) the same way: the exact form factor to each
   of their element sides times the visible fraction times that side's radiosity;
3. the sky and the light from all other surfaces, from `rays` stratified cosine-weighted rays: an
   escaping ray brings pi L_sky, a ray hitting an element side brings that side's radiosity;
4. near elements exactly (gather.near_field): an element is *near* x when its centroid lies within NEAR_FACTOR of its
   diameters and its unoccluded form factor is NEAR_MIN_FF or more (smaller ones, half of the
   candidates in a finely tessellated room, together about 1% of the hemisphere, are left to the
   rays). Such an element subtends about 1/(2 pi NEAR_FACTOR^2) = 1/57 of the hemisphere or
   more, which 256 rays would see only about 4 times, an estimate that errs by about half its
   value (rays.spatial.SphereIndex finds them all, whether rays hit them or not); instead the element
   contributes its exact point-to-polygon form factor times its visible
   fraction (NEAR_SAMPLES shadow rays per pass, ratio estimator, its variance in the adaptive
   error: a partly hidden element gets more where its samples disagree; elements wholly below the
   point's horizon are skipped) times its radiosity. The rays that hit
   neither a near element nor a small emitter estimate the rest: their mean value times the share
   of the hemisphere that 2. and 4. leave. This removes the noise of crevices, corners and contacts, where nearby surfaces
   fill much of the hemisphere, and a closed scene of uniform radiosity reads exactly that
   radiosity at every point.
Points on a face side (faces given) that touch another side face to face (contacts) see only that
side: they read the pocket's exact irradiance (scene.contacts.pocket_irradiance), dark unless both emit.
A point lying on the front of another surface it touches at an angle (a sphere's pole on the floor)
has its rays into that surface's plane hit that surface at once. A point is *invalid* when more than half of its rays
reach the back of one-sided faces: it lies inside an object, and its value means nothing.
"""
import zlib
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from typing import NamedTuple

from ..discretize.patchset import side_normals
from ..formfactors.clustered import BURIED
from ..light.estimators import light_irradiance
from ..light.sources import Sky
from ..scene.contacts import pocket_irradiance
from ..util import threads
from ..util.arrays import dot
from ..util.colour import LUMINANCE
from ..util.sampling import behind_directions, cosine_world
from .near_field import NearField

NEAR_FACTOR = 3.0
NEAR_SAMPLES = 2
#: near sides with a smaller unoccluded form factor are left to the rays (they fill too little of
#: the hemisphere for the rays' noise on them to matter)
NEAR_MIN_FF = 1e-3
#: a near side read by at least this many gather rays takes its radiosity where they hit it
#: (NearRadiosity): the surfaces next to a crease or a contact, which fill much of the hemisphere
MIN_HITS = 4
#: a point lying on an element's plane touches its front if its normal is this close to the opposite
#: of the front's (a tangent contact: a sphere's pole, the bottom ring of a torus on the floor)
TOUCH_COS = 0.99
#: near-side reads per side at the first pass (MAX_READS x rays / gather_rays at a refined pass)
MAX_READS = 8
#: a near side read where the rays hit it also has the sky and the other surfaces read there
#: (NearRadiosity's hemisphere rays) when at least this share of the point's rays hit it: the sides
#: that fill much of the hemisphere (the walls at a crease, the floor under a resting ball); on
#: smaller ones the change of that light across the side hardly moves the point's value
WIDE_SHARE = 0.05
#: points per batch at the first pass (batches run in threads: an object of a few hundred gather
#: points still uses every core)
BLOCK = 256
#: Adaptive gather: points whose estimated standard error exceeds this share of their irradiance
#: are gathered again with 4x the rays and light samples, up to MAX_RAYS. The estimate treats the
#: stratified samples as independent, so it overstates the error about 3 times: measured on the
#: tessellated Cornell box, per corner against Cycles, 1.5% at 256 rays (no refinement), 1.15% at
#: 0.05 (1,200 rays per corner on average), 0.96% at 0.02 (2,700 rays).
TARGET_ERROR = 0.05
MAX_RAYS = 4096
#: rays per point for the light behind a tilted triangle (Gather.light_behind): that part is at most
#: half the hemisphere and mostly a few percent of it, so its noise is a small share of the point's
BEHIND_RAYS = 128


class GatherRays(NamedTuple):
    """The gather rays of a batch of points, K per point, point by point: ray r leaves point q[r]
    from origin[r] (m) along the unit direction d[r] and first hits element e[r] (-1: it escaped) on
    side s[r] (0 front, 1 back) at distance t[r] (m); lost[r]: it reached the back of a one-sided
    face."""
    q: np.ndarray
    origin: np.ndarray
    d: np.ndarray
    e: np.ndarray
    s: np.ndarray
    t: np.ndarray
    lost: np.ndarray
    K: int


class Gather:
    """Gathers from a solution. side_radiosity (E,2,3): the radiosity leaving each element side;
    emitters: light.emitters.Emitter groups of small emitting element sides (their `sides` set).
    irradiance() runs batches of points (_block) in threads; a batch's stages: the points' sides
    and contacts, the rays (_trace, then _into_touched and _kinds below), the mean of the far rays
    and the sky (_far_mean), the near field (_near_light, gather.near_field), the small emitters
    (_emitter_light), the lights, and the error estimate (_relative_error)."""

    def __init__(self, scene, elements, rays, contacts, side_radiosity, lights, emitters,
                 gather_rays=256, light_samples=64, target_error=TARGET_ERROR, max_rays=MAX_RAYS, near=None,
                 ray_variance=None, reflected=None):
        self.scene, self.elements, self.rays, self.contacts = scene, elements, rays, contacts
        self.side_radiosity = side_radiosity
        self.near_radiosity = near          # NearRadiosity, or None: near elements read side_radiosity
        # (F,2) the least variance the error estimate assumes for one far ray on each face side, or None
        self.ray_variance = ray_variance
        self.lights = [l for l in lights if not isinstance(l, Sky)]
        sky = [l for l in lights if isinstance(l, Sky)]
        self.sky = sky[0].radiance if sky else None
        # each emitter as one convex polygon where it tiles one (a tessellated lamp), with its sides'
        # mean radiosity: the same form factor for a fraction of the work
        self.emitters = [em.merged(side_radiosity[em.sides[:, 0], em.sides[:, 1]]) for em in emitters]
        self.emitting_side = np.zeros((len(elements), 2), dtype=bool)
        for em, _ in self.emitters:
            self.emitting_side[em.sides[:, 0], em.sides[:, 1]] = True
        self.gather_rays, self.light_samples = int(gather_rays), int(light_samples)
        self.target_error, self.max_rays = float(target_error), int(max_rays)
        self.side_normal = side_normals(elements)
        # (2E,3) rows element * 2 + side, for np.take
        self._side_rows = np.ascontiguousarray(side_radiosity, dtype=np.float64).reshape(-1, 3)
        # (2E,3) what light_behind's rays bring: each side's reflected light (reflected (E,2,3), the
        # radiosity less the emission), or its radiosity
        self._reflected_rows = (self._side_rows if reflected is None
                                else np.ascontiguousarray(reflected, dtype=np.float64).reshape(-1, 3))
        self.near_field = NearField(elements, rays, self.side_normal, self._side_rows, self.emitting_side,
                                    scene.two_sided[elements.face], factor=NEAR_FACTOR, min_ff=NEAR_MIN_FF,
                                    touch_cos=TOUCH_COS)
        self.rays_cast = 0

    def irradiance(self, points, normals, faces=None, seed=0, progress=None, workers=None, target_error=None,
                   rays=None, return_details=False):
        """(H (N,3) W/m^2, valid (N,) bool) at points (N,3) with unit normals (N,3). faces: (N,) face
        index of each point (-1 or None: a free point), which enables contact and side handling.

        Adaptive: every point first gets `gather_rays` rays and `light_samples` samples per soft
        light; where the standard error of the sampled parts (estimated from their sample
        variances) exceeds `target_error` of the point's irradiance, the point is gathered again
        with 4 times as many of both, up to `max_rays`. target_error: this call's target instead of
        the gatherer's (inf: one pass); rays: this call's first-pass rays instead of `gather_rays`
        (the light and near samples scale with them). return_details: return (H, valid, scale,
        error): scale (N,) m, the harmonic mean distance to what each point's gather rays hit
        (escaped rays count as infinitely far; 0 for a point touching another face, inf where every
        ray escaped: Ward's R, the distance over which the point's indirect light can change much),
        error (N,) the estimated standard error of H relative to it (as the adaptive passes use it:
        about 3 times the true one; 0 where H is exact)."""
        x = np.ascontiguousarray(points, dtype=np.float64)
        n = np.asarray(normals, dtype=np.float64)
        n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        N = len(x)
        f = np.full(N, -1, dtype=np.int64) if faces is None else np.asarray(faces, dtype=np.int64)
        H = np.zeros((N, 3))
        valid = np.ones(N, dtype=bool)
        error = np.zeros(N)
        scale = np.zeros(N)
        todo, K, level = np.arange(N), int(rays or self.gather_rays), 0
        counts = []
        workers = workers or threads.workers()
        while todo.size:
            block = max(16, BLOCK * self.gather_rays // K)
            blocks = [(b, todo[s:s + block]) for b, s in enumerate(range(0, todo.size, block))]

            def run(job, K=K, level=level):
                b, idx = job
                # streams keyed by the points themselves: the same points give the same values in any
                # call, and different batches never repeat one another's noise
                rng = np.random.default_rng([seed, 17, level, zlib.crc32(x[idx].tobytes())])
                H[idx], valid[idx], error[idx], scale[idx], c = self._block(x[idx], n[idx], f[idx], rng, K)
                counts.append(c)
                return idx.size

            done = 0
            with ThreadPoolExecutor(max_workers=workers) as pool:
                for k in pool.map(run, blocks):
                    done += k
                    if progress is not None:
                        progress(done / max(todo.size, 1), "final gather" + (f" (refining {todo.size} points)"
                                                                            if level else ""))
            K, level = 4 * K, level + 1
            if K > self.max_rays:
                break
            todo = todo[error[todo] > (self.target_error if target_error is None else target_error)]
        self.rays_cast += int(sum(counts))
        return (H, valid, scale, error) if return_details else (H, valid)

    def light_behind(self, points, normals, planes, faces=None, seed=0, rays=BEHIND_RAYS):
        """(N,3) W/m^2: the part of irradiance() at points (N,3) (unit normals (N,3), faces (N,) or
        None) that arrives from behind unit planes (N,3) (planes . normals >= 0): what Cycles' diffuse
        surface leaves out where a smooth shading normal is tilted from its triangle's (it takes light
        only from directions in front of both; a tilt theta leaves out a share (1 - cos theta) / 2 of
        the cosine-weighted hemisphere, 10% at 37 degrees). `rays` rays per point, cosine-distributed
        in that part (util.sampling.behind_directions): each brings the light the side it hits
        reflects (the gatherer's `reflected`) or pi L_sky where it escapes, nothing where it is lost.
        Emission and the lamps are left in: Cycles samples lamps and emitting surfaces as lights and
        keeps much of their light there (a smooth ball in a furnace, where 5-10% of the hemisphere
        lies behind: Cycles 2.3% under the furnace value, this 1.5%, 3.1% with the emission taken
        away too). 0 for points touching another face face to face (they read the pocket)."""
        x = np.ascontiguousarray(points, dtype=np.float64)
        n = np.asarray(normals, dtype=np.float64)
        g = np.asarray(planes, dtype=np.float64)
        f = np.full(len(x), -1, dtype=np.int64) if faces is None else np.asarray(faces, dtype=np.int64)

        def run(a, b):
            rng = np.random.default_rng([seed, 29, zlib.crc32(x[a:b].tobytes())])
            return self._behind(x[a:b], n[a:b], g[a:b], f[a:b], rng, rays)
        parts = threads.chunk_map(run, len(x), min_chunk=1024)
        self.rays_cast += len(x) * rays
        return np.concatenate(parts) if parts else np.zeros((0, 3))

    def _behind(self, x, n, g, f, rng, K):
        side, lift = self._point_sides(n, f)
        pf, _ = self.contacts.partner(x, f, side)
        d, share = behind_directions(n, g, K, rng)
        o, off = self.rays.lift(x, lift)
        q = np.repeat(np.arange(len(x)), K)
        he, hs, _, hl = self.rays.first_hit(np.take(o, q, axis=0), d.reshape(-1, 3), np.take(off, q))
        value = np.zeros((len(q), 3))
        hit = (he >= 0) & ~hl
        value[hit] = np.take(self._reflected_rows, 2 * he[hit] + hs[hit], axis=0)
        if self.sky is not None:
            value[he < 0] = np.pi * self.sky
        H = value.reshape(len(x), K, 3).mean(axis=1) * share[:, None]
        H[pf >= 0] = 0.0
        return H

    # ------------------------------------------------------------------ one batch
    def _block(self, x, n, f, rng, K):
        """Gather at points (m,3) with K rays each: (H (m,3), valid (m,), relative standard error
        (m,) of the ray part, distance scale (m,) m (irradiance(return_details)), rays cast). A point
        touching another face face to face reads the pocket's irradiance; the others gather
        (_gather_free)."""
        m = len(x)
        side, lift = self._point_sides(n, f)
        pf, ps = self.contacts.partner(x, f, side)
        touching = pf >= 0
        H = np.zeros((m, 3))
        if touching.any():
            t = touching
            H[t] = pocket_irradiance(self.scene, f[t], side[t], pf[t], ps[t])
        free = np.flatnonzero(~touching)
        valid = np.ones(m, dtype=bool)
        error, scale = np.zeros(m), np.zeros(m)
        if not free.size:
            return H, valid, error, scale, 0
        floor = None
        if self.ray_variance is not None:
            floor = np.where(f >= 0, self.ray_variance[np.maximum(f, 0), side], 0.0)[free]
        H[free], valid[free], error[free], scale[free], cast = self._gather_free(x[free], n[free], f[free],
                                                                                 lift[free], floor, rng, K)
        return H, valid, error, scale, cast

    def _point_sides(self, n, f):
        """For points with unit normals n (m,3) on faces f (m,) (-1: a free point): the side of its
        face each lies on (0 front, 1 back: the side n points to) and its geometric normal (m,3)
        (its face's normal on that side; n for a free point)."""
        on_face = f >= 0
        fn = self.scene.face_normal[np.maximum(f, 0)]
        side = np.where(on_face & (dot(n, fn) < 0), 1, 0)
        lift = np.where(on_face[:, None], np.where(side[:, None] == 1, -fn, fn), n)   # geometric side normal
        return side, lift

    def _gather_free(self, x, n, f, lift, floor, rng, K):
        """Gather at points (m,3) that touch no face face to face (faces f, geometric normals lift),
        K rays each: (H (m,3), valid (m,), relative standard error (m,), distance scale (m,), rays
        cast). floor (m,) or None: the least variance of one far ray (Result._ray_variance). The random
        stream is drawn in this order: ray directions, near-side reads, near visibility, small
        emitters, lights."""
        o, rays = self._trace(x, n, lift, rng, K)
        K = rays.K
        code, near_ff, te, ts = self.near_field.sides(x, n, lift, f)     # sorted (point, element, side)
        rays = _into_touched(rays, te, ts, self.side_normal)
        ray_code, near, emitter, far = _kinds(rays, code, self.emitting_side)
        Hf, n_far, s1, s2 = _far_mean(rays, far, ~(near | emitter), len(x), self._side_rows, self.sky)
        valid = np.bincount(rays.q[rays.lost], minlength=len(x)) <= BURIED * K
        L = max(1, self.light_samples * K // self.gather_rays)    # light samples grow with the rays
        Hn, near_share, var_l, cast_near = self._near_light(x, n, o, rays, code, near_ff, ray_code, near, rng)
        cast_emitters = self._emitter_light(x, n, o, rng, L, Hn, near_share, var_l)
        rest = _rest_of_hemisphere(Hn, near_share, Hf, n_far)
        lights, v, cast_lights = light_irradiance(x, n, o, self.lights, [], self.rays, rng, L)
        var_l += v
        H = rest[:, None] * Hf + Hn + lights
        cast = rays.e.size + cast_near + cast_emitters + cast_lights
        return (H, valid, _relative_error(H, rest, n_far, s1, s2, var_l, floor), _harmonic_distance(rays, len(x)),
                cast)

    def _trace(self, x, n, lift, rng, K):
        """Lifted origins (m,3) of points x (m,3) (normals n, geometric normals lift) and their
        GatherRays: K stratified cosine-weighted directions each (rounded to the pattern's count),
        traced to their first hits."""
        o, off = self.rays.lift(x, lift)                            # wedges lift less
        d = cosine_world(n, K, rng)              # (q,K',3)
        K = d.shape[1]
        q = np.repeat(np.arange(len(x)), K)
        oK = np.take(o, q, axis=0)                      # each ray's origin (np.repeat holds the GIL)
        d = d.reshape(-1, 3)
        he, hs, tt, hl = self.rays.first_hit(oK, d, np.take(off, q))
        return o, GatherRays(q, oK, d, he, hs, tt, hl, K)

    def _near_light(self, x, n, o, rays, code, near_ff, ray_code, near, rng):
        """The near sides' light at points x (m,3): exact form factor x visible fraction x radiosity
        (NearField.light), the radiosity read where the rays hit a side (_near_radiosity). The
        other rays estimate the rest of the hemisphere: their mean times the share the near sides
        leave (a ratio estimator, so a closed scene of uniform radiosity reads it exactly at every
        point). Returns (H (m,3), near share (m,), variance (m,) of the sampled parts, rays cast)."""
        E2 = 2 * len(self.elements)
        key = np.stack([code // E2, (code % E2) // 2, code % 2], axis=1)
        near_share = np.zeros(len(x))
        var_l = np.zeros(len(x))              # variance of the sampled parts (lights, near visibility)
        Hn = np.zeros((len(x), 3))
        cast = 0
        if len(key):
            K = rays.K
            seen_B, c = self._near_radiosity(code, ray_code, near, rays.origin, rays.d, rays.t, rays.e, rays.s, rng,
                                             MAX_READS * K // self.gather_rays, K)
            cast += c
            Hn, near_share, v, c = self.near_field.light(x, n, o, key, rng,
                                                         max(1, NEAR_SAMPLES * K // self.gather_rays), seen_B, near_ff)
            var_l += v
            cast += c
        return Hn, near_share, var_l, cast

    def _emitter_light(self, x, n, o, rng, L, Hn, near_share, var_l):
        """Add the small emitters' light (exact form factor x visible fraction from L samples x
        radiosity) to Hn (m,3), their share to near_share (m,) and its sampling variance to var_l
        (m,), in place. Returns the rays cast."""
        cast = 0
        for em, values in self.emitters:
            Fk = em.form_factors(x, n)
            live = np.flatnonzero(Fk.sum(axis=1) > 0)
            if live.size:
                frac, fvar, c = em.visible_fraction(x[live], n[live], o[live], self.rays, rng, L, self.rays.eps)
                cast += c
                h0 = Fk[live] @ values
                Hn[live] += h0 * frac[:, None]
                var_l[live] += fvar * (h0 @ LUMINANCE) ** 2
                near_share[live] += Fk[live].sum(axis=1) * frac
        return cast

    def _near_radiosity(self, code, ray_code, near, o, d, t, he, hs, rng, reads, K):
        """For each near side (sorted `code`), the mean radiosity at the points where the gather's
        rays hit it (NearRadiosity: the patch's value corrected by the direct light there), its
        variance as an estimate of the side's kernel-weighted radiosity (the rays are cosine-
        distributed, so their hit points sample the side as the form factor weighs it), and
        whether at least MIN_HITS rays measured it. The hemisphere at a hit point (the sky and the
        other surfaces it sees) is read only on sides that at least WIDE_SHARE of the point's K rays
        hit. Returns ((mean, variance, measured), rays)."""
        if self.near_radiosity is None or not near.any():
            return None, 0
        k = np.flatnonzero(near)
        slot = np.searchsorted(code, ray_code[k])
        hits = np.bincount(slot, minlength=len(code))
        # only sides that enough rays saw, and at most `reads` of their rays (in random order; the
        # reads grow with the rays, so a refined point also reads a side's light more finely)
        k = k[hits[slot] >= MIN_HITS]
        if not k.size:
            return None, 0
        k = k[rng.permutation(k.size)]
        slot = np.searchsorted(code, ray_code[k])
        order = np.argsort(slot, kind="stable")
        k, slot = k[order], slot[order]
        rank = np.arange(k.size) - np.searchsorted(slot, slot)
        k = k[rank < max(int(reads), 1)]
        y = o[k] + t[k, None] * d[k]
        slot = np.searchsorted(code, ray_code[k])
        wide = hits[slot] >= WIDE_SHARE * K
        By, cast = self.near_radiosity.at(he[k], hs[k], y, rng, wide)
        n = np.bincount(slot, minlength=len(code))
        s1 = np.stack([np.bincount(slot, weights=By[:, c], minlength=len(code)) for c in range(3)], axis=1)
        lum = By @ LUMINANCE
        s2 = np.bincount(slot, weights=lum * lum, minlength=len(code))
        mean = s1 / np.maximum(n, 1)[:, None]
        m_lum = mean @ LUMINANCE
        var = np.maximum(s2 / np.maximum(n, 1) - m_lum * m_lum, 0.0) / np.maximum(n, 1)
        return (mean, var, n >= MIN_HITS), cast


def _harmonic_distance(rays, m):
    """(m,) m: K over the sum of 1/t of each point's rays that hit a surface (Ward's harmonic mean
    distance R; escaped and lost rays add nothing, so inf where none hit)."""
    hit = (rays.e >= 0) & ~rays.lost
    inv = np.bincount(rays.q[hit], weights=1.0 / np.maximum(rays.t[hit], 1e-12), minlength=m)
    with np.errstate(divide="ignore"):
        return np.where(inv > 0, rays.K / np.maximum(inv, 1e-300), np.inf)


def _into_touched(rays, te, ts, side_normal):
    """The GatherRays with those of a point lying on another surface it faces (te, ts: the element
    and side it touches, NearField.sides; a sphere's pole or a torus resting on the floor) that go
    into that surface's plane (side_normal (E,2,3)) hitting it at once, at distance 0 (the origin,
    lifted along the point's own face, may lie just behind it)."""
    q = rays.q
    tr = np.flatnonzero(te[q] >= 0)                             # rays of touching points
    into = np.zeros(len(q), dtype=bool)
    if tr.size:
        into[tr] = dot(rays.d[tr], side_normal[te[q[tr]], ts[q[tr]]]) < 0
    if not into.any():
        return rays
    he, hs, tt, hl = rays.e.copy(), rays.s.copy(), rays.t.copy(), rays.lost.copy()
    he[into], hs[into], tt[into], hl[into] = te[q[into]], ts[q[into]], 0.0, False
    return rays._replace(e=he, s=hs, t=tt, lost=hl)


def _kinds(rays, code, emitting_side):
    """What each ray hit: (ray_code (R,) the code of the side it hit (point * 2E + element * 2 +
    side), near (R,): a near side (in the sorted `code`), emitter (R,): a small emitter's side,
    far (R,): any other side). Escaped and lost rays are none of the three. emitting_side (E,2):
    the small emitters' sides."""
    e = np.maximum(rays.e, 0)
    hit = (rays.e >= 0) & ~rays.lost
    emitter = hit & emitting_side[e, rays.s]
    hit &= ~emitter
    ray_code = rays.q * (2 * len(emitting_side)) + e * 2 + rays.s
    pos = np.minimum(np.searchsorted(code, ray_code), max(len(code) - 1, 0))
    near = hit & (code[pos] == ray_code) if len(code) else np.zeros(len(rays.q), dtype=bool)
    return ray_code, near, emitter, hit & ~near


def _far_mean(rays, far, counted, m, side_rows, sky):
    """The mean over each point's `counted` rays (those that hit neither a near side nor a small
    emitter) of what they bring: a far side's radiosity, pi L_sky for an escaped ray, 0 for a
    lost one. Returns (mean (m,3) W/m^2, rays counted (m,), sum (m,) and sum of squares (m,)
    of their luminance). side_rows (2E,3): each side's radiosity, row element * 2 + side; sky: L_sky
    (3,) W/(m^2 sr), or None."""
    q = rays.q
    value = np.zeros((len(q), 3))                         # what each ray of the far part brings
    value[far] = np.take(side_rows, 2 * rays.e[far] + rays.s[far], axis=0)
    if sky is not None:
        value[rays.e < 0] = np.pi * sky
    lum = value @ LUMINANCE
    n_far = np.bincount(q[counted], minlength=m)
    s1 = np.bincount(q[counted], weights=lum[counted], minlength=m)
    s2 = np.bincount(q[counted], weights=lum[counted] ** 2, minlength=m)
    Hf = np.stack([np.bincount(q[counted], weights=value[counted, c], minlength=m) for c in range(3)],
                  1).astype(np.float64)
    Hf /= np.maximum(n_far, 1)[:, None]
    return Hf, n_far, s1, s2


def _rest_of_hemisphere(Hn, near_share, Hf, n_far):
    """The share (m,) of each point's hemisphere that the near sides and small emitters (Hn (m,3),
    near_share (m,)) leave to the far rays' mean Hf (m,3); Hn, near_share and Hf are adjusted in
    place where the exact shares overlap or every ray hit a near side."""
    # near sides that hide one another (intersecting meshes, thin slivers the visibility samples
    # miss) can add up to more than the whole hemisphere: scale them back to it
    over = near_share > 1.0
    if over.any():
        Hn[over] /= near_share[over][:, None]
        near_share[over] = 1.0
    rest = np.maximum(0.0, 1.0 - near_share)
    # every ray hit a near side but their exact share leaves some of the hemisphere over (the
    # visibility samples saw less of them than the rays did): that rest looks like them
    none = (n_far == 0) & (near_share > 0)
    if none.any():
        Hf[none] = Hn[none] / near_share[none][:, None]
    return rest


def _relative_error(H, rest, n_far, s1, s2, var_l, floor=None):
    """(m,) estimated standard error of the irradiance H (m,3) relative to it (luminance): the far
    rays' sample variance (from n_far rays' luminance sums s1, s2; at least `floor` (m,) per ray,
    the solve's prediction) scaled by their share `rest`, plus the variance var_l of the sampled
    parts (lights, near visibility); 0 where H is dark, inf where it is dark but the floor is not."""
    mean = s1 / np.maximum(n_far, 1)
    per_ray = np.maximum(s2 / np.maximum(n_far, 1) - mean * mean, 0.0)
    if floor is not None:
        per_ray = np.maximum(per_ray, floor)
    var = rest ** 2 * per_ray / np.maximum(n_far, 1)
    total = H @ LUMINANCE
    # dark, though the floor says light may arrive (every ray missed a small bright surface): unknown
    unknown = (total <= 0) & (var > 0) if floor is not None else np.zeros(len(total), dtype=bool)
    return np.where(total > 0, np.sqrt(var + var_l) / np.maximum(total, 1e-300), np.where(unknown, np.inf, 0.0))
