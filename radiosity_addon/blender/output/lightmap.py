"""Lightmap textures: the UV layer, texels gathered in the worker, float images, EXR, viewport preview.

Each selected mesh object gets a float image IMAGE_FORMAT ("<object name> Radiosity") holding exitant
radiance B/pi in W/(m^2 sr), linear RGB, alpha 1: the units of the colour attribute; with the atlas
option (scene.radiosity.lightmap_atlas) all of them share one image ATLAS_NAME ("Radiosity Atlas"),
each object on its own part of it (new UV layers are packed together by one Lightmap Pack). Its texels
live on the UV layer UV_NAME ("RadiosityLightmap"): used as it is when the mesh has it, otherwise
created and filled by Blender's Lightmap Pack (bl_operators.uvcalc_lightmap, the function behind
bpy.ops.uv.lightmap_pack: every face its own non-overlapping box, `margin` pixels of space around
each; called directly, not through the operator, which caps the margin at 1% of the UV square,
1.3 pixels at 128, and works on the selected objects of a context). The user's other UV layers,
the active UV layer and the render UV layer are not changed (only on a mesh that had no UV layer
does the new one become both, as Blender makes its first one).

Stages, as for attributes (job.py): prepare_uv() on the main thread before the worker starts (it is
undone by discard_uv() when the bake does not finish); layout() reads the evaluated mesh's UVs and
loop triangles (main thread); core.outputs.lightmaps.texel_values() rasterises and gathers in the
worker (NumPy only, core/outputs/lightmaps.py and texels.py): every covered texel is gathered at its own surface points with their
shading normals, on the side the colour attribute shows (core.outputs.sides.chosen_sides), and holds
the mean over the texel (the parts of it under other objects, in contact or inside them, dark, as
in a Cycles texture bake); only the texels no island covers are dilated; write_image() and
save_exr() at the end.
An atlas gathers every object as texel_values() does (object_texels()),
core.outputs.lightmaps.Atlas.add() lays them into one image, noting texels that two objects'
islands share, and Atlas.image() dilates into the texels no object covers.
"""
import contextlib
import io
import os

import bpy
import numpy as np

from ...core.outputs.lightmaps import Layout
from ..extract.meshes import _mesh_arrays, _polygon_geometry
from .preview import SHADING, show_preview

UV_NAME = "RadiosityLightmap"
IMAGE_FORMAT = "{} Radiosity"
#: the one image of an atlas bake (scene.radiosity.lightmap_atlas)
ATLAS_NAME = "Radiosity Atlas"
#: ID property marking images the add-on made
IMAGE_TAG = "radiosity_lightmap"
#: ID property of a baked image and of a baked mesh: what it holds, "RADIANCE" or "LIGHT"
#: (scene.radiosity.contents; core.outputs.shading)
CONTENTS_KEY = "radiosity_contents"
#: accepted pixels per side (larger images are refused: the texels would need gigabytes)
MIN_SIZE, MAX_SIZE = 8, 8192
#: bytes the rasteriser and the gather keep per sub-sample (points, normals, polygon, flags, region
#: label, values), and the adaptive gather's (irradiance, distance scale, noise, lattice
#: coordinates, key and order, flags: core/outputs/texel_cache.py)
BYTES_PER_SAMPLE = 3 * 8 + 3 * 4 + 4 + 2 + 1 + 3 * 8 + 8 + (3 * 8 + 8 + 8 + 4 * 8 + 4)
#: a lightmap bake is refused when its texels alone would need more than this
MEMORY_LIMIT = 4 << 30
#: preview: an unlinked Image Texture node made active in the object's materials (what solid
#: viewports in Texture colour mode show); the previous active node / UV layer kept as ID properties
PREVIEW_NODE = "Radiosity Lightmap"
NODE_KEY = "radiosity_active_node"
UV_KEY = "radiosity_active_uv"
TEXTURE_SHADING = ("SOLID", "TEXTURE", "FLAT")


class LightmapError(Exception):
    """A lightmap that cannot be baked; the message is for the user."""


def image_name(obj):
    return IMAGE_FORMAT.format(obj.name)


def image_size(settings, area):
    """Pixels per side for an object of surface `area` m^2 (one side): Lightmap Size, or with Texel
    Density sqrt(area) x density rounded to a multiple of 4 and clamped to MIN_SIZE..MAX_SIZE."""
    if settings.lightmap_sizing == "DENSITY":
        size = int(4 * round(np.sqrt(max(area, 0.0)) * settings.lightmap_density / 4))
        return int(np.clip(size, MIN_SIZE, MAX_SIZE))
    return int(settings.lightmap_size)


