"""Which emitting surfaces count as lights: small or bright emitters get exact form-factor columns in
the solve and exact direct light in the gather (next-event estimation, as Cycles' emission sampling);
emission spread over the scene (a furnace) and curved emitters of many pieces stay in the form factors."""
import numpy as np

from ..scene.contacts import covered_sides
from ..scene.regions import regions
from ..util.colour import LUMINANCE
from .emitters import Emitter

#: Emitting surfaces whose connected region emits from less than this share of the scene's surface
#: area, or whose exitance is more than BRIGHT times the scene's area-mean exitance, and from at most
#: MAX_POLYGONS convex pieces (after merging coplanar tiles), count as lights.
LIGHT_AREA = 0.05
MAX_POLYGONS = 64
#: an emitter of at most this many patches gets an exact form-factor column to each of them; a larger
#: one the exact column to the whole emitter, shared among its patches (_split_by_kernel)
EXACT_PATCHES = 16
#: a bright lamp (BRIGHT) in at most this many planes (a neon tube, a panel glowing on both sides) is
#: sampled plane by plane and side by side, one visibility pattern each. Other emitting regions are
#: one emitter, which merged() makes one polygon only when coplanar and facing one way: split, a
#: furnace's small glowing boxes and rugs would all become lamps, and a curved lamp of many planes
#: would cost a visibility pattern per plane.
MAX_PLANES = 8
#: the exitance (luminance) above which a large emitter counts as a light, in scene-mean exitances;
#: in the gather: the radiosity above which an emitter's light is computed exactly, in scene means
BRIGHT = 4.0


def bright_emitters(scene, elements, patches, contacts=None):
    """Emitters sampled like lights: emitting patches whose connected region (faces sharing vertices)
    emits from less than LIGHT_AREA of the total surface area, or whose area-mean exitance
    (luminance) exceeds BRIGHT times the scene's (a window pane, a ceiling panel, a neon strip in a
    small room). Their light is computed exactly at the receivers, like an area light's, instead of
    through form factors whose rays find a small emitter only by chance and read a large bright one
    with their noise; emission spread over the scene (a furnace, glowing walls of equal exitance)
    stays in the form factors. Relighting keeps the form factors, so results stay linear in the
    emission whichever emitters were chosen. A region of more than MAX_POLYGONS pieces (a glowing
    curved mesh) stays in the form factors too: its exact form factor would cost that many contour
    integrals at every point. A bright region in at most MAX_PLANES planes gives one Emitter per
    plane and side (Emitter.planes: a box-shaped lamp is six, each one polygon after merging;
    MAX_POLYGONS counts the merged polygons of all of them), any other region one. contacts
    (scene.contacts.Contacts, or None): a lamp's element sides wholly in a contact
    (scene.contacts.covered_sides) are left out of its emitters (they light only the pocket; their
    patches stay in is_light). Returns (emitters, is_light (P,) bool)."""
    E, A = patches.emission, patches.area
    emits = E.max(axis=1) > 0
    face_region = regions(scene)
    region = face_region[patches.face]
    emitting_area = np.bincount(region, weights=np.where(emits, A, 0.0), minlength=scene.n_faces)
    lum = E @ LUMINANCE
    region_exitance = np.bincount(region, weights=np.where(emits, A * lum, 0.0), minlength=scene.n_faces) \
        / np.maximum(emitting_area, 1e-300)
    mean_exitance = float((A * lum).sum() / max(A.sum(), 1e-300))
    bright = region_exitance > BRIGHT * mean_exitance
    is_light = emits & ((emitting_area[region] < LIGHT_AREA * A.sum()) | bright[region])
    mp = patches.member_patch
    sel = is_light[mp]
    e, s, p = patches.members[sel, 0], patches.members[sel, 1], mp[sel]
    emitters = []
    for g in np.unique(face_region[elements.face[e]]):
        k = np.flatnonzero(face_region[elements.face[e]] == g)
        planes = _region_lamp(elements, E, e[k], s[k], p[k], bright[g])
        if planes is None:
            is_light[p[k]] = False
            continue
        if contacts is not None:
            # a side lying on another surface (a neon tube's back on the wall) emits into the contact
            # only: sampled as a light, its points in the other surface's plane would light what lies
            # behind that surface (checked for the lamps only: a furnace's glowing rug has thousands
            # of contact pieces)
            free = ~covered_sides(elements, contacts, e[k], s[k])
            if not free.all():
                k = k[free]
                planes = _region_lamp(elements, E, e[k], s[k], p[k], bright[g]) if k.size else []
        emitters.extend(planes or [])
    return emitters, is_light


