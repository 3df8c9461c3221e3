"""Radiosity add-on for Blender. The engine lives in `core` (pure NumPy, no bpy); the Blender glue in
`blender`. This file only registers (and gives Blender's glTF exporter the two callbacks it looks
for in enabled add-ons, below): it works as a legacy add-on, as a Blender 4.2+ extension and as
`import radiosity_addon; radiosity_addon.register()` with bpy as a Python module. The Blender modules
are imported on registration, so `import radiosity_addon.core` needs no bpy."""


def _modules():
    from .blender.ui import material_ops, operators, panels, properties
    return properties, operators, panels, material_ops


def register():
    for module in _modules():
        module.register()


def unregister():
    for module in reversed(_modules()):
        module.unregister()


# Blender's glTF exporter calls these in every enabled add-on: the lightmaps apply_to_materials put in
# the materials are exported sRGB-encoded (blender/output/gltf.py)
def glTF2_pre_export_callback(export_settings):
    from .blender.output import gltf
    gltf.pre_export(export_settings)


def glTF2_post_export_callback(export_settings):
    from .blender.output import gltf
    gltf.post_export(export_settings)
