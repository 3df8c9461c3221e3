"""Which side of a two-sided mesh its attribute shows, and its corner values: islands, patch-value
smoothing, side choice, corner gather (NumPy only; never imports bpy or mathutils).

Corner values ("GATHER", the default): each corner's value is gathered at the corner itself, with
its shading normal (core.outputs.corners: exact direct light and a final gather from the solution; corners
sharing a vertex and a normal share one gather). Smooth-shaded corners therefore agree at a vertex,
creases and contact lines keep their jumps, and nothing is averaged afterwards.
Patch averages ("PATCH", fast): each polygon shows the area-weighted mean radiosity of its patches,
averaged at shared vertices (weighted by face area) across smooth edges: not marked sharp, same
material, same side, faces meeting at less than `smooth_angle`.

Two-sided bakes write `name_front` (the side the normal points to), `name_back`, and `name`: per
island, the front (the side Blender bakes), unless the front sees none of the other objects and the
back does (back_by_measures: a room modelled with outward normals and furnished inside, or empty and
lit inside), or the object says otherwise (Object.radiosity_side).

`part` and `extracted` are the Blender layer's extract MeshPart and Extracted (duck-typed: only
their arrays are read, and part.corner_mesh()).
"""
import numpy as np

from ..discretize.patchset import face_side_means
from .corners import corner_radiosity, label_shares, side_scores
from .shading import check_contents

#: a side whose light reaches other objects (side_scores) for at most this share sees none of them
SEES_NONE = 0.01
#: ... and the back sees them when its share is above SIDE_MARGIN and SEES_RATIO times the front's
SEES_RATIO = 10.0
SIDE_MARGIN = 1e-3
#: a side whose light reaches something, and from there something again, for at least this share
#: is the inside of a closed shape (a room with windows: about 0.95; a lamp shade: about 0.3)
CLOSED_SHARE = 0.75


def _components(n, i, j):
    """Connected-component label (the smallest member) of n items joined by the pairs (i, j)."""
    label = np.arange(n)
    while True:                               # min-label propagation with pointer jumping
        m = np.minimum(label[i], label[j])
        new = label.copy()
        np.minimum.at(new, i, m)
        np.minimum.at(new, j, m)
        new = new[new]
        if np.array_equal(new, label):
            return label
        label = new


def _edge_partners(part):
    """For every corner a: the next corner `nxt`, and `b`, the first corner whose edge is a's edge."""
    L = len(part.corner_vert)
    nxt = np.arange(L) + 1
    nxt[part.loop_start + part.loop_total - 1] = part.loop_start
    order = np.argsort(part.corner_edge, kind="stable")
    b = order[np.searchsorted(part.corner_edge[order], part.corner_edge)]
    return nxt, b


def islands(part):
    """(n_polys,) label of each polygon's island: polygons joined by edges along which their
    orientation agrees (the edge runs opposite ways), so 'front' means the same on a whole island."""
    if len(part.corner_vert) == 0:
        return np.zeros(part.n_polys, dtype=np.int64)
    poly_of = np.repeat(np.arange(part.n_polys), part.loop_total)
    nxt, b = _edge_partners(part)
    a = np.arange(len(b))
    ok = (poly_of[a] != poly_of[b]) & (part.corner_vert[a] == part.corner_vert[nxt[b]])
    return _components(part.n_polys, poly_of[a[ok]], poly_of[b[ok]])


def _smooth(part, side, vals, smooth_angle):
    """Average corner values at shared vertices across smooth edges (see module docstring)."""
    L = len(part.corner_vert)
    if L == 0:
        return vals
    poly_of = np.repeat(np.arange(part.n_polys), part.loop_total)
    nxt, b = _edge_partners(part)
    a = np.arange(L)
    pa, pb = poly_of[a], poly_of[b]
    n = part.poly_normal
    ok = ((pa != pb) & ~part.sharp_edge[part.corner_edge] & (part.material_index[pa] == part.material_index[pb])
          & (side[pa] == side[pb]) & (np.einsum("ij,ij->i", n[pa], n[pb]) > np.cos(smooth_angle)))
    a, b = a[ok], b[ok]
    # corner of loop b at the vertex of loop a, and at the vertex of nxt[a]
    b_at_a = np.where(part.corner_vert[b] == part.corner_vert[a], b, nxt[b])
    b_at_na = np.where(b_at_a == b, nxt[b], b)
    i = np.concatenate([a, nxt[a]])
    j = np.concatenate([b_at_a, b_at_na])
    label = _components(L, i, j)
    w = part.poly_area[poly_of]
    sums = np.stack([np.bincount(label, weights=vals[:, k] * w, minlength=L) for k in range(3)], 1)
    wsum = np.bincount(label, weights=w, minlength=L)
    return sums[label] / np.maximum(wsum[label], 1e-300)[:, None]


