"""Scene: validated input arrays of the radiosity core.

Units and conventions
- vertices: (V,3) metres, world space.
- faces: sequence of vertex-index sequences (triangles, quads, planar n-gons). The front side is the
  counter-clockwise side (right-hand normal). A one-sided face emits and receives on its front only;
  its back is opaque and black (it blocks light but neither reflects nor emits); see two_sided.
- reflectance: (F,3) diffuse albedo per face, linear RGB, each in [0, 1). (F,) and (3,) broadcast.
- emission: (F,3) emitted radiosity (exitance) per face in W/m^2, linear RGB, >= 0. A Lambertian
  emitter of radiance L has exitance pi * L.
- lights: PointLight / SunLight / AreaLight / Sky objects (see light/sources.py); their direct light is
  computed at the receiving patches and then reflected like any other energy.
- two_sided: (F,) bool (or one bool for all faces). A two-sided face receives, reflects and emits on
  both sides (as Cycles shades every face); its back is its own surface, not a second, coincident
  face. back_reflectance / back_emission ((F,3), default: the front's) are its back side's (a
  Blender material mixing on Backfacing, e.g. a one-sided light). Only the clustered
  ("montecarlo"/"auto") path supports two-sided faces; the pairwise methods need one-sided ones.
"""
import itertools
import warnings

import numpy as np

from ..errors import InvalidScene, RadiosityWarning
from ..light.sources import validate_lights
from .geometry import plane_basis, project_2d, triangulate_2d

#: Vertices may deviate from their face's plane by this fraction of the face's size; the face is
#: then treated as planar (its Newell normal; a bilinear grid for quads). At 2e-3 the normal is
#: off by at most 2 mrad (a cosine error of 2e-6) and the area by less than 1e-5: harmless, and
#: measured data such as the Cornell box's red wall (bent by 1.4e-3) stays one quad.
PLANARITY_TOLERANCE = 2e-3
#: Faces bent by more than PLANARITY_TOLERANCE but at most this are split into triangles (with a
#: RadiosityWarning); beyond it the face is refused, as its triangulation would be arbitrary.
NONPLANAR_LIMIT = 0.05


