"""Core Result -> colour attributes on the baked meshes, and the previews (viewport, opt-in render).

Every attribute is FLOAT_COLOR in the CORNER domain and holds exitant radiance B/pi in
W/(m^2 sr) (linear RGB, alpha 1), i.e. what Cycles shows for that surface.

Corner values ("GATHER", the default): each corner's value is gathered at the corner itself, with
its shading normal (core.corners: exact direct light and a final gather from the solution; corners
sharing a vertex and a normal share one gather). Smooth-shaded corners therefore agree at a vertex,
creases and contact lines keep their jumps, and nothing is averaged afterwards.
Patch averages ("PATCH", fast): each polygon shows the area-weighted mean radiosity of its patches,
averaged at shared vertices (weighted by face area) across smooth edges: not marked sharp, same
material, same side, faces meeting at less than `smooth_angle`.

Two-sided bakes write `name_front` (the side the normal points to), `name_back`, and `name`: per
island, the side that faces the scene (the side whose light reaches other objects more; if neither
reaches any, the one whose light reaches anything more; on a tie the front), unless the object
says otherwise (Object.radiosity_side).
"""
import json

import bpy
import numpy as np

from ..core.clusters import face_side_means
from ..core.corners import corner_radiosity, side_scores
from .compat import ensure_node_tree

PREVIEW_MATERIAL = "Radiosity Preview"
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
#: a side counts as facing the scene more when its share is larger by this much
SIDE_MARGIN = 1e-3


def _components(n, i, j):
    """Connected-component label (the smallest member) of n items joined by the pairs (i, j)."""
    label = np.arange(n)
    while True:                               # min-label propagation with pointer jumping
        m = np.minimum(label[i], label[j])
        new = label.copy()
        np.minimum.at(new, i, m)
        np.minimum.at(new, j, m)
        new = new[new]
        if np.array_equal(new, label):
            return label
        label = new


def _edge_partners(part):
    """For every corner a: the next corner `nxt`, and `b`, the first corner whose edge is a's edge."""
    L = len(part.corner_vert)
    nxt = np.arange(L) + 1
    nxt[part.loop_start + part.loop_total - 1] = part.loop_start
    order = np.argsort(part.corner_edge, kind="stable")
    b = order[np.searchsorted(part.corner_edge[order], part.corner_edge)]
    return nxt, b


def islands(part):
    """(n_polys,) label of each polygon's island: polygons joined by edges along which their
    orientation agrees (the edge runs opposite ways), so 'front' means the same on a whole island."""
    if len(part.corner_vert) == 0:
        return np.zeros(part.n_polys, dtype=np.int64)
    poly_of = np.repeat(np.arange(part.n_polys), part.loop_total)
    nxt, b = _edge_partners(part)
    a = np.arange(len(b))
    ok = (poly_of[a] != poly_of[b]) & (part.corner_vert[a] == part.corner_vert[nxt[b]])
    return _components(part.n_polys, poly_of[a[ok]], poly_of[b[ok]])


def _smooth(part, side, vals, smooth_angle):
    """Average corner values at shared vertices across smooth edges (see module docstring)."""
    L = len(part.corner_vert)
    if L == 0:
        return vals
    poly_of = np.repeat(np.arange(part.n_polys), part.loop_total)
    nxt, b = _edge_partners(part)
    a = np.arange(L)
    pa, pb = poly_of[a], poly_of[b]
    n = part.poly_normal
    ok = ((pa != pb) & ~part.sharp_edge[part.corner_edge] & (part.material_index[pa] == part.material_index[pb])
          & (side[pa] == side[pb]) & (np.einsum("ij,ij->i", n[pa], n[pb]) > np.cos(smooth_angle)))
    a, b = a[ok], b[ok]
    # corner of loop b at the vertex of loop a, and at the vertex of nxt[a]
    b_at_a = np.where(part.corner_vert[b] == part.corner_vert[a], b, nxt[b])
    b_at_na = np.where(b_at_a == b, nxt[b], b)
    i = np.concatenate([a, nxt[a]])
    j = np.concatenate([b_at_a, b_at_na])
    label = _components(L, i, j)
    w = part.poly_area[poly_of]
    sums = np.stack([np.bincount(label, weights=vals[:, k] * w, minlength=L) for k in range(3)], 1)
    wsum = np.bincount(label, weights=w, minlength=L)
    return sums[label] / np.maximum(wsum[label], 1e-300)[:, None]


