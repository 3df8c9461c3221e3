"""Patches, the unknowns of the solve, made of element sides ("solve coarse, gather fine").

An element side is (element, side): side 0 is the front (the element's normal side), side 1 the back,
which exists only on two-sided faces. A patch is a set of element sides that share one radiosity in
the solve. cluster() groups them so that the solve's size follows the scene's extent and not its
tessellation:
- the pieces of a face larger than `size` are grouped by a size x size grid in the face's plane, so
  a big face holds several patches;
- faces smaller than `size` are grouped with their neighbours: same connected mesh region (faces
  sharing vertices), same side, same cell of a 3-D grid of `size`, normals within the same of 26
  direction cones (about 45 degrees), same emitting or not, similar reflectance (within 0.05). A
  tessellated wall becomes patches of about size x size; a small sphere about 26 patches;
- with a light signature (refine.light_signature), only sides that receive about the same direct
  light and are about as enclosed share a patch: patches split along shadows and contacts.
single() makes every front element side its own patch (what the pairwise form factors need).

Patch quantities are area-weighted over the patch's sides: area (m^2), centroid, normal (unit, the
side normals' area-weighted mean), reflectance and emission (W/m^2).
"""
from dataclasses import dataclass

import numpy as np

from .arrays import row_ids
from .geometry import plane_basis
from .sampling import quad_points

#: 3-D grid offset, as a fraction of the cell: keeps axis-aligned walls at round coordinates away
#: from cell boundaries.
GRID_OFFSET = 0.3719
#: Reflectance bin width for clustering small faces.
RHO_BIN = 0.05
_DIRECTIONS = np.array([(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)
                        if (x, y, z) != (0, 0, 0)], dtype=np.float64)
_DIRECTIONS /= np.linalg.norm(_DIRECTIONS, axis=1, keepdims=True)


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


def regions(scene):
    """(F,) label of each face's connected region (faces sharing a vertex); computed once per
    scene (its faces do not change)."""
    cached = getattr(scene, "_regions", None)
    if cached is None or len(cached) != scene.n_faces:
        cached = scene._regions = _regions(scene)
    return cached


def _regions(scene):
    sizes = np.array([len(f) for f in scene.faces])
    face_of = np.repeat(np.arange(scene.n_faces), sizes)
    verts = np.concatenate(scene.faces)
    label = np.arange(scene.n_faces)
    while True:                    # min-label propagation through the vertices, with pointer jumping
        vmin = np.full(len(scene.vertices), scene.n_faces)
        np.minimum.at(vmin, verts, label[face_of])
        new = label.copy()
        np.minimum.at(new, face_of, vmin[verts])
        new = new[new]
        if np.array_equal(new, label):
            break
        label = new
    return label


def _build(scene, elements, sides, key):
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
    return _build(scene, elements, sides, np.arange(len(sides))[:, None])