def _region_lamp(elements, E, e, s, p, bright):
    """The Emitters of one emitting region's element sides (e, s; patches p), or None where it is no
    lamp (more than MAX_POLYGONS merged polygons): one per plane and side for a bright region in at
    most MAX_PLANES planes, else one."""
    corners = elements.corners[e].copy()
    back = s == 1
    corners[back] = corners[back][:, ::-1]
    normal = np.where(back[:, None], -elements.normal[e], elements.normal[e])
    em = Emitter(corners, normal, E[p], sides=np.stack([e, s], axis=1), patch=p)
    planes = [em]
    if bright:                     # a lamp in a few planes (a neon tube, a panel lit both sides): by plane
        split = em.planes(2 * MAX_PLANES)
        if split is not None and _geometric_planes(split) <= MAX_PLANES:
            planes = split
    if sum(len(part.merged()[0].polygons) for part in planes) > MAX_POLYGONS:
        return None
    return planes


def _geometric_planes(planes):
    """How many distinct planes, either side, the oriented planes (Emitters of Emitter.planes) lie in."""
    n = np.array([p.normals[0] for p in planes])
    d = np.array([p.polygons[0, 0] @ p.normals[0] for p in planes])
    flip = np.where(np.abs(n[:, 0]) > 1e-9, np.sign(n[:, 0]), np.where(np.abs(n[:, 1]) > 1e-9, np.sign(n[:, 1]),
                                                                    np.sign(n[:, 2])))
    span = max(float(np.ptp(np.concatenate([p.polygons.reshape(-1, 3) for p in planes]), axis=0).max()), 1e-300)
    keys = np.column_stack([np.round(n * flip[:, None] * 1e9), np.round(d * flip / span * 1e7)]).astype(np.int64)
    return len(np.unique(keys, axis=0))


def bright_for_gather(emitters, patches, radiosity):
    """The emitters much brighter than the scene's mean radiosity (BRIGHT): the gather computes their
    light exactly rather than reading it with its rays and near field like any other surface; a lamp, not a furnace's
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
        if len(cols) <= EXACT_PATCHES:
            parts = _patch_pieces(em, cols)
            Fk = np.stack([_form_factor_sums(p, x, n) for p in parts], axis=1) if len(x) else np.zeros((0, len(cols)))
        else:
            Fk = _split_by_kernel(em, cols, x, n)
        frac = np.zeros(len(x))
        live = np.flatnonzero(Fk.sum(axis=1) > 0)
        cast = 0
        if live.size:
            frac[live], _, cast = em.visible_fraction(x[live], n[live], x[live] + rays.eps * n[live], rays, rng,
                                                      samples, rays.eps)
        per_patch = Fk * frac[:, None]
        exact = np.stack([np.bincount(row, weights=per_patch[:, c], minlength=P) for c in range(len(cols))], 1)
        exact /= count[:, None]
        yield cols, exact, cast


def _split_by_kernel(em, cols, x, n):
    """(N,k) form factors from points x (N,3) with normals n to an emitter's k patches: the exact
    unoccluded form factor to the whole emitter (its merged polygons), shared among its patches in
    proportion to the point-to-patch kernel A_c cos cos / (pi r^2) at their centroids. Exact in
    total; the split is exact in the far field and approximate within a patch size of the emitter."""
    merged = em.merged()[0]
    total = _form_factor_sums(merged, x, n) if len(x) else np.zeros(0)
    col = np.searchsorted(cols, em.patch)
    area = em.polygon_areas()
    A = np.bincount(col, weights=area, minlength=len(cols))
    c = np.stack([np.bincount(col, weights=area * em.polygons.mean(axis=1)[:, d], minlength=len(cols))
                  for d in range(3)], 1) / A[:, None]
    nc = np.stack([np.bincount(col, weights=area * em.normals[:, d], minlength=len(cols)) for d in range(3)], 1)
    nc /= np.maximum(np.linalg.norm(nc, axis=1, keepdims=True), 1e-300)
    out = np.zeros((len(x), len(cols)))
    for a in range(0, len(x), 4096):
        v = c[None] - x[a:a + 4096, None]                                        # (m,k,3)
        r2 = np.maximum((v * v).sum(axis=2), 1e-300)
        w = A * np.maximum((v * n[a:a + 4096, None]).sum(axis=2), 0) * np.maximum(-(v * nc[None]).sum(axis=2), 0) \
            / (r2 * r2)
        s = w.sum(axis=1, keepdims=True)
        out[a:a + 4096] = np.where(s > 0, w / np.where(s > 0, s, 1.0), 0.0) * total[a:a + 4096, None]
    return out


def _patch_pieces(em, cols):
    """For each patch of an emitter (cols, ascending): its pieces as one Emitter, merged into one
    convex polygon where they tile one (the form factor is additive over the pieces: the same
    value for a fraction of the contour integrals)."""
    out = []
    for c in cols:
        k = em.patch == c
        part = Emitter(em.polygons[k], em.normals[k], em.exitance[k])
        out.append(part.merged()[0])
    return out


def _form_factor_sums(em, x, n):
    """(N,) the unoccluded form factor from points x (N,3) with normals n to all of em's polygons,
    in chunks (the kernel's temporaries are (N,k,corners,3))."""
    step = max(1, (1 << 20) // max(1, len(em.polygons) * em.polygons.shape[1]))
    return np.concatenate([em.form_factors(x[a:a + step], n[a:a + step]).sum(axis=1)
                           for a in range(0, len(x), step)])
