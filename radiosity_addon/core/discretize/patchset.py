"""PatchSet: the patches of the solve (its unknowns), each a set of element sides sharing one radiosity.

An element side is (element, side): side 0 is the front (the element's normal side), side 1 the back,
which exists only on two-sided faces. Patch quantities are area-weighted over the patch's sides:
area (m^2), centroid, normal (unit, the side normals' area-weighted mean), reflectance and emission
(W/m^2). single() makes every existing element side its own patch (what the pairwise form factors
and the light signature need); discretize.clusters.cluster() groups sides into larger patches.
"""
from dataclasses import dataclass

import numpy as np

from ..util.arrays import row_ids
from ..util.sampling import quad_points


@dataclass
class PatchSet:
    side_patch: np.ndarray    # (E,2) patch of each element side, -1 where the side does not exist
    members: np.ndarray       # (M,2) (element, side) pairs ordered by patch
    first: np.ndarray         # (P+1,) members[first[p]:first[p+1]] belong to patch p
    area: np.ndarray          # (P,) m^2
    centroid: np.ndarray      # (P,3)
    normal: np.ndarray        # (P,3) unit
    face: np.ndarray          # (P,) face of the patch's largest member
    side: np.ndarray          # (P,) 0 front, 1 back
    reflectance: np.ndarray   # (P,3)
    emission: np.ndarray      # (P,3) W/m^2
    size: float               # the clustering size, metres
    member_face: np.ndarray = None    # (M,) face of each member's element
    member_area: np.ndarray = None    # (M,) m^2

    def __len__(self):
        return len(self.area)

    @property
    def member_patch(self):
        return np.repeat(np.arange(len(self)), np.diff(self.first))

    def bounds(self, elements):
        """(lo, hi) (P,3) bounding boxes of the patches' element corners."""
        c = elements.corners[self.members[:, 0]]
        P = len(self)
        lo, hi = np.full((P, 3), np.inf), np.full((P, 3), -np.inf)
        np.minimum.at(lo, self.member_patch, c.min(axis=1))
        np.maximum.at(hi, self.member_patch, c.max(axis=1))
        return lo, hi


def side_normals(elements):
    """(E,2,3) outward normal of each element side."""
    return np.stack([elements.normal, -elements.normal], axis=1)


def from_sides(scene, elements, sides, key):
    """PatchSet from the element sides (n,2) and their integer group keys (n,k)."""
    patch = row_ids(*key.T)
    order = np.lexsort((sides[:, 1], sides[:, 0], patch))
    sides, patch = sides[order], patch[order]
    P = int(patch.max()) + 1 if len(patch) else 0
    first = np.searchsorted(patch, np.arange(P + 1))
    E = len(elements)
    side_patch = np.full((E, 2), -1, dtype=np.int64)
    side_patch[sides[:, 0], sides[:, 1]] = patch
    e, s = sides[:, 0], sides[:, 1]
    a = elements.area[e]
    nrm = side_normals(elements)[e, s]

    def wsum(values):
        return np.stack([np.bincount(patch, weights=a * values[:, k], minlength=P)
                         for k in range(values.shape[1])], axis=1)

    area = np.bincount(patch, weights=a, minlength=P)
    centroid = wsum(elements.centroid[e]) / area[:, None]
    normal = wsum(nrm)
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    f = elements.face[e]
    rho = wsum(scene.side_reflectance(f, s)) / area[:, None]
    emit = wsum(scene.side_emission(f, s)) / area[:, None]
    big = np.lexsort((-a, patch))                       # largest member first within each patch
    lead = big[np.searchsorted(patch[big], np.arange(P))]
    return PatchSet(side_patch=side_patch, members=sides, first=first, area=area, centroid=centroid,
                    normal=normal, face=f[lead], side=s[lead], reflectance=rho, emission=emit,
                    size=float(elements.patch_size), member_face=f, member_area=a)


def existing_sides(scene, elements):
    """(n,2) (element, side) pairs that exist: every front, and the backs of two-sided faces."""
    E = len(elements)
    front = np.stack([np.arange(E), np.zeros(E, dtype=np.int64)], axis=1)
    back_e = np.flatnonzero(scene.two_sided[elements.face])
    back = np.stack([back_e, np.ones(len(back_e), dtype=np.int64)], axis=1)
    return np.concatenate([front, back])


def single(scene, elements):
    """Every existing element side its own patch."""
    sides = existing_sides(scene, elements)
    return from_sides(scene, elements, sides, np.arange(len(sides))[:, None])


def sample_points(patches, elements, u):
    """Points on the patches for uniforms u (P,M,2): u[...,0] runs along the patch's cumulative
    member area (picking the member, then one of the element's two triangles and a barycentric
    coordinate), u[...,1] across; area-uniform and as stratified as u. Returns (points (P,M,3),
    element (P,M), side (P,M))."""
    m_e, m_s = patches.members[:, 0], patches.members[:, 1]
    a = elements.area[m_e]
    cs = np.cumsum(a)
    before = np.concatenate([[0.0], cs])[patches.first[:-1]]                  # (P,)
    u0 = np.minimum(u[..., 0], 1 - 1e-12)
    target = before[:, None] + u0 * patches.area[:, None]
    k = np.searchsorted(cs, target, side="right")
    k = np.clip(k, patches.first[:-1, None], patches.first[1:, None] - 1)
    lo = np.where(k > 0, cs[np.maximum(k - 1, 0)], 0.0)
    lo = np.maximum(lo, before[:, None])
    w = np.clip((target - lo) / a[k], 0.0, 1.0)                               # position within member
    e = m_e[k]
    return quad_points(elements.corners[e], np.stack([w, u[..., 1]], axis=-1)), e, m_s[k]


def face_side_means(values, patches, n_faces):
    """(F,2,C) area-weighted mean of per-patch values over each face side (0 where a side has no
    patch). patches: a PatchSet, or one patch per element (discretize.elements.Elements: all fronts)."""
    if isinstance(patches, PatchSet):
        f, s, a, p = patches.member_face, patches.members[:, 1], patches.member_area, patches.member_patch
    else:
        f, s, a, p = patches.face, np.zeros(len(patches), dtype=np.int64), patches.area, np.arange(len(patches))
    key = f * 2 + s
    C = values.shape[1]
    num = np.stack([np.bincount(key, weights=a * values[p, c], minlength=2 * n_faces) for c in range(C)], axis=1)
    den = np.bincount(key, weights=a, minlength=2 * n_faces)
    return (num / np.where(den > 0, den, 1.0)[:, None]).reshape(n_faces, 2, C)
