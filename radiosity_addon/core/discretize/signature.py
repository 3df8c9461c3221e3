"""Where the light changes: a signature per element side, so that patches do not average across
shadow boundaries, contacts and crevices ("patches that follow the light").

light_signature() probes every element side at its centre, cheaply:
- its direct light (lights and small emitters, a few shadow samples), on a log scale in steps of
  DIRECT_STEP (a factor 2): lit and shadowed parts of a floor fall into different bins;
- how closed its surroundings are: the share of PROBE_RAYS cosine rays that hit something within
  the patch size, in quarters: the floor under a box, or a crevice, differs from the open floor;
- with a sky, the share of those rays that escape, in quarters.
clusters.cluster() then groups only element sides with the same signature, so a patch straddling a
box's footprint splits along it while a plain wall keeps its coarse patches.

refine_crevices() cuts the elements of coarse faces where another surface faces them closer than
their own size (a gap behind a cabinet, the floor of such a gap), so that the patches there are as
fine as the gap is wide (crevice_sides: 16 probe rays per element side).
"""
import numpy as np

from ..light.estimators import light_irradiance
from ..light.selection import bright_emitters
from ..light.sources import Sky
from ..scene.regions import regions
from ..util import threads
from ..util.colour import LUMINANCE
from ..util.sampling import cosine_world
from .elements import Elements
from .grid import area_centroid, grid_quads, grid_triangles
from .patchset import existing_sides, side_normals, single

PROBE_RAYS = 16
DIRECT_STEP = 1.0        # log2 units: bins of a factor 2
DIRECT_RANGE = 8         # bins below the brightest side; darker sides share the darkest bin
BLOCK = 32768            # element sides per block (blocks run in threads)


def light_signature(scene, elements, rays, size, seed=0):
    """(E,2) int64 signature of every element side (-1 where a side does not exist)."""
    sides = existing_sides(scene, elements)
    e, s = sides[:, 0], sides[:, 1]
    x = elements.centroid[e]
    n = side_normals(elements)[e, s]
    o = x + rays.eps * n
    emitters, _ = bright_emitters(scene, elements, single(scene, elements))
    lights = [light for light in scene.lights if not isinstance(light, Sky)]
    sky = any(isinstance(light, Sky) for light in scene.lights)
    lum = np.zeros(len(e))
    close = np.zeros(len(e))
    escape = np.zeros(len(e))

    def probe(a, b):
        # each block its own stream (keyed by its start): the same signature in any thread order
        sl, rng = slice(a, b), np.random.default_rng([seed, 31, a])
        if lights or emitters:
            D, _, _ = light_irradiance(x[sl], n[sl], o[sl], lights, emitters, rays, rng, 4)
            lum[sl] = D @ LUMINANCE
        d = cosine_world(n[sl], PROBE_RAYS, rng)
        k = d.shape[1]
        he, _, t, _ = rays.first_hit(np.repeat(o[sl], k, axis=0), d.reshape(-1, 3))
        close[sl] = ((he >= 0) & (t < size)).reshape(-1, k).mean(axis=1)
        escape[sl] = (he < 0).reshape(-1, k).mean(axis=1)
    threads.block_map(probe, len(e), BLOCK)
    top = lum.max() if len(lum) else 0.0
    if top > 0:
        level = np.floor(np.log2(np.maximum(lum, 1e-300) / top) / DIRECT_STEP)
        direct_bin = np.clip(level + DIRECT_RANGE, 0, DIRECT_RANGE).astype(np.int64)
    else:
        direct_bin = np.zeros(len(e), dtype=np.int64)
    close_bin = np.minimum((close * 4).astype(np.int64), 3)
    escape_bin = np.minimum((escape * 4).astype(np.int64), 3) if sky else np.zeros(len(e), dtype=np.int64)
    out = np.full((len(elements), 2), -1, dtype=np.int64)
    out[e, s] = (direct_bin * 4 + close_bin) * 4 + escape_bin
    return out


def signature_parts(signature):
    """(direct bin, enclosure bin, sky bin) of signatures made by light_signature."""
    return signature // 16, (signature // 4) % 4, signature % 4


