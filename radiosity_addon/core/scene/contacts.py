"""Contacts: face sides that touch face to face.

A table leg standing on the floor, a cylinder's cap on the ground, a column's top against the
ceiling: two face sides lie in one plane (within `tol` metres), face each other (opposite normals)
and overlap. Two faces with the same corners are taken as one sheet modelled back to back (its two
sides), not as a contact: at zero distance the two cases look the same. A point of such an overlap sees nothing but the other side, at zero distance, which
sees only it: a closed pocket with an exact solution (pocket_irradiance). No ray may start from
such a point (a ray lifted off the surface would start behind the other face and leak through it). Rays cannot find such
pairs (the two faces are hit at the same distance), so they are found geometrically: sides are
grouped by plane, hashed on a 2-D grid in that plane, and candidate triangle pairs are clipped
against each other (Sutherland-Hodgman); overlaps of positive area become contact pieces.

Contacts.partner(points, faces, sides) -> (partner face, partner side) per point, -1 where the
point touches nothing. covered_sides(elements, contacts, e, s) -> (m,) bool: which of the element
sides (e, s) a contact covers.
"""
import numpy as np

from ..util.arrays import row_ids
from .geometry import plane_basis

#: Normals count as opposite when their dot product is below -(1 - NORMAL_TOL) (about 1.4 mrad).
NORMAL_TOL = 1e-6
#: Overlaps smaller than this fraction of the smaller triangle are edge contacts, not face contacts.
MIN_OVERLAP = 1e-6
#: At most this many grid insertions when hashing sides in their planes (the cell grows instead).
MAX_INSERTIONS = 4_000_000


def _cross2(ax, ay, bx, by):
    return ax * by - ay * bx


def clip_polygons(subject, count, clip):
    """Clip convex polygons subject (n,K,2) (first count[i] vertices valid) by the triangles clip
    (n,3,2), both in one 2-D frame; clip triangles may have either orientation.
    Returns (polygons (n,K+3,2), counts)."""
    n, K = subject.shape[:2]
    cap = K + 3
    poly = np.zeros((n, cap, 2))
    poly[:, :K] = subject
    cnt = count.copy()
    orient = np.sign(_cross2(clip[:, 1, 0] - clip[:, 0, 0], clip[:, 1, 1] - clip[:, 0, 1],
                             clip[:, 2, 0] - clip[:, 0, 0], clip[:, 2, 1] - clip[:, 0, 1]))
    rows = np.arange(n)
    for k in range(3):
        a, b = clip[:, k], clip[:, (k + 1) % 3]
        ex, ey = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]

        def side(p):
            return orient[:, None] * _cross2(ex[:, None], ey[:, None], p[..., 0] - a[:, None, 0],
                                             p[..., 1] - a[:, None, 1])
        s = side(poly)                                            # (n,cap) >= 0 inside
        out = np.zeros_like(poly)
        w = np.zeros(n, dtype=np.int64)
        for i in range(cap - 1):
            live = i < cnt
            j = np.where(i + 1 < cnt, i + 1, 0)
            pi, pj = poly[rows, i], poly[rows, j]
            si, sj = s[rows, i], s[rows, j]
            keep = live & (si >= 0)
            out[rows[keep], w[keep]] = pi[keep]
            w += keep
            cross = live & ((si >= 0) != (sj >= 0))
            t = np.where(cross, si / np.where(cross, si - sj, 1.0), 0.0)
            x = pi + t[:, None] * (pj - pi)
            out[rows[cross], w[cross]] = x[cross]
            w += cross
        poly, cnt = out, np.minimum(w, cap)
    return poly, cnt


def polygon_area(poly, count):
    """Signed shoelace area of padded polygons (n,K,2)."""
    K = poly.shape[1]
    idx = np.arange(K)
    nxt = np.where(idx[None] + 1 < count[:, None], idx[None] + 1, 0)
    live = idx[None] < count[:, None]
    p, q = poly, np.take_along_axis(poly, nxt[..., None].repeat(2, axis=2), axis=1)
    return 0.5 * np.where(live, _cross2(p[..., 0], p[..., 1], q[..., 0], q[..., 1]), 0.0).sum(axis=1)


