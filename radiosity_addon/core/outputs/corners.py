"""Values at the corners of a polygon mesh, gathered at each corner's own point.

corner_radiosity(result, mesh) -> (L,3) W/m^2 leaving each face corner on the side its normal
points to, from Result.radiosity_at: exact direct light and the final gather at the vertex, with
the corner's (shading) normal, evaluated just inside the corner's own face (PULL_EPS ray epsilons
towards its centre): a vertex on a crease or on a contact line (a wall's corner on the floor, a
floor vertex on a box's edge) lies on the other surface too, and each corner reads the side it
belongs to, as the corners of a Cycles bake do. Corners that share a vertex and a normal share one
gather point unless short probe rays show that they see different surroundings. Where the point still lies inside another object (most
of its rays reach one-sided backs), it is moved further, RETRY of the way, and gathered again.

side_scores(result) -> (F,2,3): for each face and side, the share of the light leaving it that
reaches another connected region of the scene, the share that reaches anything, and the share that
reaches something after a second bounce as well (1 inside a closed shape, small under an open sky):
what a viewer of that side can see, used to pick the side a one-value-per-corner output shows.
"""
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InvalidScene
from ..scene.regions import regions
from ..util import threads
from ..util.arrays import row_ids
from ..util.sampling import tangent_frames
from .shading import shown

PULL_EPS = 8.0
#: a corner's point moves in its triangle's plane (CornerMesh.corner_face_normal) where moving in the
#: tangent plane would go under the triangle at more than this slope (rounding, not under). Any real
#: slope counts: a flat-shaded non-planar quad's corners carry the polygon's normal, a degree or so
#: off their triangle's, and a point 8 epsilons in at a slope of 0.02 would sink 0.16 epsilons under
#: it, where its rays start behind its own triangle
UNDER_TOL = 1e-6
RETRY = (0.25, 0.6)
#: a corner whose shading normal is tilted from its triangle's takes no light from behind the
#: triangle (Cycles' diffuse surface; Result.light_behind), where that part is more than this share
#: of the cosine-weighted hemisphere, (1 - cos tilt) / 2 (below it, 3.6 degrees, it is left in)
CLIP_SHARE = 1e-3
#: probe rays (local frame: x, y tangent, z normal) and their reach, as a share of the distance
#: from a corner to its face's centre
PROBE_DIRECTIONS = np.array([(np.cos(a) * np.sin(e), np.sin(a) * np.sin(e), np.cos(e))
                             for e in (np.radians(45), np.radians(80)) for a in np.radians([0, 90, 180, 270])])
PROBE_REACH = 0.25


@dataclass
class CornerMesh:
    """A polygon mesh's corners in world space. corner_vertex, corner_poly: (L,) int; corner_pos,
    corner_normal: (L,3) (unit shading normals); poly_centroid (n_polys,3); poly_face (n_polys,)
    the core face of each polygon (-1: none, e.g. the original of a mesh whose modifiers changed its
    topology: its corners are then free points, and poly_reflectance / poly_emission (n_polys,3)
    give their material)."""
    corner_vertex: np.ndarray
    corner_poly: np.ndarray
    corner_pos: np.ndarray
    corner_normal: np.ndarray
    poly_centroid: np.ndarray
    poly_face: np.ndarray
    poly_reflectance: np.ndarray = None
    poly_emission: np.ndarray = None
    corner_target: np.ndarray = None      # (L,3) where each corner's point moves towards (default:
                                          # its polygon's centre; Blender: its loop triangle's)
    corner_face_normal: np.ndarray = None  # (L,3) unit geometric normal (either sign) of the triangle
                                          # each corner's point moves on: where moving in the tangent
                                          # plane would take it under that triangle (a concave smooth
                                          # surface), it moves in the triangle's plane instead
    textures: object = None               # shading.MeshTextures of these corners, or None: where a
                                          # polygon has one, its corners reflect the image's colour
    corner_backfacing: np.ndarray = None  # (L,) bool: the corner's shading normal points to the back
                                          # of the triangle it is baked on, corner_face_normal (then
                                          # oriented as the face's normal): Cycles shades such a point
                                          # from behind, where only directions on that side of the
                                          # triangle bring light; it is gathered there with the
                                          # triangle's reversed normal


