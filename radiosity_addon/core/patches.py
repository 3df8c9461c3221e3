"""Uniform subdivision of scene faces into patches.

Every patch is stored as a bilinear quad `corners` (P,4,3) in CCW order; a triangular patch repeats
its last corner (corners[:, 3] == corners[:, 2]), which keeps all later code branch-free: the
repeated edge has zero length and contributes nothing to contour integrals.

Convex quads become an m1 x m2 grid of planar quads; triangles an m x m grid of triangles; concave
faces and n-gons are triangulated first. m is chosen so that no patch edge exceeds patch_size.
Patches are ordered by face: the patches of face f are face_first[f]:face_first[f+1].
"""
from dataclasses import dataclass

import numpy as np

from .errors import InvalidScene

#: Automatic patch size aims at about this many patches.
AUTO_PATCH_TARGET = 2000


@dataclass
class Patches:
    corners: np.ndarray      # (P,4,3) float64, metres
    face: np.ndarray         # (P,) source face index
    normal: np.ndarray       # (P,3) unit normal (the face's)
    area: np.ndarray         # (P,) m^2
    centroid: np.ndarray     # (P,3) area centroid
    face_first: np.ndarray   # (F+1,) offsets of each face's patches
    patch_size: float        # the longest-edge limit used, metres

    def __len__(self):
        return len(self.face)

    @property
    def is_triangle(self):
        return np.all(self.corners[:, 3] == self.corners[:, 2], axis=1)

    def triangles(self):
        """(T,3,3) triangles covering the patches and (T,) their patch index (for ray tracing)."""
        c = self.corners
        t1 = c[:, [0, 1, 2]]
        t2 = c[:, [0, 2, 3]]
        quad = ~self.is_triangle
        tris = np.concatenate([t1, t2[quad]])
        owner = np.concatenate([np.arange(len(c)), np.flatnonzero(quad)])
        return tris, owner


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


def _divisions(qv, tv, patch_size):
    def edge(a, b):
        return np.linalg.norm(b - a, axis=-1)
    m1 = np.maximum(edge(qv[:, 0], qv[:, 1]), edge(qv[:, 3], qv[:, 2]))
    m2 = np.maximum(edge(qv[:, 0], qv[:, 3]), edge(qv[:, 1], qv[:, 2]))
    mt = np.maximum.reduce([edge(tv[:, 0], tv[:, 1]), edge(tv[:, 1], tv[:, 2]), edge(tv[:, 2], tv[:, 0])]) \
        if len(tv) else np.zeros(0)
    ceil = lambda x: np.maximum(1, np.ceil(x / patch_size * (1 - 1e-9))).astype(np.int64)
    return ceil(m1), ceil(m2), ceil(mt)


def count_patches(scene, patch_size):
    """Number of patches subdivide() would make, without making them."""
    _, qv, _, tv = _pieces(scene)
    m1, m2, mt = _divisions(qv, tv, patch_size)
    return int((m1 * m2).sum() + (mt * mt).sum())


def subdivide(scene, patch_size):
    """Subdivide every face of `scene` into patches with edges <= patch_size (metres)."""
    if not (patch_size > 0 and np.isfinite(patch_size)):
        raise InvalidScene(f"patch_size must be a positive length in metres, got {patch_size!r}")
    qf, qv, tf, tv = _pieces(scene)
    m1, m2, mt = _divisions(qv, tv, patch_size)
    corners, faces = [], []
    for a, b in {(int(x), int(y)) for x, y in zip(m1, m2)}:
        sel = (m1 == a) & (m2 == b)
        corners.append(_grid_quads(qv[sel], a, b).reshape(-1, 4, 3))
        faces.append(np.repeat(qf[sel], a * b))
    for m in {int(x) for x in mt}:
        sel = mt == m
        corners.append(_grid_triangles(tv[sel], m).reshape(-1, 4, 3))
        faces.append(np.repeat(tf[sel], m * m))
    corners = np.concatenate(corners)
    face = np.concatenate(faces)
    order = np.argsort(face, kind="stable")
    corners, face = corners[order], face[order]
    area, centroid = _area_centroid(corners)
    face_first = np.searchsorted(face, np.arange(scene.n_faces + 1))
    normal = scene.face_normal[face]
    tri = np.all(corners[:, 3] == corners[:, 2], axis=1)
    if tri.any():  # triangles of split non-planar faces carry their own plane
        nt = np.cross(corners[tri, 1] - corners[tri, 0], corners[tri, 2] - corners[tri, 0])
        normal[tri] = nt / np.linalg.norm(nt, axis=1, keepdims=True)
    return Patches(corners=corners, face=face, normal=normal, area=area,
                   centroid=centroid, face_first=face_first, patch_size=float(patch_size))


def _grid_quads(q, a, b):
    """(n,4,3) convex planar quads -> (n, a*b, 4, 3) bilinear sub-quads, CCW kept."""
    u = np.linspace(0.0, 1.0, a + 1)[None, :, None, None]
    v = np.linspace(0.0, 1.0, b + 1)[None, None, :, None]
    q0, q1, q2, q3 = (q[:, k][:, None, None, :] for k in range(4))
    nodes = (1 - u) * (1 - v) * q0 + u * (1 - v) * q1 + u * v * q2 + (1 - u) * v * q3  # (n,a+1,b+1,3)
    c = np.stack([nodes[:, :-1, :-1], nodes[:, 1:, :-1], nodes[:, 1:, 1:], nodes[:, :-1, 1:]], axis=3)
    return c.reshape(len(q), a * b, 4, 3)


def _grid_triangles(t, m):
    """(n,3,3) triangles -> (n, m*m, 4, 3) sub-triangles (last corner repeated), CCW kept."""
    i, j = np.meshgrid(np.arange(m + 1), np.arange(m + 1), indexing="ij")
    keep = i + j <= m
    i, j = i[keep], j[keep]
    index = -np.ones((m + 1, m + 1), dtype=np.int64)
    index[i, j] = np.arange(len(i))
    up = [(index[a, b], index[a + 1, b], index[a, b + 1]) for a in range(m) for b in range(m - a)]
    down = [(index[a + 1, b], index[a + 1, b + 1], index[a, b + 1]) for a in range(m) for b in range(m - a - 1)]
    tri = np.array(up + down, dtype=np.int64)
    tri = np.concatenate([tri, tri[:, 2:3]], axis=1)  # repeat last corner
    t0, t1, t2 = t[:, 0][:, None], t[:, 1][:, None], t[:, 2][:, None]
    nodes = t0 + (i / m)[None, :, None] * (t1 - t0) + (j / m)[None, :, None] * (t2 - t0)  # (n,N,3)
    return nodes[:, tri]


def _area_centroid(corners):
    """Area and area centroid of planar (possibly triangle) quads, split along the 0-2 diagonal."""
    c0, c1, c2, c3 = (corners[:, k] for k in range(4))
    a1 = 0.5 * np.linalg.norm(np.cross(c1 - c0, c2 - c0), axis=1)
    a2 = 0.5 * np.linalg.norm(np.cross(c2 - c0, c3 - c0), axis=1)
    area = a1 + a2
    cen = (a1[:, None] * (c0 + c1 + c2) + a2[:, None] * (c0 + c2 + c3)) / (3.0 * area[:, None])
    return area, cen
