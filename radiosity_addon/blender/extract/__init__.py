"""Blender scene -> core Scene: extract() and ExtractError (scene.py), from materials.py (reflectance,
emission), lights.py (lamps, world) and meshes.py (faces, corners, MeshPart, Extracted).

Units: Blender units are taken as metres, as Cycles does (the scene's unit scale is ignored); the
world space of the evaluated, modified meshes is used as is. Colours are linear RGB (Blender's
scene-linear space).
"""
from .scene import ExtractError, extract

__all__ = ["extract", "ExtractError"]
