"""Small scene builders for the tests: polygons (squares, discs), one- and two-polygon scenes,
polygons added one by one, axis-aligned boxes, grids, the furnace room, and per-corner meshes.

Every face gets its own vertices unless a grid shares them; faces are one-sided unless marked."""
import numpy as np

from radiosity_addon.core import Scene

#: The unit square in the plane z = 0, counter-clockwise seen from +z.
UNIT_SQUARE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)


def square(z=0.0, size=1.0, up=True, x0=0.0, y0=0.0):
    """Axis-aligned square in the plane z, facing +z (up) or -z."""
    s = size
    p = [(x0, y0, z), (x0 + s, y0, z), (x0 + s, y0 + s, z), (x0, y0 + s, z)]
    return np.array(p if up else p[::-1], float)


def disc(radius, z, n=96, up=True):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    p = np.stack([radius * np.cos(t), radius * np.sin(t), np.full(n, z)], axis=1)
    return p if up else p[::-1]


def square_scene(vertices=UNIT_SQUARE, faces=([0, 1, 2, 3],), reflectance=((0.5, 0.5, 0.5),), emission=((1, 1, 1),),
                 lights=()):
    """A one-face Scene, the unit square (grey, emitting 1), with any of its arguments replaced."""
    return Scene(vertices, list(faces), reflectance, emission, lights)


def two_polygon_scene(receiver, emitter, emitter_exitance=1.0, lights=()):
    """Black receiver polygon and an emitting, black emitter polygon (each (n,3), CCW = front)."""
    receiver, emitter = np.asarray(receiver, float), np.asarray(emitter, float)
    V = np.concatenate([receiver, emitter])
    faces = [list(range(len(receiver))), list(range(len(receiver), len(V)))]
    return Scene(V, faces, np.zeros((2, 3)), [[0, 0, 0], [emitter_exitance] * 3], lights)