def gather_points(mesh, eps, flip=False, probe=None):
    """(keys (L,), points (G,3), normals (G,3), polygons (G,), directions (G,3), planes (L,3)) of
    the unique gather points: corner -> keys[corner]; each point's polygon is the one of its corners
    whose centre is nearest; directions point from each gather point towards the centre of its faces
    (for retries); planes: each corner's triangle normal (mesh.corner_face_normal, on the normal's
    side), the plane light must arrive in front of, or (0, 0, 0) where the tilt leaves out less than
    CLIP_SHARE (or without triangle normals). flip: the back side (normals reversed), one bool or (L,)
    bool per corner.

    Every corner has its own point, PULL_EPS ray epsilons into its own face (within the tangent
    plane; with mesh.corner_face_normal, in the triangle's plane where the tangent plane would take
    it under the triangle). Corners that share a vertex and a normal share one gather point, the mean
    of theirs, unless `probe` (callable(points, normals, reach) -> (L,) int signature of what short rays from
    each point hit) tells them apart: at a contact line a floor corner under the box and one
    beside it see different things, as the corners of a Cycles bake do."""
    n = np.where(np.asarray(flip, dtype=bool).reshape(-1, 1), -mesh.corner_normal, mesh.corner_normal)
    pos = mesh.corner_pos
    target = mesh.poly_centroid[mesh.corner_poly] if mesh.corner_target is None else mesh.corner_target
    toward = target - pos
    toward -= np.einsum("ij,ij->i", toward, n)[:, None] * n              # stay in the tangent plane
    plane = np.zeros_like(n)
    if mesh.corner_face_normal is not None:          # ... unless that goes under the corner's triangle
        plane, g = behind_planes(n, mesh.corner_face_normal)
        under = np.einsum("ij,ij->i", toward, g) < -UNDER_TOL * np.linalg.norm(toward, axis=1)
        along = target - pos
        along -= np.einsum("ij,ij->i", along, g)[:, None] * g
        toward[under] = along[under]
    dist = np.linalg.norm(toward, axis=1)
    step = np.minimum(PULL_EPS * eps, 0.5 * dist)
    own = pos + (step / np.maximum(dist, 1e-300))[:, None] * toward
    cols = [mesh.corner_vertex, *np.round(n * 1e5).astype(np.int64).T]
    if probe is not None:
        cols.append(probe(own, n, PROBE_REACH * dist))
    key = row_ids(*cols)
    G = int(key.max()) + 1 if len(key) else 0
    count = np.bincount(key, minlength=G)[:, None]

    def mean(a):
        return np.stack([np.bincount(key, weights=a[:, c], minlength=G) for c in range(3)], axis=1) / count
    points = mean(own)
    nrm = mean(n)
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    # the face of each point: among the corners' polygons, the one whose centre is nearest
    c = mesh.poly_centroid[mesh.corner_poly]
    d2 = ((c - points[key]) ** 2).sum(axis=1)
    order = np.lexsort((d2, key))
    first = order[np.searchsorted(key[order], np.arange(G))]
    return key, points, nrm, mesh.corner_poly[first], mean(c) - points, plane


def behind_planes(normals, triangle_normals):
    """(planes (N,3), oriented (N,3)): the triangles' unit normals turned to the side of the unit
    shading normals (oriented), and the same where the tilt between the two leaves out more than
    CLIP_SHARE of the cosine-weighted hemisphere, (1 - cos tilt) / 2, else (0, 0, 0): the planes
    whose light from behind a point takes away (Result.light_behind), as Cycles' diffuse surface
    does."""
    c = np.einsum("ij,ij->i", triangle_normals, normals)
    g = triangle_normals * np.sign(c)[:, None]
    return np.where(((1 - np.abs(c)) / 2 > CLIP_SHARE)[:, None], g, 0.0), g


def probe_signature(rays, points, normals, reach):
    """(N,) int: a code of what PROBE_DIRECTIONS short rays (length `reach`) from each point see:
    the element side each one reaches first within reach, -2 for the back of a one-sided face, -1
    for nothing. Equal codes: the points see the same surroundings. Chunks of points in threads."""
    code = threads.chunk_map(lambda a, b: _probe_codes(rays, points[a:b], normals[a:b], reach[a:b]), len(points),
                             min_chunk=4096)
    return row_ids(*np.concatenate(code).T)


def _probe_codes(rays, points, normals, reach):
    """(N, len(PROBE_DIRECTIONS)) int: probe_signature's code of each ray."""
    t, b = tangent_frames(normals)
    d = (PROBE_DIRECTIONS[None, :, :1] * t[:, None] + PROBE_DIRECTIONS[None, :, 1:2] * b[:, None]
         + PROBE_DIRECTIONS[None, :, 2:] * normals[:, None])                    # (N,k,3)
    k = d.shape[1]
    o = np.repeat(points + rays.eps * normals, k, axis=0)
    e, s, dist, lost = rays.first_hit(o, d.reshape(-1, 3))
    return np.where(lost, -2, np.where((e >= 0) & (dist < np.repeat(reach, k)), 2 * e + s, -1)).reshape(-1, k)


