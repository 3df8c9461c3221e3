"""Meshes -> core faces: MeshPart and Extracted, mesh arrays, corner normals, polygon geometry, the
core faces (bent polygons fanned), the _Builder that accumulates them, the original corners.

The world space of the evaluated, modified meshes is used as is.
Two-sided mode marks every face two-sided (Scene(two_sided=...): it receives, reflects and emits on
both sides, as in Cycles); for the pairwise form factors, which need one-sided faces, every face
is passed twice instead (as is and reversed). Per mesh, the corners' world positions and shading
normals (Blender's corner normals: flat, smooth, sharp edges, custom normals) are kept for the
final gather at the corners (core.outputs.corners).
"""
from dataclasses import dataclass, field, replace

import bpy
import numpy as np

from ...core import Scene
from ...core.outputs.corners import CornerMesh
from ...core.scene.scene import PLANARITY_TOLERANCE
from ...core.outputs.shading import MeshTextures, Texture, srgb_to_linear
from .materials import _image_texels, base_color_texture, face_texture_means, material_properties

MAX_REFLECTANCE = 0.999
#: Faces smaller than this fraction of their object's size squared are skipped as degenerate.
DEGENERATE_AREA = 1e-12


@dataclass
class MeshPart:
    """One visible mesh's polygons in the core scene."""
    obj: bpy.types.Object        # original object (None for an instance: takes part, not written)
    n_polys: int
    poly_offset: int             # first global polygon index
    corner_pos: np.ndarray       # (L,3) world position of every face corner of the evaluated mesh
    corner_vert: np.ndarray      # (L,) vertex index per corner
    corner_edge: np.ndarray      # (L,) edge index per corner
    loop_start: np.ndarray       # (n_polys,)
    loop_total: np.ndarray       # (n_polys,)
    poly_normal: np.ndarray      # (n_polys,3) world space
    poly_area: np.ndarray        # (n_polys,) m^2, world space
    material_index: np.ndarray   # (n_polys,)
    sharp_edge: np.ndarray       # (E,) bool
    matches_original: bool       # evaluated topology == obj.data topology
    corner_normal: np.ndarray = None   # (L,3) world-space unit shading normal of every corner
    poly_face: np.ndarray = None       # (n_polys,) core face of each polygon (its front), -1 if skipped
    poly_reflectance: np.ndarray = None    # (n_polys,3)
    poly_emission: np.ndarray = None       # (n_polys,3) W/m^2
    original: CornerMesh = None    # the original mesh's corners when modifiers changed the topology
    original_poly: np.ndarray = None   # (L_original,) evaluated polygon each of them is baked on, -1: at its
                                       # original vertex (origins.map_corners)
    original_exact: np.ndarray = None  # (L_original,) bool: found through an exact vertex copy
    corner_target: np.ndarray = None   # (L,3) centre of the loop triangle each corner is baked on
    corner_plane: np.ndarray = None    # (L,3) unit normal of that triangle, oriented as Blender's face normal
    skipped: int = 0             # degenerate polygons left out
    textures: MeshTextures = None  # image textures of its polygons (at the evaluated corners)

    def corner_mesh(self):
        """The core.outputs.corners.CornerMesh of this mesh's corners (the original mesh's when modifiers
        changed its topology, placed on the evaluated surface by origins.map_corners)."""
        if not self.matches_original:
            return self.original
        poly_of = np.repeat(np.arange(self.n_polys), self.loop_total)
        centroid = np.stack([np.bincount(poly_of, weights=self.corner_pos[:, k], minlength=self.n_polys)
                             for k in range(3)], axis=1) / np.maximum(self.loop_total, 1)[:, None]
        return CornerMesh(self.corner_vert, poly_of, self.corner_pos, self.corner_normal, centroid,
                          self.poly_face, self.poly_reflectance, self.poly_emission, self.corner_target,
                          corner_face_normal=self.corner_plane, textures=self.textures,
                          corner_backfacing=backfacing(self.corner_normal, self.corner_plane))


@dataclass
class Extracted:
    scene: Scene
    parts: list                       # MeshPart per visible mesh
    targets: list                     # the MeshParts to write (selected meshes)
    face_poly: np.ndarray             # (F,) global polygon index of each core face
    face_side: np.ndarray             # (F,) 0 = the side the normal points to, 1 = the back side
    two_sided: bool                   # both sides baked (natively, or as duplicated faces)
    one_sided_area: float             # m^2, each polygon counted once
    reports: list = field(default_factory=list)


