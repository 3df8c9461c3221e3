"""User interface, the classes Blender registers: properties.py (scene.radiosity, Object.radiosity_side),
operators.py (bpy.ops.radiosity.bake, render_preview, clear_preview), material_ops.py
(bpy.ops.radiosity.apply_to_materials, remove_from_materials), panels.py (the sidebar tab)."""
