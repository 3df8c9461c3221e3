"""Which emitting surfaces count as lights: small emitters get exact form-factor columns in the solve
and exact direct light in the gather; large ones (a glowing wall, a furnace) stay in the form factors."""
import numpy as np

from ..scene.regions import regions
from ..util.colour import LUMINANCE
from .emitters import Emitter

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
