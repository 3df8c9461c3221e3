"""Blender layer: a thin adapter between Blender data and the NumPy core.

extract/   Blender scene -> core Scene          output/   core Result -> attributes, lightmaps, previews
job.py     prepare / run / finish one bake      ui/       properties, operators, panels (registered)
compat.py  what differs between Blender versions
"""