def _mesh_arrays(matrix, mesh):
    def get(coll, attr, n, dtype, width=1):
        a = np.empty(n * width, dtype=dtype)
        coll.foreach_get(attr, a)
        return a.reshape(n, width) if width > 1 else a

    m = np.array(matrix)
    co = get(mesh.vertices, "co", len(mesh.vertices), np.float64, 3)
    co = co @ m[:3, :3].T + m[:3, 3]
    npoly, nloop = len(mesh.polygons), len(mesh.loops)
    corner_vert = get(mesh.loops, "vertex_index", nloop, np.int64)
    corner_edge = get(mesh.loops, "edge_index", nloop, np.int64)
    loop_start = get(mesh.polygons, "loop_start", npoly, np.int64)
    loop_total = get(mesh.polygons, "loop_total", npoly, np.int64)
    material_index = get(mesh.polygons, "material_index", npoly, np.int64)
    sharp = np.zeros(len(mesh.edges), dtype=bool)
    attr = mesh.attributes.get("sharp_edge")
    if attr is not None and attr.domain == "EDGE" and len(sharp):
        attr.data.foreach_get("value", sharp)
    return co, corner_vert, corner_edge, loop_start, loop_total, material_index, sharp


def _loop_triangle_centres(mesh, co, mirrored=False):
    """(L,3) centre and (L,3) unit normal of the first of Blender's loop triangles that holds each
    corner, oriented as Blender's face normals (world winding, reversed for a mirrored object): a
    vertex colour bake evaluates a corner on that triangle, so the gather leans towards its centre,
    in its plane where the shading normal's tangent plane would go under it
    (CornerMesh.corner_face_normal), and a corner whose normal points behind it is baked from
    behind (CornerMesh.corner_backfacing)."""
    mesh.calc_loop_triangles()
    tri = np.empty(3 * len(mesh.loop_triangles), dtype=np.int64)
    mesh.loop_triangles.foreach_get("loops", tri)
    tri = tri.reshape(-1, 3)
    cv = np.empty(len(mesh.loops), dtype=np.int64)
    mesh.loops.foreach_get("vertex_index", cv)
    p = co[cv[tri]]
    centre = p.mean(axis=1)
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    if mirrored:
        normal = -normal
    out, plane = np.zeros((len(mesh.loops), 3)), np.zeros((len(mesh.loops), 3))
    order = np.arange(len(tri))[::-1]             # the first triangle holding a loop wins
    for k in range(3):
        out[tri[order, k]] = centre[order]
        plane[tri[order, k]] = normal[order]
    return out, plane


def backfacing(corner_normal, triangle_normal):
    """(L,) bool: corners whose shading normal points behind the (oriented) normal of the triangle
    they are baked on, which Cycles shades from behind; None without triangle normals."""
    if corner_normal is None or triangle_normal is None:
        return None
    return np.einsum("ij,ij->i", corner_normal, triangle_normal) < 0


def corner_normals(matrix, mesh):
    """(L,3) world-space unit shading normals of a mesh's corners (Blender 4.1+ corner_normals:
    flat faces, smooth shading, sharp edges and custom normals), by the inverse transpose."""
    n = np.empty(3 * len(mesh.loops))
    mesh.corner_normals.foreach_get("vector", n)
    m = np.linalg.inv(np.array(matrix)[:3, :3]).T
    n = n.reshape(-1, 3) @ m.T
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def _polygon_geometry(corner_pos, loop_start, loop_total):
    """Newell normal (unit) and area of every polygon, vectorised over corners."""
    poly_of = np.repeat(np.arange(len(loop_start)), loop_total)
    nxt = np.arange(len(corner_pos)) + 1
    last = loop_start + loop_total - 1
    nxt[last] = loop_start
    cross = np.cross(corner_pos, corner_pos[nxt])
    nvec = np.stack([np.bincount(poly_of, weights=cross[:, k], minlength=len(loop_start)) for k in range(3)], 1)
    twice = np.linalg.norm(nvec, axis=1)
    normal = nvec / np.maximum(twice, 1e-300)[:, None]
    return normal, 0.5 * twice


