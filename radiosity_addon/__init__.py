"""Radiosity add-on for Blender. The engine lives in `core` (pure NumPy, no bpy); the Blender glue in
`blender`. This file only registers: it works as a legacy add-on, as a Blender 4.2+ extension and as
`import radiosity_addon; radiosity_addon.register()` with bpy as a Python module. The Blender modules
are imported on registration, so `import radiosity_addon.core` needs no bpy."""


def _modules():
    from .blender.ui import operators, panels, properties
    return properties, operators, panels


def register():
    for module in _modules():
        module.register()


def unregister():
    for module in reversed(_modules()):
        module.unregister()
