"""Final gather: the irradiance at any surface point, computed at the point from the solution.

The solve gives one radiosity per patch; what a user sees is a value per vertex corner or texel.
Gather.irradiance(points, normals) computes, at each point x with unit normal n (W/m^2 arriving at
the side n points to):
1. direct light from every light (lighting.light_irradiance): exact form factors and shadow rays
   to stratified samples, deterministic for a seed;
2. small emitting surfaces (lighting.bright_emitters) the same way: the exact form factor to each
   of their element sides times the visible fraction times that side's radiosity;
3. the sky and the light from all other surfaces, from `rays` stratified cosine-weighted rays: an
   escaping ray brings pi L_sky, a ray hitting an element side brings that side's radiosity;
4. near elements exactly: an element is *near* x when its centroid lies within NEAR_FACTOR of its
   diameters and its unoccluded form factor is NEAR_MIN_FF or more (smaller ones, half of the
   candidates in a finely tessellated room, together about 1% of the hemisphere, are left to the
   rays). Such an element subtends about 1/(2 pi NEAR_FACTOR^2) = 1/57 of the hemisphere or
   more, which 256 rays would see only about 4 times, an estimate that errs by about half its
   value (spatial.SphereIndex finds them all, whether rays hit them or not); instead the element
   contributes its exact point-to-polygon form factor times its visible
   fraction (NEAR_SAMPLES shadow rays per pass, ratio estimator, its variance in the adaptive
   error: a partly hidden element gets more where its samples disagree; elements wholly below the
   point's horizon are skipped) times its radiosity. The rays that hit
   neither a near element nor a small emitter estimate the rest: their mean value times the share
   of the hemisphere that 2. and 4. leave. This removes the noise of crevices, corners and contacts, where nearby surfaces
   fill much of the hemisphere, and a closed scene of uniform radiosity reads exactly that
   radiosity at every point.
Points on a face side (faces given) that touch another side face to face (contacts) see only that
side: they read the pocket's exact irradiance (contacts.pocket_irradiance), dark unless both emit.
A point lying on the front of another surface it touches at an angle (a sphere's pole on the floor)
has its rays into that surface's plane hit that surface at once. A point is *invalid* when more than half of its rays
reach the back of one-sided faces: it lies inside an object, and its value means nothing.
"""
import zlib
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from . import threads
from .clusters import side_normals
from .contacts import pocket_irradiance
from .formfactors.clustered import BURIED
from .formfactors.kernel import point_to_polygon
from .lighting import LUMINANCE, light_irradiance, shifted_pattern, visible_ratio
from .lights import Sky
from .sampling import clipped_quad_points, cosine_world, quad_split
from .spatial import SphereIndex
from .tracing import dot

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
#: points per batch at the first pass (batches run in threads: an object of a few hundred gather
#: points still uses every core; 1,024 until 2026-12-21 left the outdoor ground on one core)
BLOCK = 256
#: Adaptive gather: points whose estimated standard error exceeds this share of their irradiance
#: are gathered again with 4x the rays and light samples, up to MAX_RAYS. The estimate treats the
#: stratified samples as independent, so it overstates the error about 3 times: measured on the
#: tessellated Cornell box, per corner against Cycles, 1.5% at 256 rays (no refinement), 1.15% at
#: 0.05 (1,200 rays per corner on average), 0.96% at 0.02 (2,700 rays).
TARGET_ERROR = 0.05
MAX_RAYS = 4096


