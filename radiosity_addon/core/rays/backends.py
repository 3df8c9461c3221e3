"""Ray-tracing backends: Intel Embree through embreex (fast, batched), mathutils.bvhtree (portable
fallback inside Blender, one ray per Python call, much slower).

Both answer the same two queries on a fixed set of triangles:
- occluded(origins, directions, tfar) -> bool (N,): something is hit at 0 < t < tfar.
- intersect(origins, directions, tfar=None) -> (triangle index or -1, t) of the nearest hit (within
  tfar when given).
Directions must be unit vectors; t is in metres. Both faces of a triangle are hit (no culling).
Callers offset ray origins themselves (see Scene.ray_epsilon).
"""
import numpy as np

from ..errors import RayBackendUnavailable

BATCH = 1 << 20  # rays per embree call: bounds temporary memory to ~50 MB


def embree_available():
    try:
        import embreex.rtcore_scene  # noqa: F401
    except ImportError:
        return False
    return True


def mathutils_available():
    try:
        from mathutils.bvhtree import BVHTree  # noqa: F401
    except ImportError:
        return False
    return True


class EmbreeTracer:
    name = "embree"

    def __init__(self, triangles):
        from embreex import mesh_construction, rtcore_scene
        self._scene = rtcore_scene.EmbreeScene()
        tris = np.ascontiguousarray(triangles, dtype=np.float32)
        self._mesh = mesh_construction.TriangleMesh(self._scene, tris)
        self.rays_cast = 0

    def occluded(self, origins, directions, tfar):
        n = len(origins)
        out = np.empty(n, dtype=bool)
        for s in range(0, n, BATCH):
            e = min(n, s + BATCH)
            o = np.ascontiguousarray(origins[s:e], dtype=np.float32)
            d = np.ascontiguousarray(directions[s:e], dtype=np.float32)
            t = np.ascontiguousarray(tfar[s:e], dtype=np.float32)
            out[s:e] = self._scene.run(o, d, dists=t, query="OCCLUDED") != -1
        self.rays_cast += n
        return out

    def intersect(self, origins, directions, tfar=None):
        n = len(origins)
        prim = np.empty(n, dtype=np.int64)
        dist = np.empty(n, dtype=np.float64)
        for s in range(0, n, BATCH):
            e = min(n, s + BATCH)
            o = np.ascontiguousarray(origins[s:e], dtype=np.float32)
            d = np.ascontiguousarray(directions[s:e], dtype=np.float32)
            if tfar is None:
                res = self._scene.run(o, d, output=1)
            else:
                res = self._scene.run(o, d, dists=np.ascontiguousarray(tfar[s:e], dtype=np.float32), output=1)
            prim[s:e] = res["primID"]
            dist[s:e] = res["tfar"]
        dist[prim < 0] = np.inf
        self.rays_cast += n
        return prim, dist


class BVHTracer:
    """mathutils.bvhtree fallback (available inside Blender or after `import bpy`)."""
    name = "mathutils"

    def __init__(self, triangles):
        from mathutils import Vector
        from mathutils.bvhtree import BVHTree
        tris = np.asarray(triangles, dtype=np.float64)
        verts = tris.reshape(-1, 3).tolist()
        polys = np.arange(len(verts)).reshape(-1, 3).tolist()
        self._tree = BVHTree.FromPolygons(verts, polys, all_triangles=True, epsilon=0.0)
        self._vec = Vector
        self.rays_cast = 0

    def occluded(self, origins, directions, tfar):
        cast, V = self._tree.ray_cast, self._vec
        out = np.empty(len(origins), dtype=bool)
        for k, (o, d, t) in enumerate(zip(origins.tolist(), directions.tolist(), tfar.tolist())):
            out[k] = cast(V(o), V(d), t)[2] is not None
        self.rays_cast += len(origins)
        return out

    def intersect(self, origins, directions, tfar=None):
        cast, V = self._tree.ray_cast, self._vec
        prim = np.full(len(origins), -1, dtype=np.int64)
        dist = np.full(len(origins), np.inf)
        far = np.full(len(origins), np.inf) if tfar is None else np.asarray(tfar, dtype=np.float64)
        for k, (o, d, t) in enumerate(zip(origins.tolist(), directions.tolist(), far.tolist())):
            hit = cast(V(o), V(d)) if t == np.inf else cast(V(o), V(d), t)
            if hit[2] is not None:
                prim[k], dist[k] = hit[2], hit[3]
        self.rays_cast += len(origins)
        return prim, dist


BACKENDS = {"embree": EmbreeTracer, "mathutils": BVHTracer}


def backend_available(backend="auto"):
    """Whether `backend` ("auto", "embree", "mathutils") can trace rays here."""
    checks = {"embree": embree_available, "mathutils": mathutils_available}
    if backend == "auto":
        return any(check() for check in checks.values())
    return backend in checks and checks[backend]()


def make_tracer(triangles, backend="auto"):
    """A tracer over (T,3,3) triangles. backend: "auto" (embree, else mathutils), "embree", "mathutils"."""
    if backend == "auto":
        if embree_available():
            backend = "embree"
        elif mathutils_available():
            backend = "mathutils"
        else:
            raise RayBackendUnavailable(
                "no ray tracer: install embreex (linux-x64, windows-x64) or run inside Blender "
                "(mathutils.bvhtree); the 'analytic' form factors need no rays")
    if backend not in BACKENDS:
        raise ValueError(f"unknown ray backend {backend!r}; choose from auto, " + ", ".join(BACKENDS))
    if not backend_available(backend):
        raise RayBackendUnavailable(f"ray backend {backend!r} is not installed here")
    return BACKENDS[backend](triangles)