class SceneBuilder:
    def __init__(self):
        self.V, self.F, self.rho, self.em, self.two = [], [], [], [], []

    def face(self, poly, rho=0.5, emission=0.0, two_sided=False):
        s = len(self.V)
        self.V.extend(np.asarray(poly, float).tolist())
        self.F.append(list(range(s, s + len(poly))))
        self.rho.append(np.broadcast_to(rho, 3).tolist())
        self.em.append(np.broadcast_to(emission, 3).tolist())
        self.two.append(two_sided)
        return len(self.F) - 1

    def grid(self, x0, x1, y0, y1, z, n, rho=0.5, emission=0.0, up=True, two_sided=False):
        """A horizontal n x n grid of quads sharing vertices; returns its face indices."""
        xs, ys = np.linspace(x0, x1, n + 1), np.linspace(y0, y1, n + 1)
        s = len(self.V)
        self.V.extend([(x, y, z) for y in ys for x in xs])
        first = len(self.F)
        for j in range(n):
            for i in range(n):
                a = s + j * (n + 1) + i
                q = [a, a + 1, a + n + 2, a + n + 1]
                self.F.append(q if up else q[::-1])
                self.rho.append(np.broadcast_to(rho, 3).tolist())
                self.em.append(np.broadcast_to(emission, 3).tolist())
                self.two.append(two_sided)
        return np.arange(first, len(self.F))

    def box(self, lo, hi, rho=0.5, emission=0.0, outward=True, skip=()):
        """Axis-aligned box; skip: names of faces to leave out ('bottom', 'top', ...)."""
        (x0, y0, z0), (x1, y1, z1) = lo, hi
        faces = {
            "bottom": [(x0, y0, z0), (x0, y1, z0), (x1, y1, z0), (x1, y0, z0)],
            "top": [(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)],
            "front": [(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)],
            "back": [(x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0)],
            "left": [(x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0)],
            "right": [(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)],
        }
        out = {}
        for name, poly in faces.items():
            if name not in skip:
                out[name] = self.face(poly if outward else poly[::-1], rho, emission)
        return out

    def uv_sphere(self, centre, r, segments=24, rings=12, rho=0.5, emission=0.0, two_sided=False):
        """A UV sphere (outward, sharing vertices; triangle fans at the poles, quads between, as
        Blender's primitive): its poles lie at centre -/+ r along z. Returns its face indices."""
        c = np.asarray(centre, float)
        s = len(self.V)
        phi = np.linspace(0, 2 * np.pi, segments, endpoint=False)
        theta = np.linspace(0, np.pi, rings + 1)[1:-1]                       # from the top, inner rings
        self.V.append((c + (0, 0, r)).tolist())
        for t in theta:
            self.V.extend((c + r * np.stack([np.sin(t) * np.cos(phi), np.sin(t) * np.sin(phi),
                                             np.full(segments, np.cos(t))], 1)).tolist())
        self.V.append((c - (0, 0, r)).tolist())
        top, bottom = s, s + 1 + segments * len(theta)

        def ring(k, i):
            return s + 1 + k * segments + i % segments
        polys = [[top, ring(0, i), ring(0, i + 1)] for i in range(segments)]
        for k in range(len(theta) - 1):
            polys += [[ring(k, i), ring(k + 1, i), ring(k + 1, i + 1), ring(k, i + 1)] for i in range(segments)]
        polys += [[ring(len(theta) - 1, i), bottom, ring(len(theta) - 1, i + 1)] for i in range(segments)]
        first = len(self.F)
        for q in polys:
            self.F.append(q)
            self.rho.append(np.broadcast_to(rho, 3).tolist())
            self.em.append(np.broadcast_to(emission, 3).tolist())
            self.two.append(two_sided)
        return np.arange(first, len(self.F))

    def octahedron(self, centre, r, rho=0.5):
        """Eight outward triangles |x| + |y| + |z| = r about centre (separate vertices per face)."""
        c = np.asarray(centre, dtype=float)
        for sx in (1, -1):
            for sy in (1, -1):
                for sz in (1, -1):
                    tri = [c + r * sx * np.eye(3)[0], c + r * sy * np.eye(3)[1], c + r * sz * np.eye(3)[2]]
                    if np.dot(np.cross(tri[1] - tri[0], tri[2] - tri[0]), (sx, sy, sz)) < 0:
                        tri = tri[::-1]
                    self.face(tri, rho=rho)

    def scene(self, lights=()):
        return Scene(np.array(self.V), self.F, np.array(self.rho), np.array(self.em), lights,
                     two_sided=np.array(self.two, dtype=bool))


def furnace_scene():
    """Closed 2 m room (inward) with: a box standing on the floor (bottom face touching it), a second
    box intersecting the first, a plate 1 mm above the floor (a crevice), a box against the wall.
    Every face emits 1 and reflects 0.5: B = 2 at every point, whatever the occlusion."""
    b = SceneBuilder()
    b.grid(0, 2, 0, 2, 0.0, 6, rho=0.5, emission=1.0)                  # floor, tessellated
    b.box((0, 0, 0), (2, 2, 2), rho=0.5, emission=1.0, outward=False, skip=("bottom",))
    b.box((0.3, 0.3, 0.0), (0.8, 0.8, 0.5), rho=0.5, emission=1.0)
    b.box((0.6, 0.6, 0.3), (1.0, 1.1, 0.9), rho=0.5, emission=1.0)      # intersects the first box
    b.face([(1.2, 1.2, 1e-3), (1.8, 1.2, 1e-3), (1.8, 1.8, 1e-3), (1.2, 1.8, 1e-3)], 0.5, 1.0, two_sided=True)
    b.box((1.5, 0.2, 0.5), (2.0, 0.6, 1.2), rho=0.5, emission=1.0)      # touches the wall x = 2
    return b.scene()