class Gather:
    """Gathers from a solution. side_radiosity (E,2,3): the radiosity leaving each element side;
    emitters: lighting.Emitter groups of small emitting element sides (their `sides` set)."""

    def __init__(self, scene, elements, rays, contacts, side_radiosity, lights, emitters,
                 gather_rays=256, light_samples=64, target_error=TARGET_ERROR, max_rays=MAX_RAYS, near=None):
        self.scene, self.elements, self.rays, self.contacts = scene, elements, rays, contacts
        self.side_radiosity = side_radiosity
        self.near_radiosity = near          # NearRadiosity, or None: near elements read side_radiosity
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
        c = elements.corners
        self.diameter = np.maximum(np.linalg.norm(c[:, 2] - c[:, 0], axis=1), np.linalg.norm(c[:, 3] - c[:, 1], axis=1))
        self.reach = np.linalg.norm(c - elements.centroid[:, None], axis=2).max(axis=1)   # centroid to corners
        self.split = quad_split(c)
        self.side_normal = side_normals(elements)
        # (2E,3) rows element * 2 + side, for np.take
        self._side_rows = np.ascontiguousarray(side_radiosity, dtype=np.float64).reshape(-1, 3)
        self._normal_rows = self.side_normal.reshape(-1, 3)
        self.near_index = SphereIndex(elements.centroid, NEAR_FACTOR * self.diameter)
        self.has_back = scene.two_sided[elements.face]
        self.rays_cast = 0

    def irradiance(self, points, normals, faces=None, seed=0, progress=None, workers=None, target_error=None,
                   rays=None):
        """(H (N,3) W/m^2, valid (N,) bool) at points (N,3) with unit normals (N,3). faces: (N,) face
        index of each point (-1 or None: a free point), which enables contact and side handling.

        Adaptive: every point first gets `gather_rays` rays and `light_samples` samples per soft
        light; where the standard error of the sampled parts (estimated from their sample
        variances) exceeds `target_error` of the point's irradiance, the point is gathered again
        with 4 times as many of both, up to `max_rays`. target_error: this call's target instead of
        the gatherer's (inf: one pass); rays: this call's first-pass rays instead of `gather_rays`
        (the light and near samples scale with them)."""
        x = np.ascontiguousarray(points, dtype=np.float64)
        n = np.asarray(normals, dtype=np.float64)
        n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        N = len(x)
        f = np.full(N, -1, dtype=np.int64) if faces is None else np.asarray(faces, dtype=np.int64)
        H = np.zeros((N, 3))
        valid = np.ones(N, dtype=bool)
        error = np.zeros(N)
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
                H[idx], valid[idx], error[idx], c = self._block(x[idx], n[idx], f[idx], rng, K)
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
        return H, valid

    # ------------------------------------------------------------------ one batch
    def _block(self, x, n, f, rng, K):
        """Gather at points (m,3) with K rays each: (H (m,3), valid (m,), relative standard error
        (m,) of the ray part, rays cast)."""
        sc, el = self.scene, self.elements
        m = len(x)
        on_face = f >= 0
        fn = sc.face_normal[np.maximum(f, 0)]
        side = np.where(on_face & (dot(n, fn) < 0), 1, 0)
        lift = np.where(on_face[:, None], np.where(side[:, None] == 1, -fn, fn), n)   # geometric side normal
        pf, ps = self.contacts.partner(x, f, side)
        touching = pf >= 0
        H = np.zeros((m, 3))
        if touching.any():
            t = touching
            H[t] = pocket_irradiance(sc, f[t], side[t], pf[t], ps[t])
        free = np.flatnonzero(~touching)
        valid = np.ones(m, dtype=bool)
        error = np.zeros(m)
        cast = 0
        if not free.size:
            return H, valid, error, cast
        xf, nf = x[free], n[free]
        o, off = self.rays.lift(xf, lift[free])                            # wedges lift less
        d = cosine_world(nf, K, rng)              # (q,K',3)
        K = d.shape[1]
        q = np.repeat(np.arange(free.size), K)
        oK = np.take(o, q, axis=0)                      # each ray's origin (np.repeat holds the GIL)
        he, hs, tt, hl = self.rays.first_hit(oK, d.reshape(-1, 3), np.take(off, q))
        cast += he.size
        e = np.maximum(he, 0)
        hit = (he >= 0) & ~hl
        emitter = hit & self.emitting_side[e, hs]
        hit &= ~emitter
        E2 = 2 * len(el)
        code, near_ff, te, ts = self._near_sides(xf, nf, lift[free], f[free])  # sorted (point, element, side)
        # a point lying on another surface it faces (a sphere's pole or a torus resting on the floor):
        # its rays into that surface's plane hit it at once (the origin, lifted along the point's own
        # face, may lie just behind it)
        tr = np.flatnonzero(te[q] >= 0)                             # rays of touching points
        into = np.zeros(len(q), dtype=bool)
        if tr.size:
            into[tr] = dot(d.reshape(-1, 3)[tr], self.side_normal[te[q[tr]], ts[q[tr]]]) < 0
        if into.any():
            he, hs, tt, hl = he.copy(), hs.copy(), tt.copy(), hl.copy()
            he[into], hs[into], tt[into], hl[into] = te[q[into]], ts[q[into]], 0.0, False
            e = np.maximum(he, 0)
            hit = (he >= 0) & ~hl
            emitter = hit & self.emitting_side[e, hs]
            hit &= ~emitter
        ray_code = q * E2 + e * 2 + hs
        pos = np.minimum(np.searchsorted(code, ray_code), max(len(code) - 1, 0))
        near = hit & (code[pos] == ray_code) if len(code) else np.zeros(len(q), dtype=bool)
        far = hit & ~near
        value = np.zeros((len(q), 3))                         # what each ray of the far part brings
        value[far] = np.take(self._side_rows, 2 * he[far] + hs[far], axis=0)
        if self.sky is not None:
            value[he < 0] = np.pi * self.sky
        counted = ~(near | emitter)
        lum = value @ LUMINANCE
        n_far = np.bincount(q[counted], minlength=free.size)
        s1 = np.bincount(q[counted], weights=lum[counted], minlength=free.size)
        s2 = np.bincount(q[counted], weights=lum[counted] ** 2, minlength=free.size)
        Hf = np.stack([np.bincount(q[counted], weights=value[counted, c], minlength=free.size) for c in range(3)],
                      1).astype(np.float64)
        Hf /= np.maximum(n_far, 1)[:, None]
        valid[free] = np.bincount(q[hl], minlength=free.size) <= BURIED * K
        # near elements: exact form factor x visible fraction x radiosity. The other rays estimate
        # the rest of the hemisphere: their mean times the share the near elements leave (a ratio
        # estimator, so a closed scene of uniform radiosity reads it exactly at every point)
        key = np.stack([code // E2, (code % E2) // 2, code % 2], axis=1)
        near_share = np.zeros(free.size)
        var_l = np.zeros(free.size)              # variance of the sampled parts (lights, near visibility)
        L = max(1, self.light_samples * K // self.gather_rays)    # light samples grow with the rays
        Hn = np.zeros((free.size, 3))
        if len(key):
            seen_B, c = self._near_radiosity(code, ray_code, near, oK, d.reshape(-1, 3), tt, he, hs, rng,
                                             MAX_READS * K // self.gather_rays)
            cast += c
            Hn, near_share, v, c = self._near(xf, nf, o, key, rng, max(1, NEAR_SAMPLES * K // self.gather_rays),
                                              seen_B, near_ff)
            var_l += v
            cast += c
        for em, values in self.emitters:
            Fk = em.form_factors(xf, nf)
            live = np.flatnonzero(Fk.sum(axis=1) > 0)
            if live.size:
                frac, fvar, c = em.visible_fraction(xf[live], nf[live], o[live], self.rays, rng, L,
                                                    self.rays.eps)
                cast += c
                h0 = Fk[live] @ values
                Hn[live] += h0 * frac[:, None]
                var_l[live] += fvar * (h0 @ LUMINANCE) ** 2
                near_share[live] += Fk[live].sum(axis=1) * frac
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
        lights, v, c = light_irradiance(xf, nf, o, self.lights, [], self.rays, rng, L)
        var_l += v
        cast += c
        H[free] = rest[:, None] * Hf + Hn + lights
        mean = s1 / np.maximum(n_far, 1)
        var = rest ** 2 * np.maximum(s2 / np.maximum(n_far, 1) - mean * mean, 0.0) / np.maximum(n_far, 1)
        total = H[free] @ LUMINANCE
        error[free] = np.where(total > 0, np.sqrt(var + var_l) / np.maximum(total, 1e-300), 0.0)
        return H, valid, error, cast

    def _near_sides(self, x, n=None, lift=None, faces=None):
        """Sorted codes point * 2E + element * 2 + side of the element sides near each point (the
        element's centroid within NEAR_FACTOR diameters) that face it, not edge-on, partly above its
        horizon (normals n), fill at least NEAR_MIN_FF of it, and are not small emitters; their form
        factors (None without n); and (N,) element (-1: none) and side of an opaque side each point touches: the point
        lies in its plane (within eps) and inside it, faces it (normal n against the side's), and is
        on another surface (`faces`: the point's face; `lift`: its geometric normal) that meets the
        side's plane at an angle (coplanar surfaces are contacts.py's)."""
        el = self.elements
        q, e = self.near_index.within(x)
        # rows by np.take: 2-3x faster than fancy indexing for (n,3) rows, and it threads better
        xq = np.take(x, q, axis=0)
        d = xq - np.take(el.centroid, e, axis=0)
        h = dot(d, np.take(el.normal, e, axis=0))
        s = np.where(h > 0, 0, 1)
        # a point in (or within eps of) an element's plane does not see it: it lies on it, or on
        # a surface touching it (contacts cover that, or the touched sides below)
        flat = np.abs(h) <= 0.5 * self.rays.eps
        ok = ~flat & ((h > 0) | self.has_back[e]) & ~self.emitting_side[e, s]
        F = None
        if n is not None and ok.any():
            # sides wholly below the point's horizon have a zero form factor (the neighbours on a
            # convex surface, the floor under a rug): nothing to gather, no visibility to sample
            k = np.flatnonzero(ok)
            xk, nk, ck = np.take(xq, k, axis=0), np.take(n, q[k], axis=0), np.take(el.corners, e[k], axis=0)
            top = np.einsum("nkj,nj->nk", ck - xk[:, None], nk).max(axis=1)
            # sides that fill less than NEAR_MIN_FF of the hemisphere are left to the rays (half
            # the near sides, 0.75% of the hemisphere on average in the furnished room). A bound
            # first: cos at the side = |h| / r, cos at the point <= top / r (its highest corner),
            # so F <= A |h| top / (pi r_min^4), r_min >= max(|x - c| - reach, |h|); it rules out a
            # third of the candidates there without their contour integral
            hk = np.abs(h[k])
            r_min = np.maximum(np.linalg.norm(np.take(d, k, axis=0), axis=1) - self.reach[e[k]], hk)
            bound = el.area[e[k]] * hk * top / (np.pi * np.maximum(r_min, 1e-300) ** 4)
            live = (top > 0) & (bound >= NEAR_MIN_FF)
            ok[k[~live]] = False
            k, xk, nk, ck = k[live], xk[live], nk[live], ck[live]
            F = self._form_factors(xk, nk, e[k], s[k], ck)
            ok[k[F < NEAR_MIN_FF]] = False
            F = F[F >= NEAR_MIN_FF]
        code = q[ok] * (2 * len(el)) + e[ok] * 2 + s[ok]
        order = np.argsort(code)
        code = code[order]
        F = None if F is None else F[order]
        te, ts = np.full(len(x), -1), np.zeros(len(x), dtype=np.int64)
        if n is None or not flat.any():
            return code, F, te, ts
        q, e = q[flat], e[flat]
        # a tangent contact: the point's normal against the front of the other surface. (The back of
        # a two-sided neighbour on the point's own smooth surface looks the same from its shared
        # vertex, so backs are never touched: a sphere resting on a flipped two-sided plane keeps
        # the plain rays.)
        own = (faces[q] >= 0) & (el.face[e] == faces[q])
        t = (~own & (dot(n[q], el.normal[e]) < -TOUCH_COS) & (np.abs(dot(lift[q], el.normal[e])) < 1 - 1e-7)
             & ~self.emitting_side[e, 0])
        q, e = q[t], e[t]
        s = np.zeros(len(q), dtype=np.int64)
        if len(q):
            corners, y = el.corners[e], x[q]
            edge = np.roll(corners, -1, axis=1) - corners
            w = np.einsum("nkj,nj->nk", np.cross(edge, y[:, None] - corners), el.normal[e])
            scale = np.linalg.norm(edge, axis=2).max(axis=1)
            inside = (w >= -1e-9 * scale[:, None] ** 2).all(axis=1)
            te[q[inside]], ts[q[inside]] = e[inside], s[inside]
        return code, F, te, ts

    def _form_factors(self, x, n, e, s, corners=None):
        """(m,) exact unoccluded form factors from points x (m,3), normals n to element sides (e, s);
        corners: the elements' corners (m,4,3) if already at hand (changed here)."""
        corners = self.elements.corners[e] if corners is None else corners
        back = s == 1
        corners[back] = corners[back][:, ::-1]
        return point_to_polygon(x, n, corners, self.side_normal[e, s])

    def _near(self, x, n, o, key, rng, samples, seen_B, F):
        """Exact form factor x visible fraction x radiosity of the near element sides `key` (m,3) =
        (point, element, side); seen_B: (mean radiosity (m,3), its variance (m,), measured (m,)) where
        the gather's rays saw each side (_near_radiosity); F: their unoccluded form factors (_near_sides').
        Returns (H (N,3), near share (N,), variance (N,) of its luminance from the sampling, rays cast)."""
        el = self.elements
        q, e, s = key[:, 0], key[:, 1], key[:, 2]
        pn = np.take(self._normal_rows, 2 * e + s, axis=0)
        xq, nq = np.take(x, q, axis=0), np.take(n, q, axis=0)
        y = clipped_quad_points(np.take(el.corners, e, axis=0), xq, nq, shifted_pattern(len(key), samples, rng),
                                self.split[e])
        ny = np.broadcast_to(pn[:, None], y.shape)
        frac, fvar, cast = visible_ratio(xq, nq, np.take(o, q, axis=0), y, ny, self.rays, self.rays.eps)
        seen = F * frac
        B = np.take(self._side_rows, 2 * e + s, axis=0)
        var_b = np.zeros(len(key))
        if seen_B is not None:      # the radiosity where the rays saw these sides (where measured)
            mean_B, var_mean, ok = seen_B
            B = np.where(ok[:, None], mean_B, B)
            var_b = np.where(ok, var_mean, 0.0)
        contrib = seen[:, None] * B
        H = np.stack([np.bincount(q, weights=contrib[:, c], minlength=len(x)) for c in range(3)], axis=1)
        var = np.bincount(q, weights=fvar * (F * (B @ LUMINANCE)) ** 2 + var_b * seen ** 2, minlength=len(x))
        return H, np.bincount(q, weights=seen, minlength=len(x)), var, cast

    def _near_radiosity(self, code, ray_code, near, o, d, t, he, hs, rng, reads=MAX_READS):
        """For each near side (sorted `code`), the mean radiosity at the points where the gather's
        rays hit it (NearRadiosity: the patch's value corrected by the direct light there), its
        variance as an estimate of the side's kernel-weighted radiosity (the rays are cosine-
        distributed, so their hit points sample the side as the form factor weighs it), and
        whether at least MIN_HITS rays measured it. Returns ((mean, variance, measured), rays)."""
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
        By, cast = self.near_radiosity.at(he[k], hs[k], y, rng)
        slot = np.searchsorted(code, ray_code[k])
        n = np.bincount(slot, minlength=len(code))
        s1 = np.stack([np.bincount(slot, weights=By[:, c], minlength=len(code)) for c in range(3)], axis=1)
        lum = By @ LUMINANCE
        s2 = np.bincount(slot, weights=lum * lum, minlength=len(code))
        mean = s1 / np.maximum(n, 1)[:, None]
        m_lum = mean @ LUMINANCE
        var = np.maximum(s2 / np.maximum(n, 1) - m_lum * m_lum, 0.0) / np.maximum(n, 1)
        return (mean, var, n >= MIN_HITS), cast



class NearRadiosity:
    """The radiosity across an element side, for the near field. Next to a crease or a contact the
    light changes within a patch (a floor beside a box is lit up to the box, part of its patch lies
    under it, and the box hides part of the sky from the floor at its foot); a corner there sees that
    floor at zero distance and must read it where it is (Gather._near_radiosity: at the points its
    rays hit). At such a point y of a side with reflectance rho:

        B(y) = B_patch + rho (D(y) - D_patch) + rho pi L_sky (V(y) - V_patch)

    D: the irradiance from lights and small emitters, computed at y (light_irradiance) and averaged
    over the patch in the solve (direct_patch (P,3)); V: the share of the sky seen, from `sky_rays`
    cosine rays at y and, for the patch, from its form-factor rays (patch_sky (P,), the escaped
    share). The light of the other surfaces stays the patch's: read at y from a few rays it would
    be too noisy where it is most of the light (a room's corner), and it changes slowly there."""

    def __init__(self, scene, elements, layout, side_radiosity, lights, emitters, direct_patch, rays, samples=4,
                 sky=None, patch_sky=None, sky_rays=0):
        self.scene, self.elements, self.layout = scene, elements, layout
        self.side_radiosity = side_radiosity
        self.lights, self.rays, self.samples = lights, rays, samples
        self.emitters = [em.merged()[0] for em in emitters]
        self.direct_patch = direct_patch
        self.sky, self.patch_sky = sky, patch_sky
        self.sky_rays = int(sky_rays) if sky is not None and patch_sky is not None else 0
        self.normal = side_normals(elements)

    def at(self, e, s, y, rng):
        """(radiosity (m,3) at the points y (m,3) of element sides (e, s) (m,), rays cast)."""
        if not (self.lights or self.emitters or self.sky_rays):
            return self.side_radiosity[e, s].copy(), 0
        n = self.normal[e, s]
        D, _, cast = light_irradiance(y, n, y + self.rays.eps * n, self.lights, self.emitters, self.rays,
                                      rng, self.samples)
        p = self.layout.side_patch[e, s]
        rho = self.scene.side_reflectance(self.elements.face[e], s)
        ok = p >= 0
        pp = np.maximum(p, 0)
        change = D - np.where(ok[:, None], self.direct_patch[pp], 0.0)
        if self.sky_rays:
            V, c = self._sky_share(y, n, rng)
            cast += c
            change += (np.pi * (V - np.where(ok, self.patch_sky[pp], 0.0)))[:, None] * self.sky[None]
        return np.maximum(self.side_radiosity[e, s] + rho * change, 0.0), cast

    def _sky_share(self, y, n, rng):
        """((m,) share of `sky_rays` cosine rays at surface points y (normals n) that escape, rays
        cast). Origins as the gather's (ElementRays.lift: wedges lift less; settle_crossed: rays from
        a floor point at a wall's foot may start behind the wall). Rays reaching the back of
        one-sided faces are left out."""
        m = len(y)
        o, off = self.rays.lift(y, n)
        d = cosine_world(n, self.sky_rays, rng)
        q = np.repeat(np.arange(m), d.shape[1])
        d = d.reshape(-1, 3)
        oq, offq = np.take(o, q, axis=0), np.take(off, q)
        he, hs, _, hl = self.rays.first_hit(oq, d, offq)
        cast = len(q) + self.rays.settle_crossed(y, n, q, oq, d, offq, he, hs, hl)
        counted = np.bincount(q[~hl], minlength=m)
        out = np.bincount(q[(he < 0) & ~hl], minlength=m)
        return out / np.maximum(counted, 1), cast