def check(objects, settings, samples):
    """{object name: size}; raises LightmapError for meshes without faces, sizes out of range and
    bakes whose texels would not fit in memory. With settings.lightmap_atlas every object gets the
    atlas's size (Texel Density: from the total area, a mesh shared by several objects counted once),
    and the meshes must either all have the UV map UV_NAME or none (a new layout would overlap theirs)."""
    atlas = bool(settings.lightmap_atlas)
    areas, meshes = {}, {}
    for obj in objects:
        me = obj.data
        if len(me.polygons) == 0:
            raise LightmapError(f"'{obj.name}' has no faces: a lightmap needs faces")
        if UV_NAME not in me.uv_layers and (me.library is not None or len(me.uv_layers) >= 8):
            why = "is linked from a library" if me.library is not None else "has 8 UV maps already"
            raise LightmapError(f"Cannot add the UV map '{UV_NAME}' to '{obj.name}': its mesh {why}")
        co, cvert, _, lstart, ltotal, _, _ = _mesh_arrays(obj.matrix_world, me)
        areas[obj.name] = float(_polygon_geometry(co[cvert], lstart, ltotal)[1].sum())
        meshes.setdefault(me.name_full, obj)
    if atlas:
        have = [o.name for o in meshes.values() if UV_NAME in o.data.uv_layers]
        lack = [o.name for o in meshes.values() if UV_NAME not in o.data.uv_layers]
        if have and lack:
            raise LightmapError(
                f"Atlas: {_names(have)} already {'has' if len(have) == 1 else 'have'} the UV map '{UV_NAME}' but "
                f"{_names(lack)} not, and a new layout would overlap theirs: remove '{UV_NAME}' from all of them "
                "(the bake then packs them together) or lay it out on each")
        size = image_size(settings, sum(areas[o.name] for o in meshes.values()))
        sizes = {obj.name: size for obj in objects}
        images = [size]
    else:
        sizes = {obj.name: image_size(settings, areas[obj.name]) for obj in objects}
        images = list(sizes.values())
    for size in images:
        if not MIN_SIZE <= size <= MAX_SIZE:
            raise LightmapError(f"Lightmap size {size} is out of range: use {MIN_SIZE} to {MAX_SIZE} pixels")
    need = sum(s * s for s in images) * samples ** 2 * BYTES_PER_SAMPLE
    if need > MEMORY_LIMIT:
        raise LightmapError(f"Lightmaps too large: their texels need about {need / 2 ** 30:.1f} GiB (limit "
                            f"{MEMORY_LIMIT / 2 ** 30:.0f} GiB); use smaller images or fewer Texel Samples")
    return sizes


def _names(names, most=5):
    return ", ".join(f"'{n}'" for n in names[:most]) + (f" and {len(names) - most} more" if len(names) > most else "")


def prepare_uv(objects, sizes, margin, atlas=False):
    """Give every mesh of `objects` the UV layer UV_NAME (main thread): meshes that lack it get a new
    layer filled by Lightmap Pack with `margin` pixels around each face (at that object's image
    size). atlas: those meshes are packed together into one layout (Lightmap Pack's "pack in one"),
    so that no two objects' faces overlap. Returns [(mesh, created layer name, previous active
    layer name)] for discard_uv()."""
    from bl_operators.uvcalc_lightmap import lightmap_uvpack

    def pack(meshes, size):
        # (division of the UV square that is one box margin: margin pixels of this image)
        div = max(1, int(size / margin)) if margin > 0 else 1 << 30
        with contextlib.redirect_stdout(io.StringIO()):          # (it prints its stages)
            lightmap_uvpack(meshes, PREF_SEL_ONLY=False, PREF_NEW_UVLAYER=False, PREF_PACK_IN_ONE=atlas,
                            PREF_BOX_DIV=12, PREF_MARGIN_DIV=div)

    created, seen, renders, size = [], set(), [], 0
    try:
        for obj in objects:
            me = obj.data
            if me.name_full in seen or UV_NAME in me.uv_layers:
                seen.add(me.name_full)
                continue
            seen.add(me.name_full)
            before = me.uv_layers.active.name if me.uv_layers.active is not None else None
            render = next((uv.name for uv in me.uv_layers if uv.active_render), None)
            layer = me.uv_layers.new(name=UV_NAME, do_init=False)
            if layer is None:
                raise LightmapError(f"Cannot add the UV map '{UV_NAME}' to '{obj.name}'")
            created.append((me, layer.name, before))
            renders.append(render)
            me.uv_layers.active = layer          # (Lightmap Pack writes the active layer)
            size = sizes[obj.name]
            if not atlas:
                pack([me], size)
        if atlas and created:                    # (every object has the atlas's size)
            pack([me for me, _, _ in created], size)
    except BaseException:
        discard_uv(created)
        raise
    for (me, _, before), render in zip(created, renders):
        if before is not None:
            me.uv_layers.active = me.uv_layers[before]
        if render is not None:
            me.uv_layers[render].active_render = True
        me.update()
    return created