# ------------------------------------------------------------------ crevices
#: an element side is in a crevice when this share of its probe rays hits another surface closer
#: than the element's diameter: a facing surface nearer than about 0.63 of it (the share is
#: 1 - (d / D)^2 for a parallel plate at distance d). Creases and a room's corners do not count
#: (FACING_COS): only slots, gaps and shallow wedges are cut
CREVICE_SHARE = 0.6
#: only hits on surfaces facing the side count: their normal within about 37 degrees of the
#: opposite of the side's (a 45-degree wedge, a cube resting on an edge, does not count)
FACING_COS = 0.8
#: the floor of a trench (a gap's bottom) is cut when this share of its probe rays hits surfaces
#: within reach that stand on opposite sides of it: the mean of their normals' components along
#: the side is below TRENCH_BALANCE (1 for a crease, 0.7 in a room's corner, 0 between two walls)
TRENCH_SHARE = 0.8
TRENCH_BALANCE = 0.4
#: ... and closer than this many patch sizes: a gap narrower than about 0.63 patches (the patches,
#: not only the elements, are too coarse for it)
CREVICE_REACH = 1.0
#: a side most of whose probe rays hit within this share of its diameter lies on a touching
#: surface (a contact, handled exactly by scene.contacts), and one that a facing surface reaches
#: this close lies where a shallow wedge closes (a cylinder lying on the floor: the wedge lift of
#: rays.element_rays handles it): neither is cut
TOUCH_REACH = 0.02
#: a back side this share of whose probe rays reach backs of its own mesh lies inside a closed object
INSIDE_SHARE = 0.75
#: elements in crevices are cut into 2 x 2 at most this many times (edges halved each time)
CREVICE_LEVELS = 2
#: the cuts stop before the elements would grow beyond this factor of their count
CREVICE_GROWTH = 2.0
#: only elements at least this share of the patch size across are probed and cut: the pieces of
#: faces coarser than the patches (a scaled cube's side, a wall of a few quads). Finer faces are
#: grouped into patches by clusters.cluster's 3-D grid, which their cutting would not refine
CREVICE_MIN = 0.5


def crevice_sides(scene, elements, rays, seed=0, candidates=None):
    """(E,2) bool: element sides that lie in a crevice (CREVICE_SHARE of PROBE_RAYS cosine
    rays from its centroid hit another surface within the element's diameter; the light there falls
    off over the crevice's width, which a patch as large as the element averages away: it then
    carries the light of the crevice's mouth deep into it). Only elements CREVICE_MIN of the patch
    size across or larger are probed; candidates: (E,) bool, a further restriction."""
    c = elements.corners
    diameter = np.maximum(np.linalg.norm(c[:, 2] - c[:, 0], axis=1), np.linalg.norm(c[:, 3] - c[:, 1], axis=1))
    large = diameter >= CREVICE_MIN * elements.patch_size
    candidates = large if candidates is None else candidates & large
    sides = existing_sides(scene, elements)
    sides = sides[candidates[sides[:, 0]]]
    out = np.zeros((len(elements), 2), dtype=bool)
    if not len(sides):
        return out
    e, s = sides[:, 0], sides[:, 1]
    x = elements.centroid[e]
    normals = side_normals(elements)
    n = normals[e, s]
    close = np.zeros(len(e))
    touch = np.zeros(len(e), dtype=bool)
    trench = np.zeros(len(e), dtype=bool)
    inside = np.zeros(len(e), dtype=bool)
    region = regions(scene)

    def probe(a, b):
        sl, rng = slice(a, b), np.random.default_rng([seed, 37, a])
        o, off = rays.lift(x[sl], n[sl])
        d = cosine_world(n[sl], PROBE_RAYS, rng)
        k = d.shape[1]
        he, hs, t, lost = rays.first_hit(np.repeat(o, k, axis=0), d.reshape(-1, 3), np.repeat(off, k))
        reach = np.repeat(diameter[e[sl]], k)
        # a surface facing the side (a gap's other wall), not one along it (a crease, a room's corner)
        m = normals[np.maximum(he, 0), hs]                    # the normals of the surfaces hit
        nk = np.repeat(n[sl], k, axis=0)
        mn = np.einsum("ij,ij->i", m, nk)
        near = (he >= 0) & ~lost & (t < np.minimum(reach, CREVICE_REACH * elements.patch_size))
        close[sl] = (near & (mn < -FACING_COS)).reshape(-1, k).mean(axis=1)
        # the floor of a trench: walls close on opposite sides (their normals along the side cancel),
        # not a crease or a room's corner (walls on one side)
        along = np.where(near[:, None], m - mn[:, None] * nk, 0.0).reshape(-1, k, 3).sum(axis=1)
        count = near.reshape(-1, k).sum(axis=1)
        trench[sl] = (count / k >= TRENCH_SHARE) & (np.linalg.norm(along, axis=1)
                                                     < TRENCH_BALANCE * np.maximum(count, 1))
        # touching: a contact, or a facing surface reaching the side (where a shallow wedge closes)
        at = ((he >= 0) & ~lost & (t < TOUCH_REACH * reach)).reshape(-1, k)
        touch[sl] = at.mean(axis=1) >= 0.5
        touch[sl] |= (at & (mn < -FACING_COS).reshape(-1, k)).any(axis=1)
        # a back side whose rays reach the backs of its own mesh is inside a closed object (a table
        # leg of a two-sided bake; the rest reach what touches its ends): nothing sees it, it is not cut
        own = (he >= 0) & (hs == 1) & (region[elements.face[np.maximum(he, 0)]]
                                       == np.repeat(region[elements.face[e[sl]]], k))
        inside[sl] = (s[sl] == 1) & (own.reshape(-1, k).mean(axis=1) >= INSIDE_SHARE)
    threads.block_map(probe, len(e), BLOCK)
    flag = ((close >= CREVICE_SHARE) | trench) & ~touch & ~inside
    out[e[flag], s[flag]] = True
    return out


