"""User interface, the classes Blender registers: properties.py (scene.radiosity, Object.radiosity_side),
operators.py (bpy.ops.radiosity.bake, render_preview, clear_preview), panels.py (the sidebar tab)."""
