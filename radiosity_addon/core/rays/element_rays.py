"""Rays against the elements: which element side a ray reaches first.

One triangle set holds every element once; the side a ray reaches follows from its direction (a ray
travelling against the element's normal reaches the front, side 0). Reaching the back (side 1) of a
one-sided face counts as *lost*: that side neither reflects nor emits.

Every query starts its rays eps (Scene.ray_epsilon) along their direction: a surface that passes
through the origin itself (a wall's foot lies on the floor, a floor vertex on a box's side) is not
hit at distance 0 by rays leaving it, as it would be with Embree's ray start at 0.

Origins are lifted off their surface by eps along its normal (lift()), or less where another surface
lies closer than that: in the wedge where a torus or a sphere rests on the floor, a point 0.1 mm
above the floor lifted by a full eps would start its rays under the floor, and they would escape
through it (in a furnace the bottom patches of a cylinder lying on the floor read up to 36% dark,
the floor beside a lying torus 1.3%). A form-factor ray that still escapes or is lost is checked
along its start path (crossed()): at a crease it may have started behind the other surface.

A one-sided face may be modelled back to back with a copy of itself (same corners, reversed): a
sheet with two sides. The two copies are hit at the same distance, so a ray would reach either at
random, often the back of the wrong one; a ray that reaches the back of such a face is given to the
front of its twin instead.
"""
from typing import NamedTuple

import numpy as np

from ..util.arrays import dot, row_ids
from .backends import make_tracer

#: a wedge point's lift, as a share of the distance to the surface over it (see lift())
WEDGE_SHARE = 0.8
#: the lift is probed from this share of eps above the point (clear of the point's own face); no
#: lift is shorter
PROBE_START = 0.05
#: a surface over the point counts as a wedge when its normal is at least this close to the point's
#: (a surface along the normal, a wall beside a floor point at its foot, is a crease: eps stays)
WEDGE_COS = 0.2


class Hit(NamedTuple):
    """First hits of rays (N,): the element reached (-1: none), its side (0 front, 1 back), the
    distance (inf when nothing is hit) and whether the ray was lost (it reached the back of a
    one-sided face)."""
    element: np.ndarray
    side: np.ndarray
    distance: np.ndarray
    lost: np.ndarray


class ElementRays:
    """Ray queries over `elements` of `scene`. eps: the scene's ray-origin offset (metres)."""

    def __init__(self, scene, elements, backend="auto"):
        tris, self.owner = elements.triangles()
        self.tracer = make_tracer(tris, backend)
        self.name = self.tracer.name
        self.normal = elements.normal
        self.two_sided = scene.two_sided[elements.face]
        self.eps = scene.ray_epsilon
        self.elements = elements
        self.face_twin = twins(scene)

    @property
    def rays_cast(self):
        return self.tracer.rays_cast

    def lift(self, points, normals):
        """Ray origins for surface points (N,3) with unit normals (N,3): (origins (N,3), offset (N,)).
        A point is lifted by eps along its normal and its rays start a further eps along their
        direction (first_hit's `offset`), so its rays start at most 2 eps from it. Where another surface
        lies within that along the normal (a wedge: a point under a resting torus, or on its underside
        just above the floor), both distances shrink to WEDGE_SHARE c a / (1 + a), c the distance to
        that surface and a the cosine between the normals: every ray then starts in front of that
        surface's plane, whatever its direction; no shorter than PROBE_START eps (a point closer than
        that touches the surface: contacts and the gather's touching sides handle it). A surface
        along the normal (cosine below WEDGE_COS) is a crease, not a wedge: eps stays."""
        x = np.asarray(points, dtype=np.float64)
        n = np.asarray(normals, dtype=np.float64)
        offset = np.full(len(x), float(self.eps))
        if not len(x):
            return x.copy(), offset
        start = PROBE_START * self.eps
        prim, t = self.tracer.intersect(x + start * n, n, np.full(len(x), 2.0 * self.eps - start))
        a = np.abs(dot(n, self.normal[self.owner[np.maximum(prim, 0)]]))
        near = np.flatnonzero((prim >= 0) & (a >= WEDGE_COS))
        if near.size:
            c, a = start + t[near], a[near]
            offset[near] = np.clip(WEDGE_SHARE * c * a / (1.0 + a), start, self.eps)
        return x + offset[:, None] * n, offset

    def crossed(self, points, normals, starts):
        """For surface points (N,3) (normals (N,3)) and where their rays start (N,3): (element or -1,
        side) of the first surface the path between them crosses. A point within 2 eps of another
        surface at an angle (a wall point at the floor) starts its rays towards that surface behind
        it; such a ray in fact reaches that surface at once, on the side facing the point."""
        x0 = points + PROBE_START * self.eps * normals
        d = starts - x0
        dist = np.sqrt(dot(d, d))
        e = np.full(len(points), -1, dtype=np.int64)
        side = np.zeros(len(points), dtype=np.int64)
        ok = np.flatnonzero(dist > 0)
        if ok.size:
            u = d[ok] / dist[ok, None]
            prim, _ = self.tracer.intersect(x0[ok], u, dist[ok])
            hit = prim >= 0
            k = ok[hit]
            e[k] = self.owner[prim[hit]]
            side[k] = (dot(u[hit], self.normal[e[k]]) > 0).astype(np.int64)
        return e, side

    def settle_crossed(self, points, normals, ray_point, origins, directions, offsets, he, hs, lost):
        """Apply crossed() to first_hit's answers (he, hs, lost, changed in place) for rays from
        surface points (N,3) (normals (N,3)); ray_point (R,): the point of each ray; origins,
        directions (R,3) and offsets (R,): how each ray started. A ray that escaped or was lost from a
        point within 2 eps of another surface at an angle (a wall's foot on the floor) may have started
        behind that surface: it reaches that surface at once (in a closed room it would have escaped).
        Returns the rays cast."""
        k = np.flatnonzero((he < 0) | lost)
        if not k.size:
            return 0
        p = ray_point[k]
        ce, cs = self.crossed(points[p], normals[p], origins[k] + offsets[k, None] * directions[k])
        c = ce >= 0
        k, ce, cs = k[c], ce[c], cs[c]
        he[k], hs[k] = ce, cs
        lost[k] = (cs == 1) & ~self.two_sided[ce]
        return len(p)

    def first_hit(self, origins, directions, offset=None):
        """The Hit of each ray (N,3): element or -1, side 0/1, distance (inf when nothing is hit),
        lost (the ray reached the back of a one-sided face). offset: (N,) start offset along each
        direction (default eps; lift()'s for lifted origins)."""
        off = np.full(len(origins), float(self.eps)) if offset is None else np.asarray(offset, dtype=np.float64)
        prim, t = self.tracer.intersect(origins + off[:, None] * directions, directions)
        t = t + off
        hit = prim >= 0
        e = np.where(hit, self.owner[np.maximum(prim, 0)], -1)
        side = (dot(directions, np.take(self.normal, np.maximum(e, 0), axis=0)) > 0).astype(np.int64)
        lost = hit & (side == 1) & ~self.two_sided[np.maximum(e, 0)]
        if lost.any():
            k = np.flatnonzero(lost)
            twin = self.face_twin[self.elements.face[e[k]]]
            k, twin = k[twin >= 0], twin[twin >= 0]
            if k.size:
                e[k] = element_at(self.elements, origins[k] + t[k, None] * directions[k], twin)
                side[k] = 0
                lost[k] = False
        return Hit(e, side, t, lost)

    def visible(self, origins, targets):
        """(N,) 1.0 where the segment origin -> target is free, else 0.0 (both ends already lifted)."""
        d = targets - origins
        dist = np.sqrt(dot(d, d))
        ok = dist > 0
        out = np.zeros(len(origins))
        if ok.any():
            dd = d[ok] / dist[ok, None]
            reach = dist[ok] * (1 - 1e-6) - self.eps
            far = reach > 0
            free = np.ones(int(ok.sum()), dtype=bool)
            if far.any():
                free[far] = ~self.tracer.occluded(origins[ok][far] + self.eps * dd[far], dd[far], reach[far])
            out[ok] = free
        return out

    def unblocked(self, origins, directions, tfar=None):
        """(N,) 1.0 where nothing is hit along the unit directions within tfar (default: infinity)."""
        if tfar is None:
            tfar = np.full(len(origins), np.inf)
        if not len(origins):
            return np.zeros(0)
        reach = tfar - self.eps
        out = np.ones(len(origins))
        far = reach > 0
        if far.any():
            out[far] = ~self.tracer.occluded(origins[far] + self.eps * directions[far], directions[far], reach[far])
        return out


