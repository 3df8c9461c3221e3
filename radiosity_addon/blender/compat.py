"""What differs between the Blender versions the add-on supports (4.2 LTS to 5.2 LTS).

Node trees: in 4.2 new materials and worlds have none and `use_nodes` says whether the tree is
rendered; from 5.0 every material and world has a node tree that is always rendered, and
`Material.use_nodes` / `World.use_nodes` are deprecated (5.2 warns; they go away in 6.0). So
`use_nodes` is read and written only before 5.0.

A mesh without a material: Cycles 4.2 renders it with a Diffuse BSDF of 0.8, Cycles 5.0 and later
with a default Principled BSDF of Base Color 0.8 (measured: diffuse reflectance 0.8 and 0.770).
"""
import bpy

#: Blender 5.0 and later: materials and worlds always render their node tree.
NODE_TREES_ALWAYS = bpy.app.version >= (5, 0)
#: Blender 5.0 and later: a mesh without a material renders as a default Principled BSDF
DEFAULT_SURFACE_PRINCIPLED = bpy.app.version >= (5, 0)


def node_tree(idblock):
    """The node tree Blender renders a material or world with, or None (4.2 with nodes off)."""
    if NODE_TREES_ALWAYS:
        return idblock.node_tree
    return idblock.node_tree if idblock.use_nodes else None


def ensure_node_tree(idblock):
    """The node tree of a material or world, switched on first where Blender 4.2 needs it."""
    if not NODE_TREES_ALWAYS and not idblock.use_nodes:
        idblock.use_nodes = True
    return idblock.node_tree
