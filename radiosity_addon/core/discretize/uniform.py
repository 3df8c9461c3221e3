"""Uniform subdivision of scene faces into patches (the pairwise form-factor methods' unknowns: one
patch per piece, stored as discretize.elements.Elements).

Every patch is stored as a bilinear quad `corners` (P,4,3) in CCW order; a triangular patch repeats
its last corner (corners[:, 3] == corners[:, 2]), which keeps all later code branch-free: the
repeated edge has zero length and contributes nothing to contour integrals.

Convex quads become an m1 x m2 grid of planar quads; triangles an m x m grid of triangles; concave
faces and n-gons are triangulated first. m is chosen so that no patch edge exceeds patch_size.
Patches are ordered by face: the patches of face f are face_first[f]:face_first[f+1].
"""
import numpy as np

from ..errors import InvalidScene
from .elements import Elements
from .grid import area_centroid, divisions, grid_quads, grid_triangles

#: Automatic patch size aims at about this many patches.
AUTO_PATCH_TARGET = 2000


def auto_patch_size(scene, target=AUTO_PATCH_TARGET):
    """Patch edge (m) giving roughly `target` patches: sqrt(total area / target)."""
    return float(np.sqrt(scene.face_area.sum() / target))


def _pieces(scene):
    """Split faces into convex quads and triangles: lists of (face, corners(4|3,3))."""
    quads, tris = [], []
    for f, idx in enumerate(scene.faces):
        if len(idx) == 4 and scene.face_convex[f]:
            quads.append((f, scene.vertices[idx]))
        else:
            for t in scene.face_triangles[f]:
                tris.append((f, scene.vertices[t]))
    qf = np.array([f for f, _ in quads], dtype=np.int64)
    qv = np.array([v for _, v in quads]).reshape(-1, 4, 3)
    tf = np.array([f for f, _ in tris], dtype=np.int64)
    tv = np.array([v for _, v in tris]).reshape(-1, 3, 3)
    return qf, qv, tf, tv


def count_patches(scene, patch_size):
    """Number of patches subdivide() would make, without making them."""
    _, qv, _, tv = _pieces(scene)
    m1, m2, mt = divisions(qv, tv, patch_size)
    return int((m1 * m2).sum() + (mt * mt).sum())


def subdivide(scene, patch_size):
    """Subdivide every face of `scene` into patches with edges <= patch_size (metres)."""
    if not (patch_size > 0 and np.isfinite(patch_size)):
        raise InvalidScene(f"patch_size must be a positive length in metres, got {patch_size!r}")
    qf, qv, tf, tv = _pieces(scene)
    m1, m2, mt = divisions(qv, tv, patch_size)
    corners, faces = [], []
    for a, b in {(int(x), int(y)) for x, y in zip(m1, m2)}:
        sel = (m1 == a) & (m2 == b)
        corners.append(grid_quads(qv[sel], a, b).reshape(-1, 4, 3))
        faces.append(np.repeat(qf[sel], a * b))
    for m in {int(x) for x in mt}:
        sel = mt == m
        corners.append(grid_triangles(tv[sel], m).reshape(-1, 4, 3))
        faces.append(np.repeat(tf[sel], m * m))
    corners = np.concatenate(corners)
    face = np.concatenate(faces)
    order = np.argsort(face, kind="stable")
    corners, face = corners[order], face[order]
    area, centroid = area_centroid(corners)
    face_first = np.searchsorted(face, np.arange(scene.n_faces + 1))
    normal = scene.face_normal[face]
    tri = np.all(corners[:, 3] == corners[:, 2], axis=1)
    if tri.any():  # triangles of split non-planar faces carry their own plane
        nt = np.cross(corners[tri, 1] - corners[tri, 0], corners[tri, 2] - corners[tri, 0])
        normal[tri] = nt / np.linalg.norm(nt, axis=1, keepdims=True)
    return Elements(corners=corners, face=face, normal=normal, area=area,
                   centroid=centroid, face_first=face_first, patch_size=float(patch_size))