def twins(scene):
    """(F,) index of the face with the same corners and the opposite normal (a one-sided face's
    back-to-back copy), or -1."""
    tol = 1e-6 * scene.scale
    nf = scene.n_faces
    out = np.full(nf, -1, dtype=np.int64)
    r = np.round(scene.vertices / tol).astype(np.int64)
    position = row_ids(r[:, 0], r[:, 1], r[:, 2])                 # vertices at one place share an id
    sizes = np.fromiter((len(f) for f in scene.faces), dtype=np.int64, count=nf)
    key = np.zeros(nf, dtype=np.int64)
    base = 0
    for k in np.unique(sizes):                                     # faces with the same corner set
        fs = np.flatnonzero(sizes == k)
        corners = np.sort(position[np.array([scene.faces[f] for f in fs], dtype=np.int64)], axis=1)
        ids = row_ids(*corners.T)
        key[fs] = base + ids
        base += int(ids.max()) + 1
    order = np.argsort(key, kind="stable")
    _, first, count = np.unique(key[order], return_index=True, return_counts=True)
    pair = first[count == 2]
    a, b = order[pair], order[pair + 1]
    ok = ~scene.two_sided[a] & ~scene.two_sided[b] & (np.einsum("ij,ij->i", scene.face_normal[a],
                                                                  scene.face_normal[b]) < -0.999)
    out[a[ok]], out[b[ok]] = b[ok], a[ok]
    return out


def element_at(elements, points, faces):
    """The element of each face (N,) that contains each point (the nearest by centroid if none
    does, e.g. on an edge)."""
    lo, hi = elements.face_first[faces], elements.face_first[faces + 1]
    rep = hi - lo
    q = np.repeat(np.arange(len(points)), rep)
    e = np.repeat(lo, rep) + np.arange(rep.sum()) - np.repeat(np.cumsum(rep) - rep, rep)
    c = elements.corners[e]
    x = points[q]
    edge = np.roll(c, -1, axis=1) - c
    s = np.einsum("nkj,nj->nk", np.cross(edge, x[:, None] - c), elements.normal[e])
    scale = np.linalg.norm(edge, axis=2).max(axis=1)
    inside = (s >= -1e-9 * scale[:, None] ** 2).all(axis=1)
    d2 = ((elements.centroid[e] - x) ** 2).sum(axis=1) - np.where(inside, np.inf, 0.0)
    order = np.lexsort((d2, q))
    first = np.searchsorted(q[order], np.arange(len(points)))
    return e[order[first]]
