"""Radiosity add-on for Blender. The engine lives in `core` (pure NumPy, no bpy); the Blender glue in
`blender`. This file only registers: it works as a legacy add-on, as a Blender 4.2+ extension and as
`import radiosity_addon; radiosity_addon.register()` with bpy as a Python module."""
from .blender import operators, panels, properties

_MODULES = (properties, operators, panels)


def register():
    for module in _MODULES:
        module.register()


def unregister():
    for module in reversed(_MODULES):
        module.unregister()