def _side_faces(extracted, part, side):
    """(n_polys,) core face and (n_polys,) element side holding each polygon's `side`: the same
    two-sided face and element side 1, or (pairwise form factors) the reversed copy's front."""
    if side == 0 or extracted.scene.two_sided.any() or not extracted.two_sided:
        return part.poly_face, np.full(part.n_polys, side)
    key = extracted.face_poly * 2 + extracted.face_side
    order = np.argsort(key, kind="stable")
    want = (np.arange(part.n_polys) + part.poly_offset) * 2 + 1
    pos = np.minimum(np.searchsorted(key[order], want), len(order) - 1)
    faces = np.where((key[order][pos] == want) & (part.poly_face >= 0), order[pos], -1)
    return faces, np.zeros(part.n_polys, dtype=np.int64)


def _patch_values(values, patches, extracted, part, side, smooth_angle):
    """PATCH mode: (L,3) corner values from the patches' radiosity `values` (P,3)."""
    faces, fside = _side_faces(extracted, part, side)
    means = face_side_means(values, patches, extracted.scene.n_faces)
    poly_vals = np.where((faces >= 0)[:, None], means[np.maximum(faces, 0), fside], 0.0)
    vals = np.repeat(poly_vals, part.loop_total, axis=0)
    return _smooth(part, np.full(part.n_polys, side), vals, smooth_angle)


def side_measures(result, extracted, part):
    """(label, {side: (other, hits, caught, light)}): islands()' label of each polygon and, per
    island (arrays indexed by the label) and side, the area-weighted side_scores (the share of the
    side's light reaching another connected region, i.e. a mesh not joined to this one; reaching
    anything; reaching anything and then anything again) and the irradiance arriving there (W/m^2,
    summed over RGB)."""
    scores = side_scores(result)
    H = face_side_means(result.irradiance, result.patches, extracted.scene.n_faces).sum(axis=2)
    label = islands(part)
    w = part.poly_area
    den = np.maximum(np.bincount(label, weights=w, minlength=part.n_polys), 1e-300)
    out = {}
    for side in (0, 1):
        faces, fside = _side_faces(extracted, part, side)
        ok, f = faces >= 0, np.maximum(faces, 0)
        per_poly = (scores[f, fside, 0], scores[f, fside, 1], scores[f, fside, 2], H[f, fside])
        out[side] = tuple(np.bincount(label, weights=w * np.where(ok, v, 0.0), minlength=part.n_polys) / den
                          for v in per_poly)
    return label, out


def chosen_sides(result, extracted, part, override="AUTO"):
    """(n_polys,) 0/1: the side `name` shows, one per island: the front (the side the normal points
    to, the one Blender bakes) unless the front sees none of the other objects and the back, the
    inside of a closed shape, does (back_by_measures), or the object says otherwise (override FRONT
    / BACK)."""
    if not extracted.two_sided or override == "FRONT":
        return np.zeros(part.n_polys, dtype=np.int64)
    if override == "BACK":
        return np.ones(part.n_polys, dtype=np.int64)
    label, m = side_measures(result, extracted, part)
    return back_by_measures(m[0], m[1]).astype(np.int64)[label]


def back_by_measures(front, back):
    """(n,) True where the back is shown, from side_measures' (other, hits, caught, light) of the
    front and of the back. All of:
    - the front's light reaches none of the other objects (share <= SEES_NONE);
    - the back is enclosed: at least CLOSED_SHARE of its light reaches something and, reflected
      there, something again (the inside of a closed shape, windows and doors allowed; not a plane
      over a ground under the open sky, whose light the ground sends on to the sky);
    - the back's light reaches other objects (a share above SIDE_MARGIN and SEES_RATIO times the
      front's: a room modelled with outward normals and furnished inside), or more light arrives
      at the back than at the front (an empty closed room lit inside: Blender's default cube).
    Everywhere else the front, the side Blender bakes: a box, closed or open, a plane, a lamp shade,
    anything another object sees from its front, and an open shape whose front faces only the sky
    (a canopy or a table top over a ground, a lamp shade alone) though its back sees more."""
    o_f, _, _, H_f = front
    o_b, _, caught_b, H_b = back
    sees = o_b > np.maximum(SIDE_MARGIN, SEES_RATIO * o_f)
    return (o_f <= SEES_NONE) & (caught_b >= CLOSED_SHARE) & (sees | (H_b > H_f))


