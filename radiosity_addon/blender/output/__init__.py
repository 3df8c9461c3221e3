"""Bake results -> Blender data: attributes.py (colour attributes), preview.py (viewport, progressive
and render previews), lightmap.py (UV layer, texels, float images, EXR, texture preview)."""
