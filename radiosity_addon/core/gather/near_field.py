"""The final gather's near field: the element sides close to a surface point, taken exactly instead
of from the gather's rays (gather.final, item 4 of its docstring).

Conventions. Lengths in metres, radiosity and irradiance in W/m^2. A side is (element e, side s):
s = 0 the front (the element's normal), 1 the back. Sides near point i of a batch of points are
named by the code i * 2E + e * 2 + s (E elements), so sorted codes group them by point. A form
factor here is the exact unoccluded point-to-polygon form factor from a point with unit normal n to
a side: the cosine-weighted share of the point's hemisphere the side fills (dimensionless, 0..1).
"""
import numpy as np

from ..formfactors.kernel import point_to_polygon
from ..light.visibility import visible_ratio
from ..rays.spatial import SphereIndex
from ..util.arrays import dot
from ..util.colour import LUMINANCE
from ..util.sampling import clipped_quad_points, quad_split, shifted_pattern


class NearField:
    """Which element sides are near a point (sides), their exact form factors (form_factors) and
    the light they bring (light).

    elements: the Elements; rays: their ElementRays (eps: the ray-origin offset, m); side_normal
    (E,2,3): each side's unit normal; side_rows (2E,3): the radiosity leaving each side, row e * 2 + s;
    emitting_side (E,2) bool: the small emitters' sides (the gather takes them on their own);
    has_back (E,) bool: the element's face is two-sided. factor: a side is a candidate when its
    element's centroid lies within `factor` of its diameters of the point; min_ff: candidates with a
    smaller form factor are left to the rays; touch_cos: a point in an element's plane touches its
    front when its normal is at least this close to the opposite of the front's."""

    def __init__(self, elements, rays, side_normal, side_rows, emitting_side, has_back, factor, min_ff, touch_cos):
        self.elements, self.rays = elements, rays
        self.side_normal, self.side_rows = side_normal, side_rows
        self.normal_rows = side_normal.reshape(-1, 3)      # (2E,3) rows element * 2 + side, for np.take
        self.emitting_side, self.has_back = emitting_side, has_back
        self.min_ff, self.touch_cos = min_ff, touch_cos
        c = elements.corners
        self.diameter = np.maximum(np.linalg.norm(c[:, 2] - c[:, 0], axis=1), np.linalg.norm(c[:, 3] - c[:, 1], axis=1))
        self.reach = np.linalg.norm(c - elements.centroid[:, None], axis=2).max(axis=1)   # centroid to corners
        self.split = quad_split(c)
        self.index = SphereIndex(elements.centroid, factor * self.diameter)

    # ------------------------------------------------------------------ which sides are near
    def sides(self, x, n=None, lift=None, faces=None):
        """Sorted codes of the element sides near each point x (N,3) (the element's centroid within
        `factor` diameters) that face it, not edge-on, partly above its horizon (normals n), fill at
        least min_ff of it, and are not small emitters; their form factors (None without n); and (N,)
        element (-1: none) and side of an opaque side each point touches (touched)."""
        el = self.elements
        q, e = self.index.within(x)
        # rows by np.take: 2-3x faster than fancy indexing for (n,3) rows, and it threads better
        xq = np.take(x, q, axis=0)
        d = xq - np.take(el.centroid, e, axis=0)
        h = dot(d, np.take(el.normal, e, axis=0))          # height over the element's plane (m)
        s = np.where(h > 0, 0, 1)
        # a point in (or within eps of) an element's plane does not see it: it lies on it, or on
        # a surface touching it (contacts cover that, or the touched sides below)
        flat = np.abs(h) <= 0.5 * self.rays.eps
        ok = ~flat & ((h > 0) | self.has_back[e]) & ~self.emitting_side[e, s]
        F = None
        if n is not None and ok.any():
            F = self._large_enough(ok, q, e, s, xq, d, h, n)
        code = q[ok] * (2 * len(el)) + e[ok] * 2 + s[ok]
        order = np.argsort(code)
        code = code[order]
        F = None if F is None else F[order]
        te, ts = np.full(len(x), -1), np.zeros(len(x), dtype=np.int64)
        if n is None or not flat.any():
            return code, F, te, ts
        self._touched(x, n, lift, faces, q[flat], e[flat], te, ts)
        return code, F, te, ts

    def _large_enough(self, ok, q, e, s, xq, d, h, n):
        """Form factors of the candidates `ok` (point q, element e, side s; xq the point, d its offset
        from the centroid, h its height over the plane) that fill at least min_ff of the point's
        hemisphere, in candidate order; the others are cleared from `ok` (in place)."""
        el = self.elements
        # sides wholly below the point's horizon have a zero form factor (the neighbours on a
        # convex surface, the floor under a rug): nothing to gather, no visibility to sample
        k = np.flatnonzero(ok)
        xk, nk, ck = np.take(xq, k, axis=0), np.take(n, q[k], axis=0), np.take(el.corners, e[k], axis=0)
        top = np.einsum("nkj,nj->nk", ck - xk[:, None], nk).max(axis=1)
        # sides that fill less than min_ff of the hemisphere are left to the rays (half the near
        # sides, 0.75% of the hemisphere on average in the furnished room). A bound first: cos at
        # the side = |h| / r, cos at the point <= top / r (its highest corner), so
        # F <= A |h| top / (pi r_min^4), r_min >= max(|x - c| - reach, |h|); it rules out a third
        # of the candidates there without their contour integral
        hk = np.abs(h[k])
        r_min = np.maximum(np.linalg.norm(np.take(d, k, axis=0), axis=1) - self.reach[e[k]], hk)
        bound = el.area[e[k]] * hk * top / (np.pi * np.maximum(r_min, 1e-300) ** 4)
        live = (top > 0) & (bound >= self.min_ff)
        ok[k[~live]] = False
        k, xk, nk, ck = k[live], xk[live], nk[live], ck[live]
        F = self.form_factors(xk, nk, e[k], s[k], ck)
        ok[k[F < self.min_ff]] = False
        return F[F >= self.min_ff]

    def _touched(self, x, n, lift, faces, q, e, te, ts):
        """Fill te, ts (N,) (in place) with the opaque side each point touches, among the elements e
        in whose plane the points q lie: the point lies inside the side, faces it (normal n against
        the side's), and is on another surface (`faces`: the point's face; `lift`: its geometric
        normal) that meets the side's plane at an angle (coplanar surfaces are contacts')."""
        el = self.elements
        # a tangent contact: the point's normal against the front of the other surface. (The back of
        # a two-sided neighbour on the point's own smooth surface looks the same from its shared
        # vertex, so backs are never touched: a sphere resting on a flipped two-sided plane keeps
        # the plain rays.)
        own = (faces[q] >= 0) & (el.face[e] == faces[q])
        t = (~own & (dot(n[q], el.normal[e]) < -self.touch_cos) & (np.abs(dot(lift[q], el.normal[e])) < 1 - 1e-7)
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

    # ------------------------------------------------------------------ what they bring
    def form_factors(self, x, n, e, s, corners=None):
        """(m,) exact unoccluded form factors from points x (m,3), normals n to element sides (e, s);
        corners: the elements' corners (m,4,3) if already at hand (changed here)."""
        corners = self.elements.corners[e] if corners is None else corners
        back = s == 1
        corners[back] = corners[back][:, ::-1]
        return point_to_polygon(x, n, corners, self.side_normal[e, s])

    def light(self, x, n, o, key, rng, samples, seen_B, F):
        """Exact form factor x visible fraction x radiosity of the near element sides `key` (m,3) =
        (point, element, side) of points x (N,3) with normals n and ray origins o (N,3); `samples`
        visibility samples per side (a shifted pattern from rng). seen_B: (mean radiosity (m,3), its
        variance (m,), measured (m,)) where the gather's rays saw each side (Gather._near_radiosity),
        or None; F: their unoccluded form factors (sides). Returns (H (N,3) W/m^2, near share (N,) of
        the hemisphere, variance (N,) of its luminance from the sampling, rays cast)."""
        el = self.elements
        q, e, s = key[:, 0], key[:, 1], key[:, 2]
        pn = np.take(self.normal_rows, 2 * e + s, axis=0)
        xq, nq = np.take(x, q, axis=0), np.take(n, q, axis=0)
        y = clipped_quad_points(np.take(el.corners, e, axis=0), xq, nq, shifted_pattern(len(key), samples, rng),
                                self.split[e])
        ny = np.broadcast_to(pn[:, None], y.shape)
        frac, fvar, cast = visible_ratio(xq, nq, np.take(o, q, axis=0), y, ny, self.rays, self.rays.eps)
        seen = F * frac
        B = np.take(self.side_rows, 2 * e + s, axis=0)
        var_b = np.zeros(len(key))
        if seen_B is not None:      # the radiosity where the rays saw these sides (where measured)
            mean_B, var_mean, ok = seen_B
            B = np.where(ok[:, None], mean_B, B)
            var_b = np.where(ok, var_mean, 0.0)
        contrib = seen[:, None] * B
        H = np.stack([np.bincount(q, weights=contrib[:, c], minlength=len(x)) for c in range(3)], axis=1)
        var = np.bincount(q, weights=fvar * (F * (B @ LUMINANCE)) ** 2 + var_b * seen ** 2, minlength=len(x))
        return H, np.bincount(q, weights=seen, minlength=len(x)), var, cast
