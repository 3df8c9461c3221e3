"""Blender layer: a thin adapter between Blender data and the NumPy core.

extract.py  Blender scene -> core Scene        write.py   core Result -> colour attributes
job.py      prepare / run / finish one bake    properties.py, operators.py, panels.py: UI
"""