def _set_attribute(mesh, name, rgb):
    attr = mesh.color_attributes.get(name)
    if attr is not None and (attr.data_type != "FLOAT_COLOR" or attr.domain != "CORNER"):
        mesh.color_attributes.remove(attr)
        attr = None
    if attr is None:
        mesh.color_attributes.new(name, "FLOAT_COLOR", "CORNER")
        attr = mesh.color_attributes[name]
    rgba = np.ones((len(rgb), 4), dtype=np.float32)
    rgba[:, :3] = rgb
    attr.data.foreach_set("color", rgba.ravel())
    return attr


def _side_faces(extracted, part, side):
    """(n_polys,) core face and (n_polys,) element side holding each polygon's `side`: the same
    two-sided face and element side 1, or (pairwise form factors) the reversed copy's front."""
    if side == 0 or extracted.scene.two_sided.any() or not extracted.two_sided:
        return part.poly_face, np.full(part.n_polys, side)
    key = extracted.face_poly * 2 + extracted.face_side
    order = np.argsort(key, kind="stable")
    want = (np.arange(part.n_polys) + part.poly_offset) * 2 + 1
    pos = np.minimum(np.searchsorted(key[order], want), len(order) - 1)
    faces = np.where((key[order][pos] == want) & (part.poly_face >= 0), order[pos], -1)
    return faces, np.zeros(part.n_polys, dtype=np.int64)


def _patch_values(values, patches, extracted, part, side, smooth_angle):
    """PATCH mode: (L,3) corner values from the patches' radiosity `values` (P,3)."""
    faces, fside = _side_faces(extracted, part, side)
    means = face_side_means(values, patches, extracted.scene.n_faces)
    poly_vals = np.where((faces >= 0)[:, None], means[np.maximum(faces, 0), fside], 0.0)
    vals = np.repeat(poly_vals, part.loop_total, axis=0)
    return _smooth(part, np.full(part.n_polys, side), vals, smooth_angle)


def chosen_sides(result, extracted, part, override="AUTO"):
    """(n_polys,) 0/1: the side `name` shows, one per island (see the module docstring)."""
    if not extracted.two_sided or override == "FRONT":
        return np.zeros(part.n_polys, dtype=np.int64)
    if override == "BACK":
        return np.ones(part.n_polys, dtype=np.int64)
    scores = side_scores(result)
    per_side = []
    for side in (0, 1):
        faces, fside = _side_faces(extracted, part, side)
        per_side.append(np.where((faces >= 0)[:, None], scores[np.maximum(faces, 0), fside], 0.0))
    label = islands(part)
    w = part.poly_area
    mean = [np.stack([np.bincount(label, weights=w * s[:, k], minlength=part.n_polys) for k in (0, 1)], 1)
            / np.maximum(np.bincount(label, weights=w, minlength=part.n_polys), 1e-300)[:, None] for s in per_side]
    other, hits = [m[:, 0] for m in mean], [m[:, 1] for m in mean]
    back = (other[1] > other[0] + SIDE_MARGIN) | ((np.abs(other[1] - other[0]) <= SIDE_MARGIN)
                                                 & (hits[1] > hits[0] + SIDE_MARGIN))
    return back.astype(np.int64)[label]


#: the adaptive gather's target and first-pass rays for a side no polygon of the object shows (it
#: feeds only the `_front` / `_back` attribute): twice the default target, a third of the default
#: rays (outdoors the ground's underside took a quarter of the corner gather's time)
UNSHOWN_TARGET = 0.1
UNSHOWN_RAYS = 256


#: an unshown side whose light reaches other objects for at most this share (area-weighted) and that
#: no light reaches directly is an object's inside (or a side facing nothing): it shows its patches
ENCLOSED_SHARE = 0.01