def cluster(scene, elements, size, signature=None):
    """Group element sides into patches of about `size` metres (see the module docstring).
    signature: (E,2) ints (refine.light_signature): only sides with equal ones share a patch."""
    sides = existing_sides(scene, elements)
    e, s = sides[:, 0], sides[:, 1]
    f = elements.face[e]
    pieces = np.bincount(elements.face, minlength=scene.n_faces)
    big = pieces[f] > 1
    key = np.zeros((len(sides), 9), dtype=np.int64)
    if signature is not None:
        key[:, 8] = signature[e, s]
    # faces cut into several elements: a grid in the face's own plane
    t, b = plane_basis(scene.face_normal)
    uv = np.stack([np.einsum("ij,ij->i", elements.centroid, t[elements.face]),
                   np.einsum("ij,ij->i", elements.centroid, b[elements.face])], axis=1)
    cu = np.einsum("ekj,ej->ek", elements.corners, t[elements.face])
    cv = np.einsum("ekj,ej->ek", elements.corners, b[elements.face])
    lo = np.full((scene.n_faces, 2), np.inf)
    np.minimum.at(lo, elements.face, np.stack([cu.min(axis=1), cv.min(axis=1)], axis=1))
    cell2 = np.floor((uv - lo[elements.face]) / size).astype(np.int64)
    # small faces: region, 3-D cell, direction cone, emission, reflectance
    region = regions(scene)[f]
    cell3 = np.floor(elements.centroid[e] / size + GRID_OFFSET).astype(np.int64)
    nrm = side_normals(elements)[e, s]
    cone = (nrm @ _DIRECTIONS.T).argmax(axis=1)
    emits = scene.side_emission(f, s).any(axis=1)
    rho = np.round(scene.side_reflectance(f, s) / RHO_BIN).astype(np.int64)
    key[:, 0] = np.where(big, 1, 0)
    key[:, 1] = s
    key[big, 2] = f[big]
    key[big, 3:5] = cell2[e[big]]
    small = ~big
    key[small, 2] = region[small]
    key[small, 3:6] = cell3[small]
    key[small, 6] = cone[small] * 2 + emits[small]
    key[small, 7] = rho[small] @ np.array([1, 1 << 20, 1 << 40])
    if signature is not None:
        # cells whose sides do not all share one signature hold a shadow edge or a contact: cut them
        # into cells of half the size (REFINE_LEVELS times), where the elements are small enough
        key = np.concatenate([key, np.zeros((len(key), 1), dtype=np.int64)], axis=1)
        for level in range(1, REFINE_LEVELS + 1):
            edge = _mixed_cells(key)
            if not edge.any():
                break
            cs = size / 2 ** level
            fine2 = np.floor((uv - lo[elements.face]) / cs).astype(np.int64)
            fine3 = np.floor(elements.centroid[e] / cs + GRID_OFFSET).astype(np.int64)
            eb, es = edge & big, edge & small
            key[eb, 3:5] = fine2[e[eb]]
            key[es, 3:6] = fine3[es]
            key[edge, 9] = level
    return _build(scene, elements, sides, key)


#: Cells that hold more than one light signature are cut into halves this many times.
REFINE_LEVELS = 1


def _mixed_cells(key):
    """(n,) bool: the side's cell (its key without the signature, column 8) holds a jump in the light:
    direct light two or more signature bins apart (a factor 4: a shadow edge, not a smooth falloff,
    which crosses one bin at a time) or different enclosure or sky bins (a contact, a crevice)."""
    cell_key = np.delete(key, 8, axis=1)
    cell = row_ids(*cell_key.T)
    sig = key[:, 8]
    n = cell.max() + 1 if len(cell) else 0
    out = np.zeros(len(sig), dtype=bool)
    from .refine import signature_parts            # refine builds on this module: imported here
    direct, close, sky = signature_parts(sig)
    for part, jump in ((direct, 2), (close, 1), (sky, 1)):
        lo = np.full(n, np.iinfo(np.int64).max)
        hi = np.full(n, np.iinfo(np.int64).min)
        np.minimum.at(lo, cell, part)
        np.maximum.at(hi, cell, part)
        out |= (hi - lo)[cell] >= jump
    return out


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
    patch). patches: a PatchSet, or one patch per element (patches.Patches: all fronts)."""
    if isinstance(patches, PatchSet):
        f, s, a, p = patches.member_face, patches.members[:, 1], patches.member_area, patches.member_patch
    else:
        f, s, a, p = patches.face, np.zeros(len(patches), dtype=np.int64), patches.area, np.arange(len(patches))
    key = f * 2 + s
    C = values.shape[1]
    num = np.stack([np.bincount(key, weights=a * values[p, c], minlength=2 * n_faces) for c in range(C)], axis=1)
    den = np.bincount(key, weights=a, minlength=2 * n_faces)
    return (num / np.where(den > 0, den, 1.0)[:, None]).reshape(n_faces, 2, C)
