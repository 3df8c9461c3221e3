"""Where the corners of a mesh whose modifiers change its topology are baked: on the evaluated surface,
as Blender's own colour-attribute bake does.

Blender (object_bake_api.cc, bake_targets_populate_pixels_color_attributes / find_original_loop) maps
every evaluated corner back through CD_ORIGINDEX of its vertex and of its polygon to an original corner
(original polygon f, original vertex k); in loop-triangle order, the first evaluated corner that maps
to an original corner wins, and the corner's value is computed there: at that evaluated vertex, with
its evaluated normal, on the side the normal points to.

Python cannot read CD_ORIGINDEX, so the map is carried through the modifier stack by temporary
attributes of the original mesh: per vertex its index k and a random key in [1, 2) (FLOAT) and its
position (FLOAT_VECTOR), per polygon its index and a random key (FLOAT). Modifiers copy the attributes
of the elements they keep or duplicate (Subdivision Surface's original vertices and its sub-faces,
Mirror, Array, Solidify) and interpolate them at new ones, so an evaluated element comes from original
element k exactly when both its index and its key are those of k (an interpolated one matches
neither exactly). Pass 1, as Blender: the first evaluated corner, in loop-triangle order, whose vertex
is a copy of k and whose polygon a copy of f gives original corner (f, k). Pass 2, for the corners
pass 1 leaves (Bevel replaces every vertex it bevels with interpolated ones, to which CD_ORIGINDEX
still gives the original vertex): the first evaluated corner of a polygon copied from f whose vertex
is interpolated and whose interpolated position is nearer to k than to f's other vertices. A corner
that neither finds (a modifier removed it, or a Geometry Nodes setup dropped the attributes) stays
where it was: at its original vertex, as a free point. (Polygons are matched only as copies: Bevel
gives each polygon it creates the attributes of a face it picks, and which one depends on the mesh's
corner attributes, so an interpolated polygon's face is not trusted.)

The attributes are added to every mesh to map (once per mesh: linked duplicates share it), the
depsgraph is updated, the evaluated meshes read, the attributes removed again and the depsgraph
updated (also when reading fails), so the meshes and the evaluated scene are left as they were;
Python changes to data push no undo step. Each evaluated mesh is checked against the one extracted
(topology and positions, bit for bit) before its map is used.
"""
import numpy as np

from ...core.outputs.corners import CornerMesh
from ...core.outputs.shading import MeshTextures
from .meshes import _mesh_arrays

#: temporary attribute names (hidden: a leading dot), per vertex and per polygon
NAMES = {"vertex": ".radiosity_origin_vertex", "key": ".radiosity_origin_key",
         "position": ".radiosity_origin_position", "face": ".radiosity_origin_face",
         "face_key": ".radiosity_origin_face_key"}
KINDS = {"vertex": ("FLOAT", "POINT", "value"), "key": ("FLOAT", "POINT", "value"),
         "position": ("FLOAT_VECTOR", "POINT", "vector"), "face": ("FLOAT", "FACE", "value"),
         "face_key": ("FLOAT", "FACE", "value")}
#: seeds of the per-vertex and per-polygon keys (the map is deterministic)
SEED, FACE_SEED = 20261221, 20261222


