"""3D viewport sidebar (N panel) tab "Radiosity": settings, presets, Bake button, last bake stats."""
import bpy

from ..output.preview import render_preview_on


class RADIOSITY_PT_bake(bpy.types.Panel):
    bl_label = "Radiosity"
    bl_idname = "RADIOSITY_PT_bake"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Radiosity"

    def draw(self, context):
        rs = context.scene.radiosity
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(rs, "quality", expand=True)
        col = layout.column()
        col.prop(rs, "patch_size")
        sub = col.column()
        sub.enabled = rs.patch_size == 0
        sub.prop(rs, "auto_patches")
        col.prop(rs, "form_factors")
        col.prop(rs, "solver")
        col.prop(rs, "tolerance")
        if rs.form_factors == "raycast":
            col.prop(rs, "rays_per_pair")
        col.prop(rs, "corner_values")
        if rs.corner_values == "GATHER":
            col.prop(rs, "gather_error")
        else:
            col.prop(rs, "smooth_angle")
        col.prop(rs, "two_sided")
        obj = context.active_object
        if rs.two_sided and obj is not None and obj.type == "MESH":
            col.prop(obj, "radiosity_side", text=f"Side of '{obj.name}'")
        col.prop(rs, "output")
        col.prop(rs, "contents")
        if rs.output != "TEXTURE":
            col.prop(rs, "attribute_name")
        if rs.output != "COLOR_ATTRIBUTE":
            box = col.column()
            box.prop(rs, "lightmap_atlas")
            box.prop(rs, "lightmap_sizing")
            if rs.lightmap_sizing == "FIXED":
                box.prop(rs, "lightmap_size")
            else:
                box.prop(rs, "lightmap_density")
            box.prop(rs, "lightmap_margin")
            box.prop(rs, "lightmap_samples")
            box.prop(rs, "lightmap_adaptive")
            box.prop(rs, "lightmap_pack")
            box.prop(rs, "lightmap_save")
            if rs.lightmap_save:
                box.prop(rs, "lightmap_directory")
                box.prop(rs, "lightmap_depth")
        col.prop(rs, "show_in_viewport")
        row = layout.row(align=True)
        row.scale_y = 1.5
        row.operator("radiosity.bake", icon="LIGHT_SUN")
        row = layout.row(align=True)
        row.operator("radiosity.render_preview", icon="SHADING_RENDERED")
        row.operator("radiosity.clear_preview", icon="X")
        if render_preview_on(context):
            layout.label(text="Renders show the baked light, not your materials (View Layer override)",
                         icon="INFO")


class RADIOSITY_PT_stats(bpy.types.Panel):
    bl_label = "Last Bake"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Radiosity"
    bl_parent_id = "RADIOSITY_PT_bake"

    def draw(self, context):
        rs = context.scene.radiosity
        col = self.layout.column(align=True)
        if rs.last_error:
            col.label(text=rs.last_error, icon="ERROR")
        if not rs.last_summary:
            col.label(text="Not baked yet")
            return
        col.label(text=f"Patches: {rs.last_patches}")
        col.label(text=f"Time: {rs.last_seconds:.2f} s")
        col.label(text=f"Iterations: {rs.last_iterations}, residual {rs.last_residual:.1e}")
        if rs.last_converged:
            col.label(text="Converged", icon="CHECKMARK")
        else:
            col.label(text="NOT converged", icon="ERROR")


CLASSES = (RADIOSITY_PT_bake, RADIOSITY_PT_stats)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
