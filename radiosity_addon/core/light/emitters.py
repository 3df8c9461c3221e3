"""Emitter: convex emitting polygons (an AreaLight, or a small emitting surface of the scene) sampled
like a light: exact unoccluded form factors to its polygons (Lambert's contour integral) and
area-uniform points for its shadow rays."""
from dataclasses import dataclass

import numpy as np

from ..formfactors.kernel import point_to_polygon
from ..scene.geometry import convex_hull
from ..util.sampling import shifted_pattern, tangent_frames
from .visibility import visible_ratio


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
        hull = convex_hull(uv)
        hull_area = 0.5 * abs(np.sum(uv[hull, 0] * np.roll(uv[hull, 1], -1) - np.roll(uv[hull, 0], -1) * uv[hull, 1]))
        if abs(hull_area - self.area) > 1e-6 * self.area:
            return self, values
        w = self.polygon_areas()
        mean = (values * w[:, None]).sum(axis=0) / w.sum()
        corners = P[hull]
        if np.cross(corners[1] - corners[0], corners[2] - corners[0]) @ n0 < 0:
            corners = corners[::-1]
        em = Emitter(corners[None], n0[None], ((self.exitance * w[:, None]).sum(axis=0) / w.sum())[None],
                     sides=self.sides)
        return em, mean[None]

    def planes(self, limit=None):
        """The emitter split by plane: one Emitter per set of polygons with one normal and one plane
        (within 1e-9 and 1e-7 of its extent), in order of first appearance, each keeping its
        sides and patches. A box-shaped lamp gives six, each of which merged() can make one
        polygon; its visible fraction is then sampled per plane (a point sees a box's faces with
        different form factors, so one pattern over the whole area would weigh them wrongly).
        None if there are more than `limit` planes (a curved mesh: nothing is built)."""
        if len(self.polygons) <= 1:
            return [self]
        span = max(float(np.ptp(self.polygons.reshape(-1, 3), axis=0).max()), 1e-300)
        offset = np.einsum("kj,kj->k", self.polygons[:, 0], self.normals)
        keys = np.column_stack([np.round(self.normals * 1e9), np.round(offset / span * 1e7)]).astype(np.int64)
        _, first, group = np.unique(keys, axis=0, return_index=True, return_inverse=True)
        group = np.asarray(group).reshape(-1)
        if limit is not None and len(first) > limit:
            return None
        if len(first) == 1:
            return [self]
        out = []
        for g in np.argsort(first):
            k = group == g
            out.append(Emitter(self.polygons[k], self.normals[k], self.exitance[k],
                               sides=None if self.sides is None else self.sides[k],
                               patch=None if self.patch is None else self.patch[k]))
        return out

    def polygon_areas(self):
        """(k,) m^2 of each polygon."""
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