def refine_crevices(scene, elements, make_rays, seed=0, rays=None):
    """(Elements, level (E,2) int, rays) with the elements in crevices (crevice_sides) cut into
    2 x 2 (triangles into 4), repeatedly (CREVICE_LEVELS), so a gap between a cabinet and a wall
    gets elements about as large as the gap is wide. make_rays(elements): the ElementRays of a set
    of elements (rays: those of `elements`, if at hand); the rays returned are those of the elements
    returned. Elements keep their face order (face_first). level: how many times each side was
    cut for being in a crevice (the other side of a cut element, the back of a wall behind a gap,
    keeps 0: clusters.cluster groups it as before)."""
    rays = make_rays(elements) if rays is None else rays
    level = np.zeros((len(elements), 2), dtype=np.int64)
    limit = CREVICE_GROWTH * len(elements)
    candidates = None
    for _ in range(CREVICE_LEVELS):
        flagged = crevice_sides(scene, elements, rays, seed, candidates)
        cut = flagged.any(axis=1)
        if not cut.any() or len(elements) + 3 * int(cut.sum()) > limit:
            break
        elements, level, new = _cut(scene, elements, level + flagged, cut)
        rays = make_rays(elements)
        candidates = new
    return elements, level, rays


def _cut(scene, elements, level, cut):
    """Elements with those in `cut` replaced by their 2 x 2 (quads) or 4 (triangles) pieces, the
    side levels (E,2) carried to the pieces, and which elements are new pieces."""
    tri = elements.is_triangle
    q, t = cut & ~tri, cut & tri
    keep = ~cut
    parts = [elements.corners[keep], grid_quads(elements.corners[q], 2, 2).reshape(-1, 4, 3),
             grid_triangles(elements.corners[t][:, :3], 2).reshape(-1, 4, 3)]
    src = np.concatenate([np.flatnonzero(keep), np.repeat(np.flatnonzero(q), 4), np.repeat(np.flatnonzero(t), 4)])
    new = np.concatenate([np.zeros(keep.sum(), dtype=bool), np.ones(4 * int(q.sum() + t.sum()), dtype=bool)])
    corners = np.concatenate(parts)
    order = np.argsort(elements.face[src], kind="stable")
    corners, src, new = corners[order], src[order], new[order]
    face = elements.face[src]
    area, centroid = area_centroid(corners)
    out = Elements(corners=corners, face=face, normal=elements.normal[src].copy(), area=area, centroid=centroid,
                   face_first=np.searchsorted(face, np.arange(scene.n_faces + 1)), patch_size=elements.patch_size)
    return out, level[src], new
