"""Radiosity add-on for Blender. The engine lives in `core` (pure NumPy, no bpy)."""