def discard_uv(created):
    """Remove the UV layers prepare_uv() created and give back the active ones (bake not finished)."""
    for me, name, before in reversed(created):
        try:
            layer = me.uv_layers.get(name)
        except ReferenceError:
            continue
        if layer is not None:
            me.uv_layers.remove(layer)
        if before is not None and before in me.uv_layers:
            me.uv_layers.active = me.uv_layers[before]
    created.clear()


def layout(part, size, depsgraph, atlas=False):
    """Layout of a MeshPart from its object's evaluated mesh (main thread)."""
    obj = part.obj
    mesh = obj.evaluated_get(depsgraph).to_mesh()
    try:
        layer = mesh.uv_layers.get(UV_NAME)
        if layer is None or len(mesh.loops) != len(part.corner_pos):
            raise LightmapError(f"'{obj.name}': its modifiers drop the UV map '{UV_NAME}'; apply them or "
                                "add the UV map after them")
        uv = np.empty(2 * len(mesh.loops))
        layer.data.foreach_get("uv", uv)
        mesh.calc_loop_triangles()
        tri = np.empty(3 * len(mesh.loop_triangles), dtype=np.int64)
        mesh.loop_triangles.foreach_get("loops", tri)
    finally:
        obj.evaluated_get(depsgraph).to_mesh_clear()
    return Layout(obj.name, part, int(size), uv.reshape(-1, 2), tri.reshape(-1, 3),
                  ATLAS_NAME if atlas else image_name(obj), obj.data.name_full)


# --------------------------------------------------------------------------- images (main thread)
def write_image(name, rgb):
    """The float image `name` (created, or re-used and resized) holding rgb (H,W,3), alpha 1."""
    H, W = rgb.shape[:2]
    image = bpy.data.images.get(name)
    if image is not None and (image.source not in ("GENERATED", "FILE") or image.library is not None):
        image.name = name + ".old"               # a movie, sequence or linked image: leave it, make ours
        image = None
    if image is None:
        image = bpy.data.images.new(name, W, H, alpha=True, float_buffer=True, is_data=False)
    else:
        if image.packed_file is not None:
            image.unpack(method="REMOVE")
        if image.source != "GENERATED":
            image.source = "GENERATED"
            image.filepath_raw = ""
        image.use_generated_float = True
        image.generated_width, image.generated_height = W, H
        if tuple(image.size) != (W, H):
            image.scale(W, H)
    image[IMAGE_TAG] = True
    _linear(image)
    rgba = np.ones((H, W, 4), dtype=np.float32)
    rgba[..., :3] = rgb
    image.pixels.foreach_set(rgba.ravel())
    image.update()
    return image


def _linear(image):
    """Scene-linear colour space (its name differs between OCIO configs)."""
    names = [item.identifier for item in image.colorspace_settings.bl_rna.properties["name"].enum_items]
    for want in ("Linear Rec.709", "Linear", "scene_linear"):
        if want in names:
            image.colorspace_settings.name = want
            return