def _enclosed(result, extracted, part, side):
    """True when the part's `side` sees essentially only its own object (side_scores: the share of
    its light reaching another connected region at most ENCLOSED_SHARE) and gets no direct light:
    the inside of a closed mesh, a room's outside. Its values are smooth there, so the patch
    radiosity stands in for a gather."""
    faces, fside = _side_faces(extracted, part, side)
    ok = faces >= 0
    if not ok.any():
        return True
    w = part.poly_area[ok]
    other = side_scores(result)[faces[ok], fside[ok], 0]
    if (other * w).sum() > ENCLOSED_SHARE * w.sum():
        return False
    direct = face_side_means(result.direct_irradiance, result.patches, extracted.scene.n_faces)
    return not (direct[faces[ok], fside[ok]] > 0).any()


def corner_values(result, extracted, part, mode="GATHER", smooth_angle=0.5236, progress=None, sides=None):
    """{side: (L,3) radiance B/pi per corner} for the sides baked (0; and 1 when two-sided).
    NumPy only (runs in the worker thread). mode: "GATHER" or "PATCH". sides: chosen_sides(), if
    known: a side that no polygon shows is gathered to UNSHOWN_TARGET with UNSHOWN_RAYS, or shows its patch values
    where it is an object's inside (_enclosed)."""
    out = {}
    baked = (0, 1) if extracted.two_sided else (0,)
    for k, side in enumerate(baked):
        sub = None
        if progress is not None:
            sub = lambda f, m, k=k: progress((k + f) / len(baked), m)
        if mode == "PATCH" and part.matches_original:      # (a changed topology is always gathered)
            out[side] = _patch_values(result.radiosity, result.patches, extracted, part, side, smooth_angle) / np.pi
            if sub is not None:
                sub(1.0, "patch values")
            continue
        mesh = part.corner_mesh()
        if side == 1 and part.matches_original:
            faces, _ = _side_faces(extracted, part, 1)
            mesh = type(mesh)(**{**mesh.__dict__, "poly_face": faces})
        unshown = sides is not None and not (np.asarray(sides) == side).any()
        if unshown and part.matches_original and _enclosed(result, extracted, part, side):
            out[side] = _patch_values(result.radiosity, result.patches, extracted, part, side, smooth_angle) / np.pi
            if sub is not None:
                sub(1.0, "patch values (inside)")
            continue
        B, _ = corner_radiosity(result, mesh, flip=side == 1, progress=sub,
                                target_error=UNSHOWN_TARGET if unshown else None,
                                rays=UNSHOWN_RAYS if unshown else None)
        out[side] = B / np.pi
    return out


def write_values(extracted, part, values, sides, name="Radiosity", both_sides=True):
    """Write `name` (the chosen side per polygon) and, two-sided, `name_front` / `name_back` on the
    part's mesh (original object's data). values: corner_values(); sides: chosen_sides()."""
    mesh = part.obj.data
    if part.matches_original:
        chosen = np.repeat(sides, part.loop_total)
    else:       # modifiers changed the topology: one side for the whole object, by area
        back = (part.poly_area * sides).sum() > 0.5 * part.poly_area.sum()
        chosen = np.full(len(mesh.loops), int(back))
    main = values[0] if 1 not in values else np.where(chosen[:, None] == 1, values[1], values[0])
    _set_attribute(mesh, name, main)
    if extracted.two_sided and both_sides:
        _set_attribute(mesh, name + "_front", values[0])
        _set_attribute(mesh, name + "_back", values[1])
    mesh.color_attributes.active_color_name = name
    mesh.update()


def write_result(result, extracted, name="Radiosity", smooth_angle=0.5236, both_sides=True, mode="PATCH",
                 overrides=None):
    """Compute and write the attributes on every target mesh (main thread); returns the written
    object names. The bake itself computes the values in its worker (corner_values) and calls
    write_values; this one-call form serves the progressive preview (patch values)."""
    written, meshes = [], set()
    for part in extracted.targets:
        mesh = part.obj.data
        if mesh.name_full in meshes:      # linked duplicates: one attribute per mesh, the first wins
            continue
        meshes.add(mesh.name_full)
        values = corner_values(result, extracted, part, mode, smooth_angle)
        sides = chosen_sides(result, extracted, part, (overrides or {}).get(part.obj.name, "AUTO")) \
            if hasattr(result, "transport") else np.zeros(part.n_polys, dtype=np.int64)
        write_values(extracted, part, values, sides, name, both_sides)
        written.append(part.obj.name)
    return written