def points_on_face(scene, f, n, rng, margin=0.0):
    """n random points on face f (a convex quad or triangle), kept `margin` (0..0.5, in the face's
    parameters) away from its edges."""
    v = scene.vertices[scene.faces[f]]
    u, w = margin + (1 - 2 * margin) * rng.random((2, n))
    if len(v) == 3:
        flip = u + w > 1
        u, w = np.where(flip, 1 - u, u), np.where(flip, 1 - w, w)
        return v[0] + u[:, None] * (v[1] - v[0]) + w[:, None] * (v[2] - v[0])
    return ((1 - u) * (1 - w))[:, None] * v[0] + (u * (1 - w))[:, None] * v[1] + (u * w)[:, None] * v[2] \
        + ((1 - u) * w)[:, None] * v[3]


def corner_mesh(scene, faces=None, flat=True):
    """A CornerMesh of the scene's own faces (all, or `faces`): corners at the face vertices with
    the face normal (flat) or the mean normal of the faces sharing the vertex (smooth)."""
    from radiosity_addon.core.outputs.corners import CornerMesh
    faces = np.arange(scene.n_faces) if faces is None else np.asarray(faces)
    cv = np.concatenate([scene.faces[f] for f in faces])
    cp = np.repeat(np.arange(len(faces)), [len(scene.faces[f]) for f in faces])
    n = scene.face_normal[faces][cp]
    if not flat:
        acc = np.zeros((len(scene.vertices), 3))
        np.add.at(acc, cv, n)
        n = acc[cv] / np.linalg.norm(acc[cv], axis=1, keepdims=True)
    centroid = np.array([scene.vertices[scene.faces[f]].mean(axis=0) for f in faces])
    return CornerMesh(cv, cp, scene.vertices[cv], n, centroid, faces.astype(np.int64))


def rect_uv(n_corners, u0, v0, u1, v1):
    """UVs (k,2) mapping a quad's corners 0..3 to the rectangle's corners (u0,v0), (u1,v0), (u1,v1),
    (u0,v1) (a triangle: the first three)."""
    return np.array([(u0, v0), (u1, v0), (u1, v1), (u0, v1)])[:n_corners]


def uv_mesh(scene, faces, uvs):
    """Per-corner arrays of the scene's faces `faces` (flat normals) with UVs `uvs` (one (k,2) per
    face), polygons triangulated as fans: dict(uv, corner_pos, corner_normal, corner_poly,
    triangles, poly_face), the first five as texels.rasterize takes them."""
    faces = np.asarray(faces)
    cv = np.concatenate([scene.faces[f] for f in faces])
    k = np.array([len(scene.faces[f]) for f in faces])
    first = np.cumsum(k) - k
    tris = np.array([(s, s + a, s + a + 1) for s, m in zip(first, k) for a in range(1, m - 1)], dtype=np.int64)
    cp = np.repeat(np.arange(len(faces)), k)
    return dict(uv=np.concatenate(uvs).astype(float), corner_pos=scene.vertices[cv],
                corner_normal=scene.face_normal[faces][cp], corner_poly=cp, triangles=tris,
                poly_face=faces.astype(np.int64))


def random_face_points(scene, n, rng):
    """n points on random faces: (points (n,3), normals (n,3): the face normal, flipped at random on
    two-sided faces, faces (n,))."""
    f = rng.integers(0, scene.n_faces, n)
    x = np.concatenate([points_on_face(scene, k, 1, rng) for k in f])
    side = np.where(scene.two_sided[f] & (rng.random(len(f)) < 0.5), -1.0, 1.0)
    return x, scene.face_normal[f] * side[:, None], f


#: the keys of a uv_mesh that rasterize takes, in its order
MESH_KEYS = ("uv", "corner_pos", "corner_normal", "corner_poly", "triangles")


def raster(mesh, W, H, **kw):
    """core.outputs.texels.rasterize of a uv_mesh into a W x H image."""
    from radiosity_addon.core.outputs.texels import rasterize
    return rasterize(*(mesh[k] for k in MESH_KEYS), W, H, **kw)


def uv_quads(*quads):
    """A scene of planar quads (corners, UV rectangle (u0, v0, u1, v1)) -> (scene, uv_mesh)."""
    b = SceneBuilder()
    for corners, _ in quads:
        b.face(corners)
    scene = b.scene()
    return scene, uv_mesh(scene, range(len(quads)), [rect_uv(4, *r) for _, r in quads])