def save_exr(image, scene, directory, depth="32"):
    """Save `image` as a linear OpenEXR (RGBA, ZIP) `<directory>/<clean image name>.exr` (spaces
    become '_') with Image.save_render and the scene's render image settings, put back afterwards
    (Image.save would label the EXR sRGB). The image then refers to the file (it is loaded from it
    when the .blend is opened again). Returns the absolute path."""
    folder = bpy.path.abspath(directory or "//")
    if directory.startswith("//") and not bpy.data.filepath:
        raise LightmapError(f"Cannot save the lightmaps to '{directory}': the .blend is not saved yet "
                            "(choose an absolute directory)")
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, bpy.path.clean_name(image.name) + ".exr")
    settings = scene.render.image_settings
    keep = {k: getattr(settings, k) for k in ("file_format", "color_mode", "color_depth", "exr_codec")}
    keep_cm = getattr(settings, "color_management", None)
    try:
        settings.file_format = "OPEN_EXR"
        settings.color_mode = "RGBA"
        settings.color_depth = depth
        settings.exr_codec = "ZIP"
        image.save_render(path, scene=scene)
    finally:
        settings.file_format = keep["file_format"]      # first: the other values depend on the format
        for k in ("color_mode", "color_depth", "exr_codec"):
            try:
                setattr(settings, k, keep[k])
            except TypeError:           # a value the restored format does not have
                pass
        if keep_cm is not None:
            settings.color_management = keep_cm
    image.filepath_raw = path
    image.source = "FILE"
    _linear(image)
    return path


# --------------------------------------------------------------------------- viewport preview
def show_texture_preview(context, objects, images=None):
    """Solid viewports show each object's lightmap: an unlinked Image Texture node of its image is
    made the active node of its materials (a material shared by several baked objects shows the
    last one's image), its UV_NAME layer the active UV layer, viewports in Texture colour mode.
    images: {object name: image name} (default image_name(obj); an atlas: ATLAS_NAME for all).
    Renders do not change (the node is linked to nothing). Returns the names of objects without a
    material with a node tree (they cannot show it)."""
    if context.screen is None:           # no viewport to show it in (as preview.show_preview)
        return []
    bare = []
    for obj in objects:
        image = bpy.data.images.get((images or {}).get(obj.name) or image_name(obj))
        me = obj.data
        if image is None or UV_NAME not in me.uv_layers:
            continue
        if UV_KEY not in me:
            me[UV_KEY] = me.uv_layers.active.name if me.uv_layers.active is not None else ""
        me.uv_layers.active = me.uv_layers[UV_NAME]
        mats = [s.material for s in obj.material_slots if s.material is not None and s.material.library is None]
        mats = [m for m in mats if m.node_tree is not None]
        if not mats:
            bare.append(obj.name)
        for mat in mats:
            nodes = mat.node_tree.nodes
            node = nodes.get(PREVIEW_NODE)
            if NODE_KEY not in mat:
                mat[NODE_KEY] = nodes.active.name if nodes.active is not None and nodes.active != node else ""
            if node is None:
                node = nodes.new("ShaderNodeTexImage")
                node.name = node.label = PREVIEW_NODE
                node.location = (-600, 600)
            node.image = image
            nodes.active = node
    untexture_viewports(context)     # (so that show_preview keeps the shading from before the first bake)
    show_preview(context)
    for shading in _shadings(context):
        shading.color_type = TEXTURE_SHADING[1]
    return bare


def _shadings(context):
    screen = context.screen
    return [space.shading for area in (screen.areas if screen is not None else ())
            for space in area.spaces if space.type == "VIEW_3D"]


def untexture_viewports(context):
    """Viewports showing the lightmap preview show the attribute preview's shading instead, which
    preview.show_preview / clear_preview know."""
    for s in _shadings(context):
        if (s.type, s.color_type, s.light) == TEXTURE_SHADING:
            s.color_type = SHADING[1]


def clear_texture_preview(context):
    """Undo show_texture_preview (before preview.clear_preview, which then restores the viewports):
    preview nodes removed, active nodes and UV layers given back. True when something was undone."""
    undone = False
    for mat in bpy.data.materials:
        if NODE_KEY not in mat:
            continue
        nodes = mat.node_tree.nodes if mat.node_tree is not None else None
        if nodes is not None:
            node = nodes.get(PREVIEW_NODE)
            if node is not None:
                nodes.remove(node)
            before = nodes.get(mat[NODE_KEY])
            if before is not None:
                nodes.active = before
        del mat[NODE_KEY]
        undone = True
    for me in bpy.data.meshes:
        if UV_KEY not in me:
            continue
        before = me[UV_KEY]
        if before and before in me.uv_layers:
            me.uv_layers.active = me.uv_layers[before]
        del me[UV_KEY]
        undone = True
    untexture_viewports(context)     # clear_preview then restores them
    return undone
