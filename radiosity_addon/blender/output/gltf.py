"""Blender's glTF exporter and the float lightmaps: the exporter saves an Image Texture's image as a
PNG of its pixel values as they are, so a linear float lightmap would land in the sRGB base colour
slot undecoded (too dark in every viewer). While an export runs (the exporter calls the add-on's
glTF2_pre_export_callback / glTF2_post_export_callback, radiosity_addon/__init__.py), each
lightmap node apply() inserted reads instead an 8-bit sRGB copy "<image> (sRGB)" of its image:
linear B/pi clipped to [0, 1] (1 = display white: glTF's unlit colour cannot exceed it) and
sRGB-encoded, which viewers decode back to the linear value. Afterwards the nodes read the float
image again and the copies are deleted; heal() does that too if an export failed half-way.
"""
import bpy
import numpy as np

from .lightmap import IMAGE_TAG
from .materials import TAG

#: ID property of the sRGB copies: the name of the float image copied
COPY_KEY = "radiosity_gltf_copy_of"
SUFFIX = " (sRGB)"


def srgb_encode(linear):
    """sRGB transfer function of linear values in [0, 1] (IEC 61966-2-1)."""
    c = np.clip(linear, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def _lightmap_nodes():
    for mat in bpy.data.materials:
        tree = mat.node_tree if TAG in mat else None
        for node in (tree.nodes if tree is not None else ()):
            if node.get(TAG) and node.bl_idname == "ShaderNodeTexImage" and node.image is not None:
                yield node


def srgb_copy(image):
    """A new 8-bit sRGB image holding `image`'s linear pixels clipped to [0, 1] and sRGB-encoded."""
    w, h = image.size
    px = np.empty(w * h * 4, dtype=np.float32)
    image.pixels.foreach_get(px)
    px = px.reshape(-1, 4)
    px[:, :3] = srgb_encode(px[:, :3].astype(np.float64))
    px[:, 3] = 1.0
    copy = bpy.data.images.new(image.name + SUFFIX, w, h, alpha=False, float_buffer=False)
    copy.colorspace_settings.name = "sRGB"
    copy.pixels.foreach_set(px.ravel())
    copy[COPY_KEY] = image.name
    return copy


def pre_export(export_settings=None):
    """Lightmap nodes read sRGB copies of their float images (see the module docstring)."""
    heal()
    copies = {}
    for node in list(_lightmap_nodes()):
        image = node.image
        if not image.is_float or not image.get(IMAGE_TAG) or image.size[0] * image.size[1] == 0:
            continue
        if image.name not in copies:
            copies[image.name] = srgb_copy(image)
        node.image = copies[image.name]


def heal(export_settings=None):
    """The nodes read their float images again; the sRGB copies are deleted."""
    for node in list(_lightmap_nodes()):
        original = node.image.get(COPY_KEY)
        if original is not None and original in bpy.data.images:
            node.image = bpy.data.images[original]
    for image in [i for i in bpy.data.images if COPY_KEY in i]:
        bpy.data.images.remove(image)


post_export = heal