def map_corners(parts, depsgraph, reports, faces_known=True):
    """Give every MeshPart in `parts` (original objects whose evaluated topology differs from their
    mesh; part.original holds their original corners) the CornerMesh of its original corners placed
    on the evaluated surface (part.original) and part.original_poly: (L,) the evaluated polygon each
    corner is baked on, -1 where it stays at its original vertex. faces_known: the evaluated polygons'
    core faces may be used (False for two-sided bakes with duplicated faces, whose back side is
    another core face: the corners are then free points on the evaluated surface). Corners left at
    their original vertices are reported per object."""
    meshes = {}
    for part in parts:
        meshes.setdefault(part.obj.data.as_pointer(), part.obj.data)
    added = {}
    try:
        for key, mesh in meshes.items():
            try:
                added[key] = _add_attributes(mesh)
            except (RuntimeError, TypeError, AttributeError, ValueError):   # e.g. linked from a library
                pass
        if added:
            depsgraph.update()
        maps = {}
        for part in parts:
            names = added.get(part.obj.data.as_pointer())
            if names is not None:
                maps[id(part)] = _read_map(part, depsgraph, names)
    finally:
        _remove_attributes(meshes, added)
        if added:
            depsgraph.update()
    seen = set()
    for part in parts:
        found = maps.get(id(part))
        if found is not None:
            source, part.original_exact, plane = found
            part.original, part.original_poly = _placed_corners(part, source, plane, faces_known)
        else:
            part.original_poly = np.full(len(part.original.corner_vertex), -1, dtype=np.int64)
            part.original_exact = np.zeros(len(part.original_poly), dtype=bool)
        missing = int((part.original_poly < 0).sum())
        first = part.obj.data.as_pointer() not in seen      # linked duplicates: the first one is written
        seen.add(part.obj.data.as_pointer())
        if missing and first:
            total = len(part.original_poly)
            why = ("its mesh cannot take temporary attributes" if part.obj.data.as_pointer() not in added
                   else "its evaluated mesh changed when evaluated again" if found is None
                   else "the modifiers remove them or do not carry attributes through")
            reports.append(f"'{part.obj.name}': {missing} of {total} corner(s) are not on the evaluated mesh "
                           f"({why}): they are baked at the original mesh's vertices")


def _free_name(mesh, name):
    n, candidate = 0, name
    while mesh.attributes.get(candidate) is not None:
        n += 1
        candidate = f"{name}.{n:03d}"
    return candidate