# --------------------------------------------------------------------------- progressive preview
PROGRESS_SUFFIX = "_progress"


class ProgressPreview:
    """Shows a shooting solve's partial radiosity while it converges: written into a temporary
    attribute `<name>_progress`, made active and shown by solid viewports in vertex-colour mode.
    discard() removes it and restores the active attributes and viewport shading, so a cancelled
    bake leaves the scene as it was."""

    def __init__(self, context, job):
        self.job, self.shown = job, 0
        self.name = job.attribute_name + PROGRESS_SUFFIX
        self.active = {p.obj.name: p.obj.data.color_attributes.active_color_name for p in job.extracted.targets}
        self.render = {p.obj.name: render_colour_name(p.obj.data) for p in job.extracted.targets}
        self.shading = [(sp, sp.shading.type, sp.shading.color_type) for sp in _view3d_spaces(context)]

    def update(self, context):
        """Write the newest partial result if there is one; True when something was drawn."""
        job = self.job
        if job.partial is None or job.partial_version == self.shown:
            return False
        self.shown = job.partial_version
        radiosity, patches = job.partial
        write_result(_Partial(radiosity, patches), job.extracted, self.name, job.smooth_angle, both_sides=False)
        for sp, _, _ in self.shading:
            sp.shading.type, sp.shading.color_type = "SOLID", "VERTEX"
        for area in getattr(context.screen, "areas", ()) if context.screen else ():
            area.tag_redraw()
        return True

    def discard(self):
        for part in self.job.extracted.targets:
            try:
                attrs = part.obj.data.color_attributes
            except ReferenceError:
                continue
            if self.name in attrs:
                attrs.remove(attrs[self.name])
            before = self.active.get(part.obj.name)
            if before and before in attrs:
                attrs.active_color_name = before
            set_render_colour(part.obj.data, self.render.get(part.obj.name))
        for sp, kind, colour in self.shading:
            sp.shading.type, sp.shading.color_type = kind, colour


def render_colour_name(mesh):
    """Name of the mesh's render colour attribute (what Color Attribute nodes without a name read), or None."""
    attrs = mesh.color_attributes
    i = attrs.render_color_index
    return attrs[i].name if 0 <= i < len(attrs) else None


def set_render_colour(mesh, name):
    """Make `name` the render colour attribute again (a bake must not change what renders)."""
    attrs = mesh.color_attributes
    if name and name in attrs:
        attrs.render_color_index = attrs.find(name)


class _Partial:
    def __init__(self, radiosity, patches):
        self.radiosity, self.patches = radiosity, patches


def _view3d_spaces(context):
    return [sp for area in (getattr(context.screen, "areas", ()) if context.screen else ())
            for sp in area.spaces if sp.type == "VIEW_3D"]


# --------------------------------------------------------------------------- preview
# Two previews, both undone exactly by clear_preview:
# - show_preview (after every bake, unless switched off): solid viewports show the active colour
#   attribute, unlit. Viewport only: renders and Cycles bakes are unchanged. The shading each viewport
#   had is kept as JSON on the screen (SHADING_KEY), so it is restored even after save and reload.
# - render_preview (the explicit opt-in "Render with Baked Light"): the view layer's Material Override
#   becomes PREVIEW_MATERIAL, an Emission of the attribute, so renders and Cycles bakes of that view
#   layer show the baked radiance instead of the materials. The override it replaced is kept by name
#   on the view layer (OVERRIDE_KEY). Without the add-on, the override is cleared where Blender shows
#   it: View Layer Properties > Override > Material.
SHADING = ("SOLID", "VERTEX", "FLAT")        # (type, color_type, light) that shows the attribute
SHADING_KEY = "radiosity_shading"
OVERRIDE_KEY = "radiosity_override"
PREVIEW_TAG = "radiosity_preview"            # ID property marking the preview material


def _is_preview_material(mat):
    return mat is not None and (bool(mat.get(PREVIEW_TAG)) or mat.name == PREVIEW_MATERIAL)


