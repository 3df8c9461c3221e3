"""Elements: the convex pieces of the scene's faces that rays hit, that patches are made of and that
the final gather reads near a point.

make_elements(scene, size) cuts every face into convex pieces whose edges are at most `size` metres
(faces already smaller stay whole), stored like patches (Elements: corners (E,4,3), a
triangle repeats its last corner):
- convex quads: a bilinear m1 x m2 grid, m from the edge lengths (as discretize.uniform.subdivide does);
- triangles: longest-edge bisection (Rivara) until every edge is at most `size`; the smallest angle
  never falls below half the triangle's own, so pieces do not become slivers, and a long thin
  triangle is cut across its length only;
- convex n-gons (cylinder caps): a star of triangles around the centroid (not a fan from one
  vertex, whose pieces are slivers), then bisection;
- concave and bent faces: the Scene's triangulation, then bisection.
Elements are ordered by face: face f owns face_first[f]:face_first[f+1].
"""
from dataclasses import dataclass

import numpy as np

from .grid import area_centroid, divisions, grid_quads


@dataclass
class Elements:
    """Convex pieces of the scene's faces as bilinear quads (a triangle repeats its last corner)."""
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



def _bisect(tris, face, size):
    """Longest-edge bisection of triangles (T,3,3) until no edge exceeds `size`; CCW kept."""
    done_t, done_f = [], []
    limit = size * (1 + 1e-9)
    while len(tris):
        e = np.linalg.norm(tris[:, [1, 2, 0]] - tris, axis=2)        # edge k runs from vertex k to k+1
        k = e.argmax(axis=1)
        split = e[np.arange(len(tris)), k] > limit
        done_t.append(tris[~split])
        done_f.append(face[~split])
        t, f, k = tris[split], face[split], k[split]
        if not len(t):
            break
        r = np.arange(len(t))
        a, b, c = t[r, k], t[r, (k + 1) % 3], t[r, (k + 2) % 3]
        m = 0.5 * (a + b)
        tris = np.concatenate([np.stack([a, m, c], axis=1), np.stack([m, b, c], axis=1)])
        face = np.concatenate([f, f])
    return np.concatenate(done_t), np.concatenate(done_f)


def _face_triangles(scene):
    """(T,3,3) triangles and their faces for every face that is not a convex quad: triangles as they
    are, convex n-gons as a star around the centroid, the rest as the Scene triangulated them."""
    tris, faces = [], []
    for f, idx in enumerate(scene.faces):
        n = len(idx)
        if n == 4 and scene.face_convex[f]:
            continue
        if n == 3 or not scene.face_convex[f]:
            t = scene.vertices[scene.face_triangles[f]]
        else:
            v = scene.vertices[idx]
            c = v.mean(axis=0)
            t = np.stack([np.broadcast_to(c, v.shape), v, np.roll(v, -1, axis=0)], axis=1)
        tris.append(t)
        faces.append(np.full(len(t), f))
    if not tris:
        return np.zeros((0, 3, 3)), np.zeros(0, dtype=np.int64)
    return np.concatenate(tris), np.concatenate(faces)


def make_elements(scene, size):
    """Cut every face of `scene` into convex elements with edges <= size (metres); see the module."""
    quad_f = np.array([f for f, idx in enumerate(scene.faces) if len(idx) == 4 and scene.face_convex[f]],
                      dtype=np.int64)
    qv = np.array([scene.vertices[scene.faces[f]] for f in quad_f]).reshape(-1, 4, 3)
    m1, m2, _ = divisions(qv, np.zeros((0, 3, 3)), size)
    corners, faces = [], []
    for a, b in {(int(x), int(y)) for x, y in zip(m1, m2)}:
        sel = (m1 == a) & (m2 == b)
        corners.append(grid_quads(qv[sel], a, b).reshape(-1, 4, 3))
        faces.append(np.repeat(quad_f[sel], a * b))
    tris, tface = _face_triangles(scene)
    if len(tris):
        tris, tface = _bisect(tris, tface, size)
        corners.append(np.concatenate([tris, tris[:, 2:3]], axis=1))
        faces.append(tface)
    corners = np.concatenate(corners)
    face = np.concatenate(faces)
    order = np.argsort(face, kind="stable")
    corners, face = corners[order], face[order]
    area, centroid = area_centroid(corners)
    keep = area > 0
    corners, face, area, centroid = corners[keep], face[keep], area[keep], centroid[keep]
    normal = scene.face_normal[face].copy()
    bent = ~scene.face_convex[face] & (np.array([len(i) for i in scene.faces])[face] > 3)
    if bent.any():          # pieces of triangulated (possibly bent) faces carry their own plane
        nt = np.cross(corners[bent, 1] - corners[bent, 0], corners[bent, 2] - corners[bent, 0])
        normal[bent] = nt / np.linalg.norm(nt, axis=1, keepdims=True)
    face_first = np.searchsorted(face, np.arange(scene.n_faces + 1))
    return Elements(corners=corners, face=face, normal=normal, area=area, centroid=centroid,
                   face_first=face_first, patch_size=float(size))