def _pairs_in_runs(run_a, run_b):
    """All index pairs (i, j) with run_a[i] == run_b[j]."""
    oa, ob = np.argsort(run_a, kind="stable"), np.argsort(run_b, kind="stable")
    ra, rb = run_a[oa], run_b[ob]
    lo = np.searchsorted(rb, ra, side="left")
    hi = np.searchsorted(rb, ra, side="right")
    rep = hi - lo
    total = int(rep.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    i = np.repeat(oa, rep)
    off = np.arange(total) - np.repeat(np.cumsum(rep) - rep, rep)
    j = ob[np.repeat(lo, rep) + off]
    return i, j


class Contacts:
    """Contact pieces between the sides of `scene`'s faces; see the module docstring.

    tol: largest gap (metres) that still counts as touching."""

    def __init__(self, scene, tol):
        self.scene, self.tol = scene, float(tol)
        F = scene.n_faces
        two = np.flatnonzero(scene.two_sided)
        sf = np.concatenate([np.arange(F), two])
        ss = np.concatenate([np.zeros(F, dtype=np.int64), np.ones(len(two), dtype=np.int64)])
        self._t, self._b = plane_basis(scene.face_normal)           # per face, for 2-D queries
        pieces = self._find(sf, ss)
        self.face, self.side, self.partner_face, self.partner_side, self.poly, self.count = pieces
        order = np.lexsort((self.side, self.face))
        for name in ("face", "side", "partner_face", "partner_side", "poly", "count"):
            setattr(self, name, getattr(self, name)[order])
        key = self.face * 2 + self.side
        self._first = np.searchsorted(key, np.arange(2 * F + 1))
        self._box = _accept_boxes(self.poly, self.count, self.tol)

    def __len__(self):
        return len(self.face)

    @property
    def touching_faces(self):
        return np.unique(self.face)

    # ------------------------------------------------------------------ finding the pieces
    def _find(self, sf, ss):
        sc = self.scene
        tol = self.tol
        n = sc.face_normal[sf] * np.where(ss == 1, -1.0, 1.0)[:, None]
        self._tables = tables = _face_tables(sc)
        centre, lo, hi = _face_boxes(sc, tables)
        d = np.einsum("ij,ij->i", n, centre[sf])
        ax = np.abs(n).argmax(axis=1)
        sgn = np.sign(n[np.arange(len(n)), ax])
        cn, cd, orient = n * sgn[:, None], d * sgn, sgn > 0
        nkey = np.round(cn * 64).astype(np.int64)
        # 2-D grid in the canonical plane of each side
        t, b = plane_basis(cn)
        ext = np.maximum((hi - lo)[sf].max(axis=1), 1e-12)
        cell = 4.0 * float(np.median(ext))
        while True:
            u0 = np.minimum.reduce([np.einsum("ij,ij->i", c, t) for c in _box_corners(lo[sf], hi[sf])])
            u1 = np.maximum.reduce([np.einsum("ij,ij->i", c, t) for c in _box_corners(lo[sf], hi[sf])])
            v0 = np.minimum.reduce([np.einsum("ij,ij->i", c, b) for c in _box_corners(lo[sf], hi[sf])])
            v1 = np.maximum.reduce([np.einsum("ij,ij->i", c, b) for c in _box_corners(lo[sf], hi[sf])])
            cu0, cu1 = np.floor(u0 / cell).astype(np.int64), np.floor(u1 / cell).astype(np.int64)
            cv0, cv1 = np.floor(v0 / cell).astype(np.int64), np.floor(v1 / cell).astype(np.int64)
            nu, nv = cu1 - cu0 + 1, cv1 - cv0 + 1
            if (nu * nv).sum() <= MAX_INSERTIONS:
                break
            cell *= 2.0
        found = []
        for shift in (0.0, 0.5):                      # bins of 2 tol at two offsets: any pair within
            dkey = np.floor(cd / (2 * tol) + shift).astype(np.int64)     # tol shares one of them
            group = row_ids(nkey[:, 0], nkey[:, 1], nkey[:, 2], dkey)
            counts = np.bincount(group)
            has_a = np.bincount(group[orient], minlength=len(counts)) > 0
            has_b = np.bincount(group[~orient], minlength=len(counts)) > 0
            both = has_a & has_b
            live = both[group]
            if not live.any():
                continue
            idx = np.flatnonzero(live)
            rep = (nu * nv)[idx]
            owner = np.repeat(idx, rep)
            k = np.arange(len(owner)) - np.repeat(np.cumsum(rep) - rep, rep)
            gu = cu0[owner] + k // nv[owner]
            gv = cv0[owner] + k % nv[owner]
            run = row_ids(group[owner], gu, gv)
            a_sel, b_sel = orient[owner], ~orient[owner]
            i, j = _pairs_in_runs(run[a_sel], run[b_sel])
            found.append(np.column_stack([owner[a_sel][i], owner[b_sel][j]]))
        if not found:
            return _empty()
        pairs = np.concatenate(found)
        width = int(pairs[:, 1].max()) + 1
        key = np.unique(pairs[:, 0] * width + pairs[:, 1])
        pairs = np.column_stack([key // width, key % width])
        a, b = pairs[:, 0], pairs[:, 1]
        fa, fb = sf[a], sf[b]
        ok = ((fa != fb) & (np.abs(cd[a] - cd[b]) <= tol) & (np.einsum("ij,ij->i", n[a], n[b]) < -(1 - NORMAL_TOL))
              & (lo[fa] <= hi[fb] + tol).all(axis=1) & (lo[fb] <= hi[fa] + tol).all(axis=1))
        a, b = a[ok], b[ok]
        twin = _same_polygons(sc, sf[a], sf[b], tol, tables)
        a, b = a[~twin], b[~twin]
        if not len(a):
            return _empty()
        return self._overlaps(sf[a], ss[a], sf[b], ss[b])

    def _overlaps(self, fa, sa, fb, sb):
        """Clip every triangle pair of the candidate face pairs; pieces in both directions."""
        sc = self.scene
        flat, first, n_tri = _flat_triangles(sc)
        na, nb = n_tri[fa], n_tri[fb]
        pair = np.repeat(np.arange(len(fa)), na * nb)
        k = np.arange(len(pair)) - np.repeat(np.cumsum(na * nb) - na * nb, na * nb)
        ka, kb = k // nb[pair], k % nb[pair]
        ta = flat[first[fa[pair]] + ka].reshape(-1, 3)
        tb = flat[first[fb[pair]] + kb].reshape(-1, 3)
        A, B = sc.vertices[ta], sc.vertices[tb]                        # (n,3,3)
        f = fa[pair]
        t, b = self._t[f], self._b[f]

        def proj(P, axis):                       # (n,3) coordinates along axis (n,3)
            return P[..., 0] * axis[:, None, 0] + P[..., 1] * axis[:, None, 1] + P[..., 2] * axis[:, None, 2]

        def overlap(p, q):                       # the two triangles' extents overlap along one axis
            lo = np.maximum(np.minimum(np.minimum(p[:, 0], p[:, 1]), p[:, 2]),
                            np.minimum(np.minimum(q[:, 0], q[:, 1]), q[:, 2]))
            hi = np.minimum(np.maximum(np.maximum(p[:, 0], p[:, 1]), p[:, 2]),
                            np.maximum(np.maximum(q[:, 0], q[:, 1]), q[:, 2]))
            return hi - lo > 0
        ua, ub, va, vb = proj(A, t), proj(B, t), proj(A, b), proj(B, b)
        # only triangles whose boxes overlap can overlap by an area (most candidates do not)
        box = np.flatnonzero(overlap(ua, ub) & overlap(va, vb))
        if not box.size:
            return _empty()
        pa, pb = np.stack([ua[box], va[box]], axis=2), np.stack([ub[box], vb[box]], axis=2)
        pair, f = pair[box], f[box]
        poly, cnt = clip_polygons(pb, np.full(len(pb), 3), pa)
        area = np.abs(polygon_area(poly, cnt))
        ref = np.minimum(np.abs(polygon_area(pa, np.full(len(pa), 3))), np.abs(polygon_area(pb, np.full(len(pb), 3))))
        keep = (cnt >= 3) & (area > MIN_OVERLAP * ref)
        if not keep.any():
            return _empty()
        poly, cnt, pair, f = poly[keep], cnt[keep], pair[keep], f[keep]
        # 3-D corners of each piece on face a's plane, then the same piece in face b's frame
        first_vertex = self._tables[3]
        offset = np.einsum("ij,ij->i", sc.vertices[first_vertex[f]], sc.face_normal[f])
        P3 = (poly[..., :1] * self._t[f][:, None] + poly[..., 1:] * self._b[f][:, None]
              + offset[:, None, None] * sc.face_normal[f][:, None])
        g = fb[pair]
        pg = np.stack([np.einsum("nkj,nj->nk", P3, self._t[g]), np.einsum("nkj,nj->nk", P3, self._b[g])], axis=2)
        return (np.concatenate([f, g]), np.concatenate([sa[pair], sb[pair]]),
                np.concatenate([g, f]), np.concatenate([sb[pair], sa[pair]]),
                np.concatenate([_ccw(poly, cnt), _ccw(pg, cnt)]), np.concatenate([cnt, cnt]))

    # ------------------------------------------------------------------ queries
    def partner(self, points, faces, sides):
        """(partner face, partner side) of points (N,3) lying on (faces, sides); -1 where none."""
        N = len(points)
        pe = np.full(N, -1, dtype=np.int64)
        ps = np.full(N, -1, dtype=np.int64)
        if not len(self) or N == 0:
            return pe, ps
        faces = np.asarray(faces)
        known = faces >= 0
        key = np.where(known, faces * 2 + np.asarray(sides), 0)
        lo, hi = self._first[key], self._first[key + 1]
        rep = np.where(known, hi - lo, 0)
        if rep.sum() == 0:
            return pe, ps
        q = np.repeat(np.arange(N), rep)
        piece = np.repeat(lo, rep) + np.arange(rep.sum()) - np.repeat(np.cumsum(rep) - rep, rep)
        f = faces[q]
        pq = np.take(points, q, axis=0)
        u = np.einsum("ij,ij->i", pq, np.take(self._t, f, axis=0))
        v = np.einsum("ij,ij->i", pq, np.take(self._b, f, axis=0))
        # a box test first (most points on a face with pieces lie in none of them)
        box = np.take(self._box, piece, axis=0)
        k = np.flatnonzero((u >= box[:, 0]) & (u <= box[:, 1]) & (v >= box[:, 2]) & (v <= box[:, 3]))
        inside = np.zeros(len(q), dtype=bool)
        inside[k] = _inside_convex(self.poly[piece[k]], self.count[piece[k]], u[k], v[k], self.tol)
        q, piece = q[inside], piece[inside]
        q, first = np.unique(q, return_index=True)
        piece = piece[first]
        pe[q] = self.partner_face[piece]
        ps[q] = self.partner_side[piece]
        return pe, ps


#: covered_sides tests an element's corners this share of the way towards its centroid
COVER_INSET = 0.01
#: covered_sides queries at most about this many (point, contact piece) pairs at once (a floor under
#: a rug has thousands of pieces per face: all its elements at once would take tens of GB)
COVER_PAIRS = 1 << 21


def covered_sides(elements, contacts, e, s):
    """(m,) bool for the element sides (e (m,), s (m,)): wholly in contact (their centroid and their
    corners, moved COVER_INSET towards it, lie in contact pieces: a neon tube's back on the wall, the
    floor under a standing box). Another surface covers such a side: no ray can reach it, and one
    that reports it (the two surfaces are hit at the same distance) has met the partner. Points are
    queried in chunks of about COVER_PAIRS (point, piece) pairs."""
    e, s = np.asarray(e, dtype=np.int64), np.asarray(s, dtype=np.int64)
    out = np.zeros(len(e), dtype=bool)
    if not len(contacts) or not len(e):
        return out
    face = elements.face[e]
    key = face * 2 + s
    pieces = contacts._first[key + 1] - contacts._first[key]
    todo = np.flatnonzero(pieces > 0)                   # sides whose face side has contact pieces
    if not todo.size:
        return out
    k = 5                                                   # the centroid and four corners
    cum = np.cumsum(pieces[todo] * k)
    start = 0
    while start < len(todo):
        limit = (cum[start - 1] if start else 0) + COVER_PAIRS
        stop = max(start + 1, int(np.searchsorted(cum, limit, side="right")))
        part = todo[start:stop]
        c = elements.centroid[e[part]][:, None]
        corners = elements.corners[e[part]]
        pts = np.concatenate([c, corners + COVER_INSET * (c - corners)], axis=1)              # (m,5,3)
        hit = contacts.partner(pts.reshape(-1, 3), np.repeat(face[part], k), np.repeat(s[part], k))[0] >= 0
        out[part] = hit.reshape(len(part), k).all(axis=1)
        start = stop
    return out


def _same_polygons(scene, f, g, tol, face_tables):
    """(len(f),) bool: faces f[i] and g[i] have the same corners (any order): one face modelled back
    to back with its copy (a two-sided sheet), not two objects touching. face_tables: _face_tables'."""
    out = np.zeros(len(f), dtype=bool)
    sizes, rows, tables, _ = face_tables
    nf, ng = sizes[f], sizes[g]
    for k in np.unique(nf[nf == ng]):
        sel = np.flatnonzero((nf == k) & (ng == k))
        P = scene.vertices[tables[k][rows[f[sel]]]]                                      # (m,k,3)
        Q = scene.vertices[tables[k][rows[g[sel]]]]
        d = np.linalg.norm(P[:, :, None] - Q[:, None], axis=3)                            # (m,k,k)
        out[sel] = (d.min(axis=2) <= tol).all(axis=1) & (d.min(axis=1) <= tol).all(axis=1)
    return out


def _face_tables(scene):
    """(sizes (F,), rows (F,), {k: (F_k,k) vertex indices}, first vertex (F,)): face f's corners
    are tables[sizes[f]][rows[f]]."""
    nf = scene.n_faces
    sizes = np.fromiter((len(f) for f in scene.faces), dtype=np.int64, count=nf)
    rows = np.zeros(nf, dtype=np.int64)
    first = np.zeros(nf, dtype=np.int64)
    tables = {}
    for k in np.unique(sizes):
        fs = np.flatnonzero(sizes == k)
        rows[fs] = np.arange(len(fs))
        tables[int(k)] = np.array([scene.faces[f] for f in fs], dtype=np.int64).reshape(len(fs), int(k))
        first[fs] = tables[int(k)][:, 0]
    return sizes, rows, tables, first


def _face_boxes(scene, face_tables):
    """(centre, lo, hi) (F,3) of every face's vertices, batched over faces of one vertex count."""
    nf = scene.n_faces
    centre, lo, hi = np.zeros((nf, 3)), np.zeros((nf, 3)), np.zeros((nf, 3))
    sizes, rows, tables, _ = face_tables
    for k, table in tables.items():
        fs = np.flatnonzero(sizes == k)
        v = scene.vertices[table]                                                        # (m,k,3)
        centre[fs], lo[fs], hi[fs] = v.mean(axis=1), v.min(axis=1), v.max(axis=1)
    return centre, lo, hi


def _flat_triangles(scene):
    """((T,3) vertex indices of every face's triangles, (F,) index of each face's first, (F,)
    each face's triangle count)."""
    tri = scene.face_triangles
    counts = np.fromiter((len(t) for t in tri), dtype=np.int64, count=len(tri))
    flat = np.concatenate([np.asarray(t, dtype=np.int64).reshape(-1, 3) for t in tri]) if len(tri) else \
        np.zeros((0, 3), dtype=np.int64)
    return flat, np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64), counts


def pocket_irradiance(scene, faces, sides, partner_faces, partner_sides):
    """Irradiance (N,3) W/m^2 at points of (faces, sides) touching (partner_faces, partner_sides):
    the two sides form a pocket of two parallel plates at zero distance, which see only each other,
    so H_a = B_b = (E_b + rho_b E_a) / (1 - rho_a rho_b) (docs/references.md, infinite plates). Dark in
    an ordinary scene; E / (1 - rho) in a furnace."""
    Ea, Eb = scene.side_emission(faces, sides), scene.side_emission(partner_faces, partner_sides)
    ra, rb = scene.side_reflectance(faces, sides), scene.side_reflectance(partner_faces, partner_sides)
    return (Eb + rb * Ea) / (1.0 - ra * rb)


def _box_corners(lo, hi):
    return [np.stack([np.where(m & 1, hi[:, 0], lo[:, 0]), np.where(m & 2, hi[:, 1], lo[:, 1]),
                      np.where(m & 4, hi[:, 2], lo[:, 2])], axis=1) for m in range(8)]


def _ccw(poly, cnt):
    """Reverse the valid part of clockwise polygons so every piece is counter-clockwise."""
    out = poly.copy()
    cw = polygon_area(poly, cnt) < 0
    for i in np.flatnonzero(cw):        # few pieces: a loop is clearer than a masked reversal
        out[i, :cnt[i]] = poly[i, :cnt[i]][::-1]
    return out


def _accept_boxes(poly, cnt, tol):
    """(n,4) u0, u1, v0, v1 boxes holding every point _inside_convex accepts: each CCW convex piece
    grown by tol along its edges' normals reaches at most tol / sin(a/2) beyond a corner of
    interior angle a (infinite boxes for pieces with a zero-length edge)."""
    n, K = poly.shape[:2]
    if not n:
        return np.zeros((0, 4))
    idx = np.arange(K)
    live = idx[None] < cnt[:, None]
    nxt = np.where(idx[None] + 1 < cnt[:, None], idx[None] + 1, 0)
    prv = np.where(idx[None] > 0, idx[None] - 1, np.maximum(cnt[:, None] - 1, 0))
    p = poly
    pn = np.take_along_axis(poly, nxt[..., None].repeat(2, axis=2), axis=1)
    pp = np.take_along_axis(poly, prv[..., None].repeat(2, axis=2), axis=1)
    a, b = pp - p, pn - p                                    # from each corner to its neighbours
    la, lb = np.hypot(a[..., 0], a[..., 1]), np.hypot(b[..., 0], b[..., 1])
    cos = (a * b).sum(axis=2) / np.maximum(la * lb, 1e-300)
    sin_half = np.sqrt(np.clip((1.0 - cos) / 2.0, 0.0, 1.0))
    bad = live & ((la <= 0) | (lb <= 0) | (sin_half <= 1e-12))
    grow = np.where(bad.any(axis=1), np.inf,
                    tol / np.where(live & ~bad, sin_half, 1.0).min(axis=1, initial=1.0))
    big = np.where(live[..., None], p, np.inf)
    small = np.where(live[..., None], p, -np.inf)
    lo, hi = big.min(axis=1), small.max(axis=1)              # (n,2)
    return np.stack([lo[:, 0] - grow, hi[:, 0] + grow, lo[:, 1] - grow, hi[:, 1] + grow], axis=1)


def _inside_convex(poly, cnt, u, v, tol):
    """Points (u, v) inside CCW convex padded polygons (within tol)."""
    K = poly.shape[1]
    idx = np.arange(K)
    nxt = np.where(idx[None] + 1 < cnt[:, None], idx[None] + 1, 0)
    q = np.take_along_axis(poly, nxt[..., None].repeat(2, axis=2), axis=1)
    ex, ey = q[..., 0] - poly[..., 0], q[..., 1] - poly[..., 1]
    s = _cross2(ex, ey, u[:, None] - poly[..., 0], v[:, None] - poly[..., 1])
    length = np.hypot(ex, ey)
    live = idx[None] < cnt[:, None]
    return (~live | (s >= -tol * length)).all(axis=1)


def _empty():
    z = np.zeros(0, dtype=np.int64)
    return z, z, z, z, np.zeros((0, 6, 2)), z