def _core_faces(corner_pos, corner_vert, loop_start, loop_total, normal, ok):
    """Vertex-index lists for the core and the polygon each comes from. Polygons bent beyond the
    core's planarity tolerance are split into a triangle fan (one core face per triangle)."""
    poly_of = np.repeat(np.arange(len(loop_start)), loop_total)
    centre = np.stack([np.bincount(poly_of, weights=corner_pos[:, k]) for k in range(3)], 1) / loop_total[:, None]
    dev = np.abs(np.einsum("lk,lk->l", corner_pos - centre[poly_of], normal[poly_of]))
    lo, hi = corner_pos.min(axis=0), corner_pos.max(axis=0)
    dev_max = np.maximum.reduceat(dev, loop_start) if len(dev) else dev
    size = np.maximum.reduceat(np.linalg.norm(corner_pos - centre[poly_of], axis=1), loop_start)
    # half the core's tolerance (its "size" is the bounding box, this one the centre distance)
    bent = (loop_total > 3) & (dev_max > 0.5 * PLANARITY_TOLERANCE * np.maximum(size, 1e-12 * np.linalg.norm(hi - lo)))
    faces, owner = [], []
    for p in np.flatnonzero(ok):     # per-polygon loop: a list of index lists is what the core takes
        idx = corner_vert[loop_start[p]:loop_start[p] + loop_total[p]]
        if bent[p]:
            faces.extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
            owner.extend([p] * (len(idx) - 2))
        else:
            faces.append(idx)
            owner.append(p)
    return faces, np.array(owner, dtype=np.int64)


class _Builder:
    """Accumulates the meshes' core faces; one add() per mesh (object or instance)."""

    def __init__(self, two_sided, notes, reports, duplicate=False):
        self.two_sided, self.notes, self.reports, self.duplicate = two_sided, notes, reports, duplicate
        self.parts, self.verts, self.faces, self.rho, self.emit, self.face_poly, self.face_side = \
            [], [], [], [], [], [], []
        self.rho_back, self.emit_back = [], []
        self.n_verts = self.n_polys = 0
        self.one_sided_area = 0.0
        self.images = {}          # image name -> its texels, read once (_textures)

    def add(self, obj, label, ob_eval, matrix):
        """obj: the original object to write later (None for an instance, which only takes part)."""
        m = _read_mesh(obj, ob_eval, matrix, self.notes, self.images)
        normal, area = _polygon_geometry(m.corner_pos, m.lstart, m.ltotal)
        # a mirrored object (negative determinant) reverses the winding in world space; Blender and
        # Cycles keep its normals, so the front is then the clockwise side
        mirrored = np.linalg.det(np.array(matrix)[:3, :3]) < 0
        if mirrored:
            normal = -normal
        part = MeshPart(obj, len(m.lstart), self.n_polys, m.corner_pos, m.cvert, m.cedge, m.lstart, m.ltotal,
                        normal, area, m.mat_idx, m.sharp, m.matches, corner_normal=m.cnormal,
                        corner_target=m.ctarget, corner_plane=m.cplane)
        self.parts.append(part)
        if len(m.lstart) == 0:
            return
        size = float(np.ptp(m.co, axis=0).max()) if len(m.co) else 0.0
        ok = area > DEGENERATE_AREA * max(size, 1e-6) ** 2
        part.skipped = int((~ok).sum())
        if part.skipped:
            self.reports.append(f"'{label}': skipped {part.skipped} degenerate face(s) (zero area)")
        mats, r_obj, e_obj, rb_obj, eb_obj, r_poly = _surfaces(m, label, self.notes)
        polys, gpoly = _core_faces(m.corner_pos, m.cvert + self.n_verts, m.lstart, m.ltotal, normal, ok)
        if mirrored:
            polys = [p[::-1] for p in polys]
        part.poly_reflectance, part.poly_emission = r_poly, e_obj[mats]
        part.textures = mesh_textures(m.textures, m.texture_uv, m.uv, mats)
        part.poly_face = np.full(len(m.lstart), -1, dtype=np.int64)
        first = np.unique(gpoly, return_index=True)[1]          # a bent polygon's first triangle
        part.poly_face[gpoly[first]] = len(self.faces) + first
        if obj is not None and not m.matches:
            part.original = _original_corners(obj, r_obj, e_obj, m)
        # the back side: the material seen from behind, where it differs (Backfacing mixes)
        rb_poly = np.where((rb_obj != r_obj).any(axis=1)[mats][:, None], rb_obj[mats], r_poly)
        self._append(m.co, polys, gpoly, mats[gpoly], r_poly, rb_poly, e_obj, eb_obj)
        self.one_sided_area += float(area[ok].sum())
        self.n_verts += len(m.co)
        self.n_polys += len(m.lstart)

    def _append(self, co, polys, gpoly, mats_f, r_poly, rb_poly, e_obj, eb_obj):
        """The core faces of one mesh (polys, from its polygons gpoly), front and, duplicated, back."""
        gpoly = gpoly + self.n_polys
        self.verts.append(co)
        for side in ((0, 1) if self.duplicate and self.two_sided else (0,)):
            self.faces.extend(p if side == 0 else p[::-1] for p in polys)
            self.rho.append((r_poly if side == 0 else rb_poly)[gpoly - self.n_polys])
            self.emit.append((e_obj if side == 0 else eb_obj)[mats_f])
            if side == 0:
                self.rho_back.append(rb_poly[gpoly - self.n_polys])
                self.emit_back.append(eb_obj[mats_f])
            self.face_poly.append(gpoly)
            self.face_side.append(np.full(len(gpoly), side))