def _add_attributes(mesh):
    """Add the temporary attributes to `mesh`; returns {kind: name}. Raises if the mesh cannot take
    them (nothing is left added then)."""
    V, P = len(mesh.vertices), len(mesh.polygons)
    co = np.empty(3 * V, dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    values = {"vertex": np.arange(V, dtype=np.float32), "key": _keys(V), "position": co,
              "face": np.arange(P, dtype=np.float32), "face_key": _keys(P, FACE_SEED)}
    names = {}
    try:
        for kind, (dtype, domain, prop) in KINDS.items():
            name = _free_name(mesh, NAMES[kind])
            attr = mesh.attributes.new(name, dtype, domain)
            names[kind] = attr.name
            attr.data.foreach_set(prop, values[kind])
    except BaseException:
        _remove(mesh, names)
        raise
    return names


def _keys(n, seed=SEED):
    """(n,) float32 random keys in [1, 2)."""
    return (1.0 + np.random.default_rng(seed).random(n)).astype(np.float32)


def _exact(index, key, n, seed):
    """(index as int64, (m,) bool: the element carries the index and the key of an original element
    exactly, i.e. a modifier copied it rather than interpolating it)."""
    k = np.clip(np.round(index), 0, max(n - 1, 0)).astype(np.int64)
    if not n:
        return k, np.zeros(len(index), dtype=bool)
    return k, (index == k.astype(np.float32)) & (key == _keys(n, seed)[k])


def _remove(mesh, names):
    for name in names.values():
        attr = mesh.attributes.get(name)
        if attr is not None:
            mesh.attributes.remove(attr)


def _remove_attributes(meshes, added):
    for key, names in added.items():
        try:
            _remove(meshes[key], names)
        except ReferenceError:
            pass


def _read(mesh, name, kind, n):
    dtype, _, prop = KINDS[kind]
    attr = mesh.attributes.get(name)
    width = 3 if dtype == "FLOAT_VECTOR" else 1
    if attr is None or len(attr.data) != n:
        return None
    out = np.empty(n * width, dtype=np.float32)
    attr.data.foreach_get(prop, out)
    return out.reshape(n, 3) if width == 3 else out


def _read_map(part, depsgraph, names):
    """(source (L,) evaluated corner of every original corner or -1, exact (L,) bool) for one part, or
    None when the evaluated mesh is not the one extracted (its topology or positions differ)."""
    obj = part.obj
    ob_eval = obj.evaluated_get(depsgraph)
    mesh = ob_eval.to_mesh()
    try:
        co, cvert, _, lstart, ltotal, _, _ = _mesh_arrays(obj.matrix_world, mesh)
        if (len(lstart) != part.n_polys or not np.array_equal(cvert, part.corner_vert)
                or not np.array_equal(co[cvert], part.corner_pos)):
            return None
        nv, npoly = len(mesh.vertices), len(mesh.polygons)
        vid = _read(mesh, names["vertex"], "vertex", nv)
        key = _read(mesh, names["key"], "key", nv)
        pos = _read(mesh, names["position"], "position", nv)
        pid = _read(mesh, names["face"], "face", npoly)
        pkey = _read(mesh, names["face_key"], "face_key", npoly)
        mesh.calc_loop_triangles()
        tris = np.empty(3 * len(mesh.loop_triangles), dtype=np.int64)
        mesh.loop_triangles.foreach_get("loops", tris)
        tri_poly = np.empty(len(mesh.loop_triangles), dtype=np.int64)
        mesh.loop_triangles.foreach_get("polygon_index", tri_poly)
    finally:
        ob_eval.to_mesh_clear()
    plane = part.corner_plane          # (the mesh is the one extracted: its loop triangles' normals)
    if vid is None or key is None or pid is None or pkey is None:
        return _nothing(obj.data) + (plane,)
    return _match(obj.data, tris, np.repeat(tri_poly, 3), cvert, (vid, key, pos), (pid, pkey)) + (plane,)


def _nothing(mesh):
    return np.full(len(mesh.loops), -1, dtype=np.int64), np.zeros(len(mesh.loops), dtype=bool)


def _match(mesh, loops, loop_poly, cvert, vertex_attrs, face_attrs):
    """The map of the module docstring: (source (L,) evaluated corner of each original corner or -1,
    exact (L,) found through a copied vertex). loops: evaluated corners in loop-triangle order (each
    triangle's three), loop_poly their polygons; cvert: evaluated corner -> vertex; vertex_attrs:
    (index, key, position) per evaluated vertex, face_attrs (index, key) per evaluated polygon."""
    V, P = len(mesh.vertices), len(mesh.polygons)
    o_start, o_total, o_vert = (np.empty(n, dtype=np.int64) for n in (P, P, len(mesh.loops)))
    mesh.polygons.foreach_get("loop_start", o_start)
    mesh.polygons.foreach_get("loop_total", o_total)
    mesh.loops.foreach_get("vertex_index", o_vert)
    o_key = np.repeat(np.arange(P), o_total) * max(V, 1) + o_vert        # original corner (f, k)
    order = np.argsort(o_key, kind="stable")                             # (a repeated vertex: its first corner)
    sorted_key = o_key[order]

    def corner_of(f, k):
        if not len(order):
            return np.full(len(f), -1, dtype=np.int64)
        q = f * max(V, 1) + k
        i = np.minimum(np.searchsorted(sorted_key, q), len(order) - 1)
        return np.where((sorted_key[i] == q) & (f >= 0) & (k >= 0), order[i], -1)

    vid, vkey, pos = vertex_attrs
    k_of, copied = _exact(vid, vkey, V, SEED)
    f_of, face_copied = _exact(*face_attrs, P, FACE_SEED)
    u = cvert[loops]
    f = np.where(face_copied[loop_poly], f_of[loop_poly], -1)       # only polygons copied from f
    source = np.full(len(mesh.loops), -1, dtype=np.int64)
    _first_wins(source, corner_of(f, np.where(copied[u], k_of[u], -1)), loops)
    exact = source >= 0
    if pos is not None and not exact.all():
        # interpolated vertices of polygons copied from f: the vertex of f nearest to their
        # interpolated original position
        cand = np.flatnonzero((f >= 0) & ~copied[u])
        fc, p = f[cand], pos[u[cand]]
        co = np.empty(3 * V, dtype=np.float32)
        mesh.vertices.foreach_get("co", co)
        co = co.reshape(-1, 3)
        best, dist = np.full(len(cand), -1, dtype=np.int64), np.full(len(cand), np.inf)
        for j in range(int(o_total.max()) if P and len(cand) else 0):
            has = o_total[fc] > j
            vj = o_vert[o_start[fc] + np.minimum(j, o_total[fc] - 1)]
            d = ((co[vj] - p) ** 2).sum(axis=1)
            better = has & (d < dist)
            best[better], dist[better] = vj[better], d[better]
        target = corner_of(np.where(best >= 0, fc, -1), best)
        target = np.where((target >= 0) & ~exact[np.maximum(target, 0)], target, -1)
        _first_wins(source, target, loops[cand])
    return source, exact


def _first_wins(source, target, loops):
    """source[target[i]] = loops[i] for the first i of each target >= 0 still unset (-1)."""
    sel = np.flatnonzero(target >= 0)
    if not sel.size:
        return
    corners, first = np.unique(target[sel], return_index=True)
    free = source[corners] < 0
    source[corners[free]] = loops[sel[first[free]]]


def _placed_corners(part, source, plane, faces_known):
    """CornerMesh of the original corners at their evaluated corners (source >= 0) or, failing that, as
    they were (part.original: free points at the original vertices), and (L,) evaluated polygon of each
    (-1 for the latter). Its polygons are the evaluated ones, then the original ones. plane: (L_eval,3)
    the normal of each evaluated corner's loop triangle, on which its gather point moves
    (CornerMesh.corner_face_normal: on a concave smooth surface the shading normal's tangent plane
    would take it under the triangle)."""
    orig = part.original
    ok = source >= 0
    s = np.maximum(source, 0)
    poly_of = np.repeat(np.arange(part.n_polys), part.loop_total)
    n_eval, n_vert = part.n_polys, int(part.corner_vert.max()) + 1 if len(part.corner_vert) else 0
    centroid = np.stack([np.bincount(poly_of, weights=part.corner_pos[:, k], minlength=n_eval)
                         for k in range(3)], axis=1) / np.maximum(part.loop_total, 1)[:, None]
    eval_face = part.poly_face if faces_known else np.full(n_eval, -1, dtype=np.int64)
    own_target = orig.poly_centroid[orig.corner_poly] if orig.corner_target is None else orig.corner_target
    target = part.corner_target[s] if part.corner_target is not None else centroid[poly_of[s]]
    mesh = CornerMesh(
        corner_vertex=np.where(ok, part.corner_vert[s], n_vert + orig.corner_vertex),
        corner_poly=np.where(ok, poly_of[s], n_eval + orig.corner_poly),
        corner_pos=np.where(ok[:, None], part.corner_pos[s], orig.corner_pos),
        corner_normal=np.where(ok[:, None], part.corner_normal[s], orig.corner_normal),
        poly_centroid=np.concatenate([centroid, orig.poly_centroid]),
        poly_face=np.concatenate([eval_face, orig.poly_face]),
        poly_reflectance=np.concatenate([part.poly_reflectance, orig.poly_reflectance]),
        poly_emission=np.concatenate([part.poly_emission, orig.poly_emission]),
        corner_target=np.where(ok[:, None], target, own_target),
        corner_face_normal=np.where(ok[:, None], plane[s], orig.corner_normal),
        textures=_placed_textures(part, orig),
        corner_backfacing=ok & (np.einsum("ij,ij->i", part.corner_normal[s], plane[s]) < 0))
    return mesh, np.where(ok, poly_of[s], -1)


def _placed_textures(part, orig):
    """MeshTextures of _placed_corners' mesh: the original corners' UVs, the evaluated polygons'
    textures (material slots) then the original ones'."""
    if orig.textures is None:
        return None
    mine = orig.textures
    known = np.array([t is not None for t in mine.textures] + [False])
    evaluated = np.full(part.n_polys, -1, dtype=np.int64) if part.textures is None else part.textures.poly_texture
    evaluated = np.where(known[np.where(evaluated >= 0, np.minimum(evaluated, len(known) - 1), -1)], evaluated, -1)
    return MeshTextures(mine.uv, np.concatenate([evaluated, mine.poly_texture]), mine.textures)