#: the adaptive gather's target and first-pass rays for a side no polygon of the object shows (it
#: feeds only the `_front` / `_back` attribute): twice the default target, a third of the default
#: rays (outdoors the ground's underside took a quarter of the corner gather's time)
UNSHOWN_TARGET = 0.1
UNSHOWN_RAYS = 256


#: an unshown side whose light reaches other objects for at most this share (area-weighted) and on
#: at most this share of whose area direct light falls is an object's inside (or a side facing
#: nothing): it shows its patches
ENCLOSED_SHARE = 0.01


def _enclosed(result, extracted, part, side):
    """True when the part's `side` sees essentially only its own object (the share of its light
    reaching another object at most ENCLOSED_SHARE, _object_shares) and direct light on at most
    that share of its area: the inside of a closed mesh (its eyes inside Suzanne's head count as her
    own; a lamp's ray through the gap at her mouth does not open her), a room's outside. Its values
    are smooth there, so the patch radiosity stands in for a gather."""
    faces, fside = _side_faces(extracted, part, side)
    ok = faces >= 0
    if not ok.any():
        return True
    w = part.poly_area[ok]
    other = _object_shares(result, extracted)[faces[ok], fside[ok]]
    if (other * w).sum() > ENCLOSED_SHARE * w.sum():
        return False
    direct = face_side_means(result.direct_irradiance, result.patches, extracted.scene.n_faces)
    lit = direct[faces[ok], fside[ok]].max(axis=1) > 0
    return (lit * w).sum() <= ENCLOSED_SHARE * w.sum()


def _object_shares(result, extracted):
    """(F,2) per face side: the share of its light that reaches another object (another MeshPart;
    core.outputs.corners.label_shares), computed once per result and extraction."""
    cached = getattr(result, "_object_shares", None)
    if cached is not None and cached[0] is extracted:
        return cached[1]
    offsets = np.array([p.poly_offset for p in extracted.parts], dtype=np.int64)
    order = np.argsort(offsets, kind="stable")
    part_of = order[np.maximum(np.searchsorted(offsets[order], extracted.face_poly, side="right") - 1, 0)]
    out = label_shares(result, part_of)
    result._object_shares = (extracted, out)
    return out


def corner_values(result, extracted, part, mode="GATHER", smooth_angle=0.5236, progress=None, sides=None,
                  contents="RADIANCE"):
    """{side: (L,3) radiance per corner} for the sides baked (0; and 1 when two-sided): B/pi, or with
    contents "LIGHT" H/pi (core.outputs.shading). NumPy only (runs in the worker thread). mode:
    "GATHER" or "PATCH" (patch means; textures show their face means there). sides: chosen_sides(), if
    known: a side that no polygon shows is gathered to UNSHOWN_TARGET with UNSHOWN_RAYS, or shows its patch values
    where it is an object's inside (_enclosed)."""
    out = {}
    patch = result.irradiance if check_contents(contents) == "LIGHT" else result.radiosity
    baked = (0, 1) if extracted.two_sided else (0,)
    for k, side in enumerate(baked):
        sub = None
        if progress is not None:
            sub = lambda f, m, k=k: progress((k + f) / len(baked), m)
        if mode == "PATCH" and part.matches_original:      # (a changed topology is always gathered)
            out[side] = _patch_values(patch, result.patches, extracted, part, side, smooth_angle) / np.pi
            if sub is not None:
                sub(1.0, "patch values")
            continue
        mesh = part.corner_mesh()
        if side == 1 and part.matches_original:
            faces, _ = _side_faces(extracted, part, 1)
            mesh = type(mesh)(**{**mesh.__dict__, "poly_face": faces})
        unshown = sides is not None and not (np.asarray(sides) == side).any()
        if unshown and part.matches_original and _enclosed(result, extracted, part, side):
            out[side] = _patch_values(patch, result.patches, extracted, part, side, smooth_angle) / np.pi
            if sub is not None:
                sub(1.0, "patch values (inside)")
            continue
        B, _ = corner_radiosity(result, mesh, flip=side == 1, progress=sub,
                                target_error=UNSHOWN_TARGET if unshown else None,
                                rays=UNSHOWN_RAYS if unshown else None, contents=contents)
        out[side] = B / np.pi
    return out