def preview_material(name="Radiosity", two_sided=True):
    """Emission (strength 1) of the baked attribute: renders exactly the baked radiance B/pi."""
    mat = bpy.data.materials.get(PREVIEW_MATERIAL) or bpy.data.materials.new(PREVIEW_MATERIAL)
    mat[PREVIEW_TAG] = True
    tree = ensure_node_tree(mat)
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    emit = tree.nodes.new("ShaderNodeEmission")
    emit.inputs["Strength"].default_value = 1.0
    tree.links.new(emit.outputs["Emission"], out.inputs["Surface"])
    if two_sided:
        front, back = tree.nodes.new("ShaderNodeVertexColor"), tree.nodes.new("ShaderNodeVertexColor")
        front.layer_name, back.layer_name = name + "_front", name + "_back"
        geo = tree.nodes.new("ShaderNodeNewGeometry")
        mix = tree.nodes.new("ShaderNodeMix")
        mix.data_type = "RGBA"
        tree.links.new(geo.outputs["Backfacing"], mix.inputs["Factor"])
        tree.links.new(front.outputs["Color"], mix.inputs["A"])
        tree.links.new(back.outputs["Color"], mix.inputs["B"])
        tree.links.new(mix.outputs["Result"], emit.inputs["Color"])
    else:
        col = tree.nodes.new("ShaderNodeVertexColor")
        col.layer_name = name
        tree.links.new(col.outputs["Color"], emit.inputs["Color"])
    return mat


def _view3d_shadings(screen):
    """("area.space", View3DShading) of every 3D viewport of `screen`."""
    return [(f"{i}.{j}", space.shading) for i, area in enumerate(screen.areas)
            for j, space in enumerate(area.spaces) if space.type == "VIEW_3D"]


def _shading(shading):
    return shading.type, shading.color_type, shading.light


def _set_shading(shading, values):
    shading.color_type, shading.light = values[1], values[2]
    shading.type = values[0]


def show_preview(context):
    """Solid viewports show the active colour attribute (the bake makes its attribute active), unlit.
    Changes no render; the previous shading is kept for clear_preview."""
    screen = context.screen
    if screen is None:                       # background mode without a window: nothing to show
        return
    saved = json.loads(screen.get(SHADING_KEY, "{}"))
    for key, shading in _view3d_shadings(screen):
        if key not in saved or _shading(shading) != SHADING:    # keep the shading from before the first bake
            saved[key] = _shading(shading)
        _set_shading(shading, SHADING)
    screen[SHADING_KEY] = json.dumps(saved)


def render_preview(context, name="Radiosity", two_sided=True):
    """Opt-in: the view layer's Material Override becomes the preview material, so renders and Cycles
    bakes of this view layer show the baked radiance (every object, baked or not, uses it). Returns
    the material. clear_preview puts the previous override back."""
    vl = context.view_layer
    current = vl.material_override
    if not _is_preview_material(current) or OVERRIDE_KEY not in vl:
        vl[OVERRIDE_KEY] = "" if current is None or _is_preview_material(current) else current.name
    mat = preview_material(name, two_sided)
    vl.material_override = mat
    return mat


def render_preview_on(context):
    """Whether renders of the view layer use the preview material (the panel says so)."""
    return _is_preview_material(context.view_layer.material_override)


def clear_preview(context):
    """Undo show_preview and render_preview: viewports still showing the attribute get their shading
    back (one the user has changed since is left alone), the view layer its previous override, and the
    preview material is removed when nothing else uses it. Returns True when something was undone."""
    undone = False
    screen = context.screen
    if screen is not None and SHADING_KEY in screen:
        saved = json.loads(screen[SHADING_KEY])
        for key, shading in _view3d_shadings(screen):
            if key in saved and _shading(shading) == SHADING:
                _set_shading(shading, saved[key])
        del screen[SHADING_KEY]
        undone = True
    vl = context.view_layer
    before = vl.get(OVERRIDE_KEY, "")
    if _is_preview_material(vl.material_override):
        vl.material_override = bpy.data.materials.get(before) if before else None
        undone = True
    if OVERRIDE_KEY in vl:
        del vl[OVERRIDE_KEY]
    mat = bpy.data.materials.get(PREVIEW_MATERIAL)
    if _is_preview_material(mat) and mat.users == 0:
        bpy.data.materials.remove(mat)
    return undone