@dataclass
class _MeshData:
    """What extraction reads from one evaluated mesh (world space; corner arrays (L,), polygons (P,))."""
    co: np.ndarray
    cvert: np.ndarray
    cedge: np.ndarray
    lstart: np.ndarray
    ltotal: np.ndarray
    mat_idx: np.ndarray
    sharp: np.ndarray
    cnormal: np.ndarray
    ctarget: np.ndarray
    cplane: np.ndarray
    matches: bool              # the evaluated mesh has the original's polygons and corners
    mat_props: list            # (reflectance, emission) per material slot, front
    back_props: list           # the same seen from behind
    textures: list             # core Texture of the Base Color per slot, or None
    texture_uv: list           # the UV map name each of them reads
    uv: dict                   # UV map name -> (L,2), the maps the textures read
    specs: list                # materials.TextureSpec per slot, or None

    @property
    def corner_pos(self):
        return self.co[self.cvert]


def _read_mesh(obj, ob_eval, matrix, notes, images=None):
    """_MeshData of an evaluated object (its mesh is freed before returning)."""
    mesh = ob_eval.to_mesh()
    try:
        co, cvert, cedge, lstart, ltotal, mat_idx, sharp = _mesh_arrays(matrix, mesh)
        cnormal = corner_normals(matrix, mesh)
        ctarget, cplane = _loop_triangle_centres(mesh, co, np.linalg.det(np.array(matrix)[:3, :3]) < 0)
        matches = obj is not None and (len(mesh.polygons) == len(obj.data.polygons)
                                       and len(mesh.loops) == len(obj.data.loops))
        slots = [s.material for s in ob_eval.material_slots]
        mat_props = [material_properties(m, notes) for m in slots] or [material_properties(None, notes)]
        back_props = [material_properties(m, notes, back=True) for m in slots] or mat_props
        specs = [base_color_texture(m, notes) for m in slots]
        textures, texture_uv, uv = _textures(specs, mesh, mat_props, {} if images is None else images)
    finally:
        ob_eval.to_mesh_clear()
    return _MeshData(co, cvert, cedge, lstart, ltotal, mat_idx, sharp, cnormal, ctarget, cplane, matches, mat_props,
                     back_props, textures, texture_uv, uv, specs)


def _uv_name(mesh, spec):
    """The name of the UV layer a TextureSpec reads on `mesh`, or None when the mesh lacks it."""
    layers = mesh.uv_layers
    if spec.uv_map:
        return spec.uv_map if spec.uv_map in layers else None
    render = next((layer for layer in layers if layer.active_render), None) or layers.active
    return None if render is None else render.name


def _read_uv(mesh, name):
    uv = np.empty(2 * len(mesh.loops), dtype=np.float64)
    mesh.uv_layers[name].data.foreach_get("uv", uv)
    return uv.reshape(-1, 2)


