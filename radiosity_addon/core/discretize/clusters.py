"""cluster(): element sides grouped into the patches of the solve ("solve coarse, gather fine").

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
- with a light signature (discretize.signature.light_signature), only sides that receive about the same direct
  light and are about as enclosed share a patch: patches split along shadows and contacts;
- elements cut in crevices (discretize.signature.refine_crevices, `level` > 0) are grouped on a grid of
  size / 2^level, so the patches in a gap stay as fine as its elements.
Cells whose sides do not share one signature are split into halves SPLIT_LEVELS times. The patches
are a discretize.patchset.PatchSet.
"""
import numpy as np

from ..scene.geometry import plane_basis
from ..scene.regions import regions
from ..util.arrays import row_ids
from .patchset import existing_sides, from_sides, side_normals
from .signature import signature_parts

#: 3-D grid offset, as a fraction of the cell: keeps axis-aligned walls at round coordinates away
#: from cell boundaries.
GRID_OFFSET = 0.3719
#: Reflectance bin width for clustering small faces.
RHO_BIN = 0.05
_DIRECTIONS = np.array([(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)
                        if (x, y, z) != (0, 0, 0)], dtype=np.float64)
_DIRECTIONS /= np.linalg.norm(_DIRECTIONS, axis=1, keepdims=True)


def cluster(scene, elements, size, signature=None, level=None):
    """Group element sides into patches of about `size` metres (see the module docstring).
    signature: (E,2) ints (discretize.signature.light_signature): only sides with equal ones share a patch.
    level: (E,2) ints, how many times each element side was cut in a crevice (None: 0)."""
    sides = existing_sides(scene, elements)
    e, s = sides[:, 0], sides[:, 1]
    f = elements.face[e]
    pieces = np.bincount(elements.face, minlength=scene.n_faces)
    big = pieces[f] > 1
    lev = np.zeros(len(sides), dtype=np.int64) if level is None else np.asarray(level, dtype=np.int64)[e, s]
    scale = 0.5 ** lev                                   # (n,) each side's cell, in units of `size`
    key = np.zeros((len(sides), 9), dtype=np.int64)
    if signature is not None:
        key[:, 8] = signature[e, s]
    if level is not None:
        key = np.concatenate([key, lev[:, None]], axis=1)     # cells of different sizes never merge
    # faces cut into several elements: a grid in the face's own plane
    t, b = plane_basis(scene.face_normal)
    uv = np.stack([np.einsum("ij,ij->i", elements.centroid, t[elements.face]),
                   np.einsum("ij,ij->i", elements.centroid, b[elements.face])], axis=1)
    cu = np.einsum("ekj,ej->ek", elements.corners, t[elements.face])
    cv = np.einsum("ekj,ej->ek", elements.corners, b[elements.face])
    lo = np.full((scene.n_faces, 2), np.inf)
    np.minimum.at(lo, elements.face, np.stack([cu.min(axis=1), cv.min(axis=1)], axis=1))
    cell2 = np.floor((uv[e] - lo[f]) / (size * scale[:, None])).astype(np.int64)          # per side
    # small faces: region, 3-D cell, direction cone, emission, reflectance
    region = regions(scene)[f]
    cell3 = np.floor(elements.centroid[e] / (size * scale[:, None]) + GRID_OFFSET).astype(np.int64)
    nrm = side_normals(elements)[e, s]
    cone = (nrm @ _DIRECTIONS.T).argmax(axis=1)
    emits = scene.side_emission(f, s).any(axis=1)
    rho = np.round(scene.side_reflectance(f, s) / RHO_BIN).astype(np.int64)
    key[:, 0] = np.where(big, 1, 0)
    key[:, 1] = s
    key[big, 2] = f[big]
    key[big, 3:5] = cell2[big]
    small = ~big
    key[small, 2] = region[small]
    key[small, 3:6] = cell3[small]
    key[small, 6] = cone[small] * 2 + emits[small]
    key[small, 7] = rho[small] @ np.array([1, 1 << 20, 1 << 40])
    if signature is not None:
        # cells whose sides do not all share one signature hold a shadow edge or a contact: cut them
        # into cells of half the size (SPLIT_LEVELS times), where the elements are small enough
        key = np.concatenate([key, np.zeros((len(key), 1), dtype=np.int64)], axis=1)
        for split in range(1, SPLIT_LEVELS + 1):
            edge = _mixed_cells(key)
            if not edge.any():
                break
            cs = size / 2 ** split
            fine2 = np.floor((uv[e] - lo[f]) / (cs * scale[:, None])).astype(np.int64)
            fine3 = np.floor(elements.centroid[e] / (cs * scale[:, None]) + GRID_OFFSET).astype(np.int64)
            eb, es = edge & big, edge & small
            key[eb, 3:5] = fine2[eb]
            key[es, 3:6] = fine3[es]
            key[edge, -1] = split
    return from_sides(scene, elements, sides, key)


#: Cells that hold more than one light signature are cut into halves this many times.
SPLIT_LEVELS = 1


def _mixed_cells(key):
    """(n,) bool: the side's cell (its key without the signature, column 8) holds a jump in the light:
    direct light two or more signature bins apart (a factor 4: a shadow edge, not a smooth falloff,
    which crosses one bin at a time) or different enclosure or sky bins (a contact, a crevice)."""
    cell_key = np.delete(key, 8, axis=1)
    cell = row_ids(*cell_key.T)
    sig = key[:, 8]
    n = cell.max() + 1 if len(cell) else 0
    out = np.zeros(len(sig), dtype=bool)
    direct, close, sky = signature_parts(sig)
    for part, jump in ((direct, 2), (close, 1), (sky, 1)):
        lo = np.full(n, np.iinfo(np.int64).max)
        hi = np.full(n, np.iinfo(np.int64).min)
        np.minimum.at(lo, cell, part)
        np.maximum.at(hi, cell, part)
        out |= (hi - lo)[cell] >= jump
    return out
