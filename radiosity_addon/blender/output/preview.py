"""Previews: the progressive preview of a shooting solve (ProgressPreview), the viewport preview of the
attribute (show_preview), the opt-in render preview through the preview material (render_preview), and
clear_preview, which undoes them from the shading state kept on the screen and the view layer.
"""
import json

import bpy

from ..compat import ensure_node_tree
from .attributes import render_colour_name, set_render_colour, write_result

PREVIEW_MATERIAL = "Radiosity Preview"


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