class Scene:
    """Validated geometry, materials and lights. Derived per-face data is computed once here.

    Attributes (besides the inputs): face_normal (F,3) unit, face_area (F,) m^2,
    face_triangles: list of (k,3) vertex-index arrays (convex faces keep their polygon as one piece,
    listed in face_convex), scale: bounding-box diagonal in metres.
    """

    def __init__(self, vertices, faces, reflectance, emission, lights=(), two_sided=False, back_reflectance=None,
                 back_emission=None):
        self.vertices = _as_vertices(vertices)
        self.faces = _as_faces(faces, len(self.vertices))
        nf = len(self.faces)
        self.reflectance = _per_face(reflectance, nf, "reflectance")
        self.emission = _per_face(emission, nf, "emission")
        self.two_sided = _per_face_flag(two_sided, nf, "two_sided")
        self.back_reflectance = self.reflectance if back_reflectance is None else \
            _per_face(back_reflectance, nf, "back_reflectance")
        self.back_emission = self.emission if back_emission is None else _per_face(back_emission, nf, "back_emission")
        bad = np.flatnonzero((np.maximum(self.reflectance, self.back_reflectance) >= 1.0).any(axis=1))
        if bad.size:
            raise InvalidScene(
                f"reflectance must be below 1 (face {bad[0]} has {self.reflectance[bad[0]].tolist()}): "
                "a surface that reflects all light makes the radiosity system singular; use at most 0.999")
        for name, arr in (("reflectance", self.reflectance), ("emission", self.emission),
                          ("back_reflectance", self.back_reflectance), ("back_emission", self.back_emission)):
            neg = np.flatnonzero((arr < 0).any(axis=1))
            if neg.size:
                raise InvalidScene(f"{name} must be >= 0 (face {neg[0]} has {arr[neg[0]].tolist()})")
        self.lights = validate_lights(lights)
        lo, hi = self.vertices.min(axis=0), self.vertices.max(axis=0)
        self.scale = float(np.linalg.norm(hi - lo))
        if not self.scale > 0:
            raise InvalidScene("scene has zero extent")
        self._face_geometry()

    # ------------------------------------------------------------------ geometry per face
    def _face_geometry(self):
        """Normals, areas, convexity and triangles of every face, batched over faces of one vertex
        count (a 100k-face mesh in about a second); non-convex or bent faces are triangulated one
        by one. The first face (in order) that fails a check is reported."""
        nf = len(self.faces)
        self.face_normal = np.zeros((nf, 3))
        self.face_area = np.zeros(nf)
        self.face_convex = np.zeros(nf, dtype=bool)
        planar = np.zeros(nf, dtype=bool)
        min_area = (self.scale * 1e-9) ** 2
        sizes = np.fromiter((len(idx) for idx in self.faces), dtype=np.int64, count=nf)
        problems = []                          # (face, message) of the first failure in each group
        for k in np.unique(sizes):
            fs = np.flatnonzero(sizes == k)
            idx = np.array([self.faces[f] for f in fs], dtype=np.int64)           # (m,k)
            poly = self.vertices[idx]                                             # (m,k,3)
            nvec = np.cross(poly, np.roll(poly, -1, axis=1)).sum(axis=1)
            twice = np.linalg.norm(nvec, axis=1)
            area = 0.5 * twice
            degenerate = ~(area > min_area)
            normal = nvec / np.where(degenerate, 1.0, twice)[:, None]
            size = np.ptp(poly, axis=1).max(axis=1)
            dev = np.abs(np.einsum("mkj,mj->mk", poly - poly.mean(axis=1, keepdims=True), normal)).max(axis=1)
            bad = np.flatnonzero(degenerate | (dev > NONPLANAR_LIMIT * size))
            if bad.size:
                f, i = fs[bad[0]], bad[0]
                problems.append((f, f"face {f} is degenerate (area {area[i]:.3g} m^2); remove it before baking"
                                 if degenerate[i] else
                                 f"face {f} is not planar: a vertex lies {dev[i]:.3g} m off its plane (face size "
                                 f"{size[i]:.3g} m); triangulate non-planar faces before baking"))
                continue
            self.face_normal[fs] = normal
            self.face_area[fs] = area
            planar[fs] = dev <= PLANARITY_TOLERANCE * size
            if k == 3:
                self.face_convex[fs] = planar[fs]
                continue
            t, b = plane_basis(normal)
            p2 = np.stack([np.einsum("mkj,mj->mk", poly, t), np.einsum("mkj,mj->mk", poly, b)], axis=2)  # (m,k,2)
            o, a, c = p2, np.roll(p2, -1, axis=1), np.roll(p2, -2, axis=1)
            turn = (a[..., 0] - o[..., 0]) * (c[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (c[..., 0] - o[..., 0])
            scale2 = np.ptp(p2, axis=1).max(axis=1) ** 2
            self.face_convex[fs] = planar[fs] & (turn >= -1e-12 * scale2[:, None]).all(axis=1)
        if problems:
            raise InvalidScene(min(problems)[1])
        self.face_triangles = []
        fans = {}
        for f, idx in enumerate(self.faces):
            if self.face_convex[f]:
                k = len(idx)
                if k not in fans:
                    fans[k] = np.stack([np.zeros(k - 2, int), np.arange(1, k - 1), np.arange(2, k)], axis=1)
                tri = fans[k]
            else:
                try:
                    tri = triangulate_2d(project_2d(self.vertices[idx], self.face_normal[f]))
                except ValueError:
                    raise InvalidScene(f"face {f} is self-intersecting; fix it before baking") from None
            self.face_triangles.append(idx[tri])
        bent = np.flatnonzero(~planar)
        if bent.size:
            warnings.warn(f"{len(bent)} slightly non-planar face(s) (first: face {bent[0]}) were split into "
                          "triangles", RadiosityWarning, stacklevel=3)

    @property
    def n_faces(self):
        return len(self.faces)

    @property
    def ray_epsilon(self):
        """Ray-origin offset in metres: relative to the scene's size and coordinate magnitude, so it
        stays above float32 spacing (embree works in float32) and far below modelled gaps."""
        return 1e-5 * self.scale + 2e-6 * float(np.abs(self.vertices).max())

    def has_light(self):
        return bool(self.emission.any() or (self.two_sided[:, None] & (self.back_emission > 0)).any()
                    or any(light.is_nonzero() for light in self.lights))

    def side_emission(self, faces, sides):
        """(N,3) exitance W/m^2 of face sides (side 1: the back, dark unless the face is two-sided)."""
        back = np.where(self.two_sided[faces][:, None], self.back_emission[faces], 0.0)
        return np.where((np.asarray(sides) == 1)[:, None], back, self.emission[faces])

    def side_reflectance(self, faces, sides):
        """(N,3) reflectance of face sides (side 1: the back)."""
        return np.where((np.asarray(sides) == 1)[:, None], self.back_reflectance[faces], self.reflectance[faces])

    def __repr__(self):
        return (f"Scene({len(self.vertices)} vertices, {self.n_faces} faces, {len(self.lights)} lights, "
                f"size {self.scale:.3g} m)")


def _as_vertices(vertices):
    try:
        v = np.asarray(vertices, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidScene(f"vertices must be a (V,3) array of numbers: {exc}") from None
    if v.ndim != 2 or v.shape[1] != 3:
        raise InvalidScene(f"vertices must have shape (V,3), got {v.shape}")
    if len(v) == 0:
        raise InvalidScene("scene is empty: no vertices")
    bad = np.flatnonzero(~np.isfinite(v).all(axis=1))
    if bad.size:
        raise InvalidScene(f"vertex {bad[0]} is not finite: {v[bad[0]].tolist()}")
    return v


def _as_faces(faces, nv):
    """Each face as an int64 index array, validated. All faces at once (100k faces in about 0.4 s
    instead of 4-9 s); any problem found sends them through the face-by-face check that names it."""
    try:
        faces = list(faces)
    except TypeError:
        raise InvalidScene("faces must be a sequence of vertex-index sequences") from None
    if not faces:
        raise InvalidScene("scene is empty: no faces")
    fast = _faces_at_once(faces, nv)
    return fast if fast is not None else _faces_one_by_one(faces, nv)


def _faces_at_once(faces, nv):
    """The faces as int64 arrays, or None when any face is malformed (the slow path says which)."""
    if any(isinstance(f, (str, bytes)) for f in faces):
        return None
    try:
        counts = np.fromiter((len(f) for f in faces), dtype=np.int64, count=len(faces))
        flat = np.fromiter(itertools.chain.from_iterable(faces), dtype=np.float64, count=int(counts.sum()))
    except (TypeError, ValueError):
        return None
    if counts.min() < 3 or not np.all(flat == np.round(flat)) or flat.min() < 0 or flat.max() >= nv:
        return None
    idx = flat.astype(np.int64)
    starts = np.cumsum(counts) - counts
    for k in np.unique(counts):                       # repeated vertices, one face length at a time
        rows = np.sort(idx[starts[counts == k][:, None] + np.arange(k)], axis=1)
        if (rows[:, 1:] == rows[:, :-1]).any():
            return None
    return np.split(idx, starts[1:])


def _faces_one_by_one(faces, nv):
    out = []
    for f, face in enumerate(faces):
        try:
            idx = np.asarray(face, dtype=np.float64)
        except (TypeError, ValueError):
            raise InvalidScene(f"face {f} is not a sequence of vertex indices") from None
        if idx.ndim != 1 or len(idx) < 3:
            raise InvalidScene(f"face {f} needs at least 3 vertex indices, got {np.shape(face)}")
        if not np.all(idx == np.round(idx)) or idx.min() < 0 or idx.max() >= nv:
            raise InvalidScene(f"face {f} has vertex indices outside 0..{nv - 1}: {list(face)}")
        idx = idx.astype(np.int64)
        if len(np.unique(idx)) != len(idx):
            raise InvalidScene(f"face {f} repeats a vertex: {idx.tolist()}")
        out.append(idx)
    return out


def _per_face_flag(values, nf, name):
    a = np.asarray(values)
    if a.ndim == 0:
        a = np.full(nf, bool(a))
    if a.shape != (nf,) or a.dtype.kind not in "bui":
        raise InvalidScene(f"{name} must be one bool or one per face ({nf},), got shape {a.shape}")
    return a.astype(bool)


def _per_face(values, nf, name):
    try:
        a = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidScene(f"{name} must be numeric: {exc}") from None
    if a.ndim == 0:
        a = np.full((nf, 3), float(a))
    elif a.shape == (3,) and nf != 3:
        a = np.broadcast_to(a, (nf, 3))
    elif a.shape == (nf,):
        a = np.repeat(a[:, None], 3, axis=1)
    if a.shape != (nf, 3):
        raise InvalidScene(f"{name} must have shape ({nf},3) (one RGB triple per face), got {a.shape}")
    bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
    if bad.size:
        raise InvalidScene(f"{name} of face {bad[0]} is not finite: {a[bad[0]].tolist()}")
    return np.ascontiguousarray(a, dtype=np.float64)