def corner_radiosity(result, mesh, flip=False, progress=None, target_error=None, rays=None, contents="RADIANCE"):
    """(L,3) W/m^2 each corner of `mesh` (CornerMesh) shows on its normal's side (the back with
    flip=True; a backfacing corner, CornerMesh.corner_backfacing, the other way round with its
    triangle's normal, as Cycles shades a point whose normal points behind its triangle; contents:
    shading.shown, "RADIANCE" the exitance, "LIGHT" the irradiance; a textured
    polygon's corners reflect the image's colour at their UV), and (L,) bool: False where even the
    moved points lie inside objects.
    target_error, rays: the gather's adaptive target and first-pass rays (Result.irradiance_at)."""
    if len(mesh.corner_vertex) == 0:
        return np.zeros((0, 3)), np.zeros(0, dtype=bool)
    tracer = result.gatherer().rays
    if mesh.corner_backfacing is not None and np.any(mesh.corner_backfacing):
        back = np.asarray(mesh.corner_backfacing, dtype=bool)
        mesh = replace(mesh, corner_normal=np.where(back[:, None], mesh.corner_face_normal, mesh.corner_normal))
        flip = back ^ bool(flip)
    key, x, n, poly, toward, planes = gather_points(mesh, result.scene.ray_epsilon, flip,
                                                    lambda p, nn, reach: probe_signature(tracer, p, nn, reach))
    f = mesh.poly_face[poly]
    H, valid = result.irradiance_at(x, n, f, return_valid=True, progress=progress, target_error=target_error,
                                    rays=rays)
    for frac in RETRY:
        bad = np.flatnonzero(~valid)
        if not bad.size:
            break
        h, ok = result.irradiance_at(x[bad] + frac * toward[bad], n[bad], f[bad], return_valid=True,
                                     target_error=target_error, rays=rays)
        H[bad[ok]], valid[bad[ok]] = h[ok], True
        x[bad[ok]] += frac * toward[bad[ok]]
    # the irradiance is shared by a gather point's corners; each corner reflects it with its own
    # polygon's material (corners at a material border share a point, not a colour), less the light
    # from behind its own triangle where its normal is tilted from it
    H, valid = H[key], valid[key]
    tilted = np.flatnonzero(np.any(planes != 0, axis=1))
    if tilted.size:
        pair = row_ids(key[tilted], *np.round(planes[tilted] * 1e6).astype(np.int64).T)
        one = np.zeros(int(pair.max()) + 1, dtype=np.int64)
        one[pair] = tilted
        k = key[one]
        H[tilted] = np.maximum(H[tilted] - result.light_behind(x[k], n[k], planes[one], f[k])[pair], 0.0)
    scene = result.scene
    f = mesh.poly_face[mesh.corner_poly]
    n = np.where(np.asarray(flip, dtype=bool).reshape(-1, 1), -mesh.corner_normal, mesh.corner_normal)
    known = f >= 0
    side = (np.einsum("ij,ij->i", n, scene.face_normal[np.maximum(f, 0)]) < 0).astype(np.int64)
    emission, reflectance = np.zeros_like(H), np.zeros_like(H)
    emission[known] = scene.side_emission(f[known], side[known])
    reflectance[known] = scene.side_reflectance(f[known], side[known])
    if (~known).any():
        if mesh.poly_reflectance is None:
            raise InvalidScene("CornerMesh: polygons without a core face need poly_reflectance and poly_emission")
        p = mesh.corner_poly[~known]
        emission[~known], reflectance[~known] = mesh.poly_emission[p], mesh.poly_reflectance[p]
    texture = None if mesh.textures is None else mesh.textures.corner_reflectance(mesh.corner_poly)
    return shown(contents, H, emission, reflectance, texture), valid


def side_scores(result):
    """(F,2,3) per face and side: [share of its light reaching another connected region, share
    reaching anything, share reaching anything and then, reflected, anything again (sum_j F_ij
    hits_j: how closed its surroundings are)], area-weighted over the face's elements (0 for a side
    that does not exist). Computed once per result (two passes over the whole transport matrix)."""
    cached = getattr(result, "_side_scores", None)
    if cached is not None:
        return cached
    result._side_scores = out = _side_scores(result)
    return out


def _side_scores(result):
    scene, lay = result.scene, result.layout
    hits, same = result.transport.region_sums(regions(scene)[lay.face])
    caught = result.transport.matvec(hits[:, None])[:, 0]
    return np.stack([_side_means(result, v) for v in (hits - same, hits, caught)], axis=2)


def label_shares(result, labels):
    """(F,2) per face and side: the share of the light leaving it that reaches faces of another
    label (labels: (F,) int per face, e.g. the object each face belongs to), area-weighted over the
    face's elements (0 for a side that does not exist). One pass over the transport matrix."""
    hits, same = result.transport.region_sums(np.asarray(labels)[result.layout.face])
    return _side_means(result, hits - same)


def _side_means(result, v):
    """(F,2): the area-weighted mean over each face side's elements of per-patch values v (P,)."""
    scene, el, lay = result.scene, result.elements, result.layout
    out = np.zeros((scene.n_faces, 2))
    for side in (0, 1):
        sp = lay.side_patch[:, side]
        ok = sp >= 0
        w = el.area[ok]
        den = np.bincount(el.face[ok], weights=w, minlength=scene.n_faces)
        num = np.bincount(el.face[ok], weights=w * v[sp[ok]], minlength=scene.n_faces)
        out[:, side] = num / np.where(den > 0, den, 1.0)
    return out


def check_mesh(mesh, n_faces):
    L = len(mesh.corner_vertex)
    for name in ("corner_pos", "corner_normal"):
        a = getattr(mesh, name)
        if a.shape != (L, 3) or not np.isfinite(a).all():
            raise InvalidScene(f"CornerMesh.{name} must be a finite ({L},3) array")
    if (mesh.poly_face >= n_faces).any():
        raise InvalidScene("CornerMesh.poly_face refers to a face the scene does not have")
