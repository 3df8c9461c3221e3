"""Bake results -> Blender data: attributes.py (colour attributes), preview.py (viewport, progressive
and render previews), lightmap.py (UV layer, texels, float images, EXR, texture preview),
materials.py (the baked light in the objects' own materials), gltf.py (lightmaps in glTF exports)."""