def _textures(specs, mesh, mat_props, images):
    """(core Texture per slot or None, the UV map name each reads, {UV map name: (L,2)}) of a mesh's
    slots' TextureSpecs: a texture's factor is the slot's reflectance over the image's mean colour.
    images: {image name: (texels, srgb, mean, shared)}, read once per extraction and shared by every
    mesh's Textures (the same texels array and summed-area table)."""
    textures, names, uv = [None] * len(specs), [None] * len(specs), {}
    for k, spec in enumerate(specs):
        name = None if spec is None else _uv_name(mesh, spec)
        if name is None:
            continue
        if name not in uv:
            uv[name] = _read_uv(mesh, name)
        key = spec.image.name_full
        if key not in images:
            texels, srgb = _image_texels(spec.image)
            lin = srgb_to_linear(texels) if srgb else texels
            images[key] = (texels, srgb, lin.reshape(-1, 3).mean(axis=0, dtype=np.float64), {})
        texels, srgb, mean, shared = images[key]
        rho = np.clip(mat_props[min(k, len(mat_props) - 1)][0], 0.0, MAX_REFLECTANCE)
        scale = np.divide(rho, mean, out=np.zeros(3), where=mean > 0)
        textures[k] = Texture(texels, scale, spec.transform, spec.interpolation, spec.extension, srgb=srgb,
                              _shared=shared)
        names[k] = name
    return textures, names, uv


def mesh_textures(textures, names, uv, mats):
    """core MeshTextures of a mesh's polygons (material slot index per polygon `mats`) from its
    slots' Textures, the UV map each reads and the mesh's UV maps {name: (L,2)} (the evaluated
    mesh's, or the original's for its own corners), or None when no polygon has a texture."""
    used = [k for k, t in enumerate(textures) if t is not None and names[k] in uv and (mats == k).any()]
    if not used:
        return None
    layers = sorted({names[k] for k in used})
    poly_texture = np.full(len(mats), -1, dtype=np.int64)
    per_slot = [None] * len(textures)
    for k in used:
        poly_texture[mats == k] = k
        per_slot[k] = replace(textures[k], uv_layer=layers.index(names[k]))
    return MeshTextures(np.stack([uv[n] for n in layers]), poly_texture, per_slot)


def _surfaces(m, label, notes):
    """Per polygon material index (P,), per material reflectance and emission, front (r_obj, e_obj)
    and back (rb_obj, eb_obj), and the polygons' reflectance (P,3) with image textures' means."""
    mats = np.clip(m.mat_idx, 0, len(m.mat_props) - 1)
    r_obj = np.array([np.clip(r, 0.0, MAX_REFLECTANCE) for r, _ in m.mat_props])
    e_obj = np.array([np.maximum(e, 0.0) for _, e in m.mat_props])
    rb_obj = np.array([np.clip(r, 0.0, MAX_REFLECTANCE) for r, _ in m.back_props])
    eb_obj = np.array([np.maximum(e, 0.0) for _, e in m.back_props])
    if any((r >= 1).any() for r, _ in m.mat_props):
        notes.add(f"reflectance of a material on '{label}' clipped to {MAX_REFLECTANCE}")
    r_poly = r_obj[mats]
    for k, texture in enumerate(m.textures):   # image textures on Base Color: their mean over each face's UV area
        sel = np.flatnonzero(mats == k) if texture is not None else ()
        if len(sel):
            face = face_texture_means(texture.colour, m.uv[m.texture_uv[k]], m.lstart, m.ltotal, sel)
            r_poly[sel] = np.clip(face * texture.scale, 0.0, MAX_REFLECTANCE)
    if any(t is None and s is not None for t, s in zip(m.textures, m.specs)):
        notes.add(f"'{label}' has an image texture but not the UV map it reads: the image's mean colour is used")
    return mats, r_obj, e_obj, rb_obj, eb_obj, r_poly


def _original_corners(obj, r_obj, e_obj, m):
    """CornerMesh of an object's original mesh (world space) with its materials, for a mesh whose
    modifiers changed the topology: the attribute lives on these corners. They are free points at the
    original vertices until origins.map_corners places them on the evaluated surface."""
    mesh = obj.data
    co, cvert, _, lstart, ltotal, mat_idx, _ = _mesh_arrays(obj.matrix_world, mesh)
    poly_of = np.repeat(np.arange(len(lstart)), ltotal)
    pos = co[cvert]
    centroid = np.stack([np.bincount(poly_of, weights=pos[:, k], minlength=len(lstart)) for k in range(3)],
                        axis=1) / np.maximum(ltotal, 1)[:, None]
    mats = np.clip(mat_idx, 0, len(r_obj) - 1)
    uv = {name: _read_uv(mesh, name) for name in set(m.texture_uv) - {None} if name in mesh.uv_layers}
    return CornerMesh(cvert, poly_of, pos, corner_normals(obj.matrix_world, mesh), centroid,
                      np.full(len(lstart), -1, dtype=np.int64), r_obj[mats], e_obj[mats],
                      textures=mesh_textures(m.textures, m.texture_uv, uv, mats))
