"""bpy.ops.radiosity.apply_to_materials(): the baked light of the selected meshes in their own
materials (renders, EEVEE, Cycles and the glTF exporter show it); bpy.ops.radiosity.remove_from_materials():
every material, slot and node tree as before. One undo step each. The logic: output/materials.py.
Their buttons: the sub-panel "Baked Light in Materials" of the Radiosity tab (registered after panels.py)."""
import traceback

import bpy

from ..output import gltf, materials


def _attribute(context):
    rs = context.scene.radiosity
    return rs.get("_last_attribute") or rs.attribute_name or "Radiosity"


def _names(names, most=3):
    return ", ".join(f"'{n}'" for n in names[:most]) + (f" and {len(names) - most} more" if len(names) > most else "")


def summary(done):
    """One line for the user: what was changed, and what a glTF export holds."""
    parts = [f"Baked light in the materials of {len(done.objects)} object(s)"]
    if done.edited:
        parts.append(f"edited {_names(done.edited)}")
    if done.copies:
        parts.append(f"copies {_names(done.copies)} (materials shared by objects with other light)")
    if done.new:
        parts.append(f"new {_names(done.new)} (objects without material)")
    return ("; ".join(parts) + ". Camera rays see the baked light, other rays your materials; a glTF export "
            "writes them unlit (KHR_materials_unlit: the lightmap as base colour texture on its own UV set, "
            "or the attribute as COLOR_0). Remove from Materials restores them")


class RADIOSITY_OT_apply_to_materials(bpy.types.Operator):
    """Put the baked light of the selected meshes into their own materials (renders and glTF show it)"""
    bl_idname = "radiosity.apply_to_materials"
    bl_label = "Apply to Materials"
    bl_description = ("Insert the baked light (lightmap or colour attribute) into the selected objects' own "
                      "materials: renders, EEVEE, Cycles and the glTF exporter show it. Materials shared with "
                      "objects of other light are copied; applying again replaces; Remove from Materials undoes it")
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        try:
            gltf.heal()
            done = materials.apply(list(context.selected_objects), _attribute(context))
        except materials.MaterialsError as exc:
            self.report({"WARNING"}, str(exc))
            return {"CANCELLED"}
        except Exception as exc:           # a bug: report it, keep the traceback for the console
            traceback.print_exc()
            self.report({"WARNING"}, f"Applying the baked light failed: {type(exc).__name__}: {exc}")
            return {"CANCELLED"}
        for text in done.warnings:
            self.report({"WARNING"}, text)
        self.report({"INFO"}, summary(done))
        return {"FINISHED"}


class RADIOSITY_OT_remove_from_materials(bpy.types.Operator):
    """Take the baked light out of every material again: node trees, slots and materials as before"""
    bl_idname = "radiosity.remove_from_materials"
    bl_label = "Remove from Materials"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        if not materials.is_applied():
            self.report({"INFO"}, "No baked light in any material")
            return {"CANCELLED"}
        try:
            gltf.heal()
            materials.remove()
        except Exception as exc:           # a bug: report it, keep the traceback for the console
            traceback.print_exc()
            self.report({"WARNING"}, f"Removing the baked light failed: {type(exc).__name__}: {exc}")
            return {"CANCELLED"}
        self.report({"INFO"}, "Materials restored: the baked light is out of every material")
        return {"FINISHED"}


class RADIOSITY_PT_materials(bpy.types.Panel):
    bl_label = "Baked Light in Materials"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Radiosity"
    bl_parent_id = "RADIOSITY_PT_bake"

    def draw(self, context):
        layout = self.layout
        row = layout.row(align=True)
        row.operator("radiosity.apply_to_materials", icon="MATERIAL")
        row.operator("radiosity.remove_from_materials", icon="X")
        if materials.is_applied():
            layout.label(text="Materials show the baked light (camera rays)", icon="INFO")


CLASSES = (RADIOSITY_OT_apply_to_materials, RADIOSITY_OT_remove_from_materials, RADIOSITY_PT_materials)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
