"""The baked light in the objects' own materials: apply() inserts it, remove() takes it out again exactly.

What is inserted. One shared node group GROUP_NAME ("Radiosity Baked Light"; inputs Shader, Light,
Albedo; output Shader) computes

    Mix Shader(Light Path > Is Camera Ray, Shader, Emission(Light x Albedo, strength 1))

so camera rays see an emission of exactly the baked value (Cycles and EEVEE render an emission of
colour C, strength 1, as radiance C W/(m^2 sr): the units of the bake) and every other ray (shadows,
bounces, reflections) sees the material as it was. In each material, on every Material Output,
the group is put between the Surface input and the shader that fed it; its Light comes from the
baked output of the object: the lightmap (Image Texture, Linear, Extend, read through a UV Map node
naming UV_NAME) or the colour attribute (Color Attribute node). Albedo:
- contents RADIANCE (the bake's B/pi, albedo included): white, so the emission is the baked value;
- contents LIGHT (irradiance/pi, what a white diffuse surface would show): the material's diffuse
  albedo, the link into the Base Color (Principled BSDF, times (1 - Metallic)(1 - Transmission) and
  the share its specular layer leaves, extract.materials.principled_diffuse)
  or Color (Diffuse BSDF) of the shader on the output, or else the constant reflectance the bake
  itself used (extract.materials.material_properties).
Every inserted node carries the ID property TAG; the material keeps (TAG, JSON) what its Surface
inputs were linked to, so remove() restores nodes, links, values and active node exactly.

This layout is also what Blender's glTF exporter reads as an unlit material (KHR_materials_unlit:
its "light path trick" with an Emission), with the lightmap as baseColorTexture on the texture
coordinate set of UV_NAME, or the colour attribute as COLOR_0; a constant Albedo becomes the
baseColorFactor (so LIGHT x constant albedo exports exactly). glTF has one base colour texture: LIGHT
with a texture on the Base Color exports the light alone (GLTF_LIGHT_ONLY).

Which material gets it. A material is edited in place when every object that uses it (in any scene)
is applied with the same baked output (the same lightmap or atlas, or the colour attribute);
otherwise each baked output gets its own copy "<material> (<image or attribute>)" (COPY_TAG), put
in the object's slot with link 'OBJECT', so the mesh and the other objects keep the original. So
does a material that renders no node tree (Blender 4.2 with nodes off: its copy gets a Principled
BSDF of its viewport colour, metallic and roughness, what Cycles renders for it). An object without
a material (no slot, or an empty slot) gets a new material (Principled BSDF of
Cycles' default Base Color, 0.8) in an object-linked slot, a mesh without slots a slot (SLOT_TAG).
Objects keep (TAG, JSON) their slots' previous link and object material. Applying again first
removes everything and applies to the objects applied before plus the selected ones.
"""
import json
from collections import defaultdict
from typing import NamedTuple

import bpy

from ..compat import NODE_TREES_ALWAYS, node_tree
from ..extract.materials import BAKED_LIGHT_KEY, DEFAULT_BASE_COLOR, material_properties, principled_diffuse
from .lightmap import ATLAS_NAME, CONTENTS_KEY, IMAGE_TAG, UV_NAME, image_name

GROUP_NAME = "Radiosity Baked Light"
#: ID property on inserted nodes (True), edited materials and applied objects (JSON: how to restore)
TAG = BAKED_LIGHT_KEY
#: ID property on materials apply() made: the original's name for a copy, "" for a new material
COPY_TAG = "radiosity_baked_copy"
#: ID property on meshes that got a material slot from apply() (the number of slots added)
SLOT_TAG = "radiosity_baked_slot"
#: what CONTENTS_KEY on a lightmap (image) or a colour attribute's mesh says it holds: B/pi or H/pi
RADIANCE, LIGHT = "RADIANCE", "LIGHT"
#: object ID property naming the object's lightmap image, when the bake records it
OBJECT_IMAGE_KEY = "radiosity_image"
#: what the glTF exporter writes for LIGHT with a texture on the Base Color
GLTF_LIGHT_ONLY = ("glTF cannot multiply two textures: the export is unlit with the light alone "
                   "(its Base Color texture is not multiplied in)")


class MaterialsError(Exception):
    """The baked light cannot be applied; the message is for the user."""


class Source(NamedTuple):
    """A baked output: kind 'IMAGE' (lightmap on UV_NAME) or 'ATTRIBUTE', its name, its contents."""
    kind: str
    name: str
    contents: str


def baked_source(obj, attribute):
    """The baked output an object shows, or None: its lightmap image if it has one and the UV map
    UV_NAME (the image the object names in OBJECT_IMAGE_KEY, else '<object> Radiosity', else the
    atlas, each only if the add-on made it), otherwise the colour attribute `attribute`."""
    me = obj.data
    if UV_NAME in me.uv_layers:
        for name in (obj.get(OBJECT_IMAGE_KEY), image_name(obj), ATLAS_NAME):
            image = bpy.data.images.get(name) if isinstance(name, str) and name else None
            if image is not None and image.get(IMAGE_TAG):
                return Source("IMAGE", image.name, _contents(image))
    if attribute and attribute in me.color_attributes:
        return Source("ATTRIBUTE", attribute, _contents(me))
    return None


def _contents(idblock):
    value = str(idblock.get(CONTENTS_KEY, RADIANCE))
    return value if value in (RADIANCE, LIGHT) else RADIANCE


# --------------------------------------------------------------------------------------- the group
def _socket(sockets, identifier):
    return next(s for s in sockets if s.identifier == identifier)


def baked_light_group():
    """The shared node group (made when missing or when its interface is not the expected one)."""
    group = next((g for g in bpy.data.node_groups if g.get(TAG) and g.bl_idname == "ShaderNodeTree"), None)
    if group is not None:
        names = [(i.in_out, i.name) for i in group.interface.items_tree if i.item_type == "SOCKET"]
        if sorted(names) == sorted([("OUTPUT", "Shader"), ("INPUT", "Shader"), ("INPUT", "Light"),
                                    ("INPUT", "Albedo")]):
            return group
        group.name = GROUP_NAME + ".old"
        del group[TAG]
    group = bpy.data.node_groups.new(GROUP_NAME, "ShaderNodeTree")
    group[TAG] = True
    face = group.interface
    face.new_socket("Shader", in_out="OUTPUT", socket_type="NodeSocketShader")
    face.new_socket("Shader", in_out="INPUT", socket_type="NodeSocketShader",
                    description="The material's own surface: what every ray but camera rays sees")
    light = face.new_socket("Light", in_out="INPUT", socket_type="NodeSocketColor",
                            description="The baked value, linear, W/(m^2 sr)")
    light.default_value = (0.0, 0.0, 0.0, 1.0)
    albedo = face.new_socket("Albedo", in_out="INPUT", socket_type="NodeSocketColor",
                             description="White for baked radiance; the diffuse albedo for baked light")
    albedo.default_value = (1.0, 1.0, 1.0, 1.0)
    nodes, links = group.nodes, group.links
    gin, gout = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
    path, mix = nodes.new("ShaderNodeLightPath"), nodes.new("ShaderNodeMixShader")
    emit = nodes.new("ShaderNodeEmission")
    times = nodes.new("ShaderNodeMix")
    times.data_type, times.blend_type, times.clamp_result = "RGBA", "MULTIPLY", False
    times.inputs["Factor"].default_value = 1.0
    emit.inputs["Strength"].default_value = 1.0
    for node, x, y in ((gin, -700, 0), (path, -400, 350), (times, -400, -150), (emit, -150, -150),
                       (mix, 100, 50), (gout, 320, 50)):
        node.location = (x, y)
    links.new(path.outputs["Is Camera Ray"], mix.inputs[0])
    links.new(gin.outputs["Shader"], mix.inputs[1])
    links.new(gin.outputs["Light"], _socket(times.inputs, "A_Color"))
    links.new(gin.outputs["Albedo"], _socket(times.inputs, "B_Color"))
    links.new(_socket(times.outputs, "Result_Color"), emit.inputs["Color"])
    links.new(emit.outputs["Emission"], mix.inputs[2])
    links.new(mix.outputs["Shader"], gout.inputs["Shader"])
    return group


# --------------------------------------------------------------------------------------- one tree
def _outputs(tree):
    return [n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial"]


def _surface_shader(tree):
    """The shader node on the Surface of the output Cycles renders, or None (as extract does)."""
    outs = [n for n in _outputs(tree) if n.target in ("ALL", "CYCLES")]
    out = next((n for n in outs if n.is_active_output), outs[0] if outs else None)
    if out is None or not out.inputs["Surface"].is_linked:
        return None
    return out.inputs["Surface"].links[0].from_node


def _albedo(mat):
    """The diffuse albedo of LIGHT: (output socket to link, scale) when a node drives the Base
    Color / Color of the shader on the output, else (None, linear RGB the bake used)."""
    shader = _surface_shader(mat.node_tree)
    if shader is not None and shader.type in ("BSDF_PRINCIPLED", "BSDF_DIFFUSE"):
        colour = shader.inputs["Base Color" if shader.type == "BSDF_PRINCIPLED" else "Color"]
        if colour.is_linked:
            scale = 1.0
            if shader.type == "BSDF_PRINCIPLED":
                inp = shader.inputs
                scale = ((1 - inp["Metallic"].default_value) * (1 - inp["Transmission Weight"].default_value)
                         * principled_diffuse(inp["Roughness"].default_value, inp["IOR"].default_value,
                                              inp["Specular IOR Level"].default_value))
            return colour.links[0].from_socket, scale
    return None, tuple(float(c) for c in material_properties(mat, set())[0])


def _new(nodes, kind, name, location):
    node = nodes.new(kind)
    node.name = node.label = name
    node[TAG] = True
    node.location = location
    node.select = False
    return node


def insert(mat, source, group):
    """Insert the baked light of `source` into a material's node tree (see the module docstring).
    Returns True when the glTF export cannot carry it exactly (LIGHT with a linked albedo)."""
    state = {"active": "", "surfaces": []}
    tree = node_tree(mat)
    if tree is None:
        raise ValueError(f"material '{mat.name}' renders no node tree")
    nodes, links = tree.nodes, tree.links
    state["active"] = nodes.active.name if nodes.active is not None else ""
    albedo = _albedo(mat) if source.contents == LIGHT else (None, (1.0, 1.0, 1.0))
    outs = _outputs(tree)
    if not outs:                                           # a tree without output renders nothing
        outs = [_new(nodes, "ShaderNodeOutputMaterial", GROUP_NAME + " Output", (300, 300))]
    x = min(o.location.x for o in outs)
    y = max(o.location.y for o in outs) + 400
    if source.kind == "IMAGE":
        uv = _new(nodes, "ShaderNodeUVMap", GROUP_NAME + " UV", (x - 900, y))
        uv.uv_map = UV_NAME
        light = _new(nodes, "ShaderNodeTexImage", GROUP_NAME + " Image", (x - 650, y))
        light.image = bpy.data.images[source.name]
        light.interpolation, light.extension = "Linear", "EXTEND"
        links.new(uv.outputs["UV"], light.inputs["Vector"])
    else:
        light = _new(nodes, "ShaderNodeVertexColor", GROUP_NAME + " Attribute", (x - 650, y))
        light.layer_name = source.name
    if albedo[0] is None:        # (an RGB node: the glTF exporter reads it as the baseColorFactor)
        rgb = _new(nodes, "ShaderNodeRGB", GROUP_NAME + " Albedo", (x - 650, y - 250))
        rgb.outputs[0].default_value = (*albedo[1], 1.0)
        albedo_socket = rgb.outputs[0]
    else:
        albedo_socket = albedo[0]
        if abs(albedo[1] - 1.0) > 1e-9:
            scale = _new(nodes, "ShaderNodeMix", GROUP_NAME + " Albedo", (x - 650, y - 250))
            scale.data_type, scale.blend_type = "RGBA", "MULTIPLY"
            scale.inputs["Factor"].default_value = 1.0
            _socket(scale.inputs, "B_Color").default_value = (*(max(albedo[1], 0.0),) * 3, 1.0)
            links.new(albedo_socket, _socket(scale.inputs, "A_Color"))
            albedo_socket = _socket(scale.outputs, "Result_Color")
    for i, out in enumerate(outs):
        node = _new(nodes, "ShaderNodeGroup", GROUP_NAME, (out.location.x, out.location.y + 220 + 60 * i))
        node.node_tree = group
        node.width = 200
        surface = out.inputs["Surface"]
        record = [out.name, "", "", False]
        if surface.is_linked:
            link = surface.links[0]
            record = [out.name, link.from_node.name, link.from_socket.identifier, bool(link.is_muted)]
            shader = link.from_socket
            links.remove(link)
            links.new(shader, node.inputs["Shader"])
        links.new(light.outputs["Color"], node.inputs["Light"])
        links.new(albedo_socket, node.inputs["Albedo"])
        links.new(node.outputs["Shader"], surface)
        state["surfaces"].append(record)
    if state["active"]:
        nodes.active = nodes[state["active"]]
    mat[TAG] = json.dumps(state)
    return albedo[0] is not None


def restore(mat):
    """Undo insert(): the inserted nodes removed, the Surface links and the active node as they were.
    A material apply() did not edit is left alone; returns whether it was edited."""
    if TAG not in mat:
        return False
    state = json.loads(mat[TAG])
    tree = mat.node_tree
    if tree is not None:
        nodes, links = tree.nodes, tree.links
        for node in [n for n in nodes if n.get(TAG)]:
            nodes.remove(node)
        for out_name, node_name, identifier, muted in state.get("surfaces", []):
            out, node = nodes.get(out_name), nodes.get(node_name) if node_name else None
            if out is None or node is None:
                continue
            socket = next((s for s in node.outputs if s.identifier == identifier), None)
            if socket is not None:
                links.new(socket, out.inputs["Surface"]).is_muted = muted
        active = nodes.get(state.get("active", ""))
        if active is not None:
            nodes.active = active
    del mat[TAG]
    return True


# --------------------------------------------------------------------------------------- objects
class Applied(NamedTuple):
    """What apply() did: object names, edited materials, copies, new materials, skipped objects
    (no bake) and warnings for the user."""
    objects: list
    edited: list
    copies: list
    new: list
    skipped: list
    warnings: list


def _label(source):
    return source.name


def _assign(obj, index, mat, record):
    """Put `mat` in slot `index` of `obj`, linked to the object; `record` keeps what was there."""
    slot = obj.material_slots[index]
    link = slot.link
    slot.link = "OBJECT"
    before = slot.material
    record.append([index, link, before.name if before is not None else ""])
    slot.material = mat
    # (link stays OBJECT: the mesh's own material in that slot is unchanged)


def _slot_for_bare(obj):
    """Index of the slot a material-less object gets its new material in (a mesh without slots gets one)."""
    me = obj.data
    if len(obj.material_slots) == 0:
        me.materials.append(None)
        me[SLOT_TAG] = int(me.get(SLOT_TAG, 0)) + 1
    return len(obj.material_slots) - 1


def _pop_slot(me):
    """Remove the last material slot of a mesh and of the objects using it (Mesh.materials.pop()
    leaves the objects' slots; the operator removes both)."""
    if not len(me.materials):
        return
    obj = next((o for o in bpy.data.objects if o.data == me), None)
    if obj is None:
        me.materials.pop()
        return
    obj.active_material_index = len(me.materials) - 1
    with bpy.context.temp_override(object=obj, active_object=obj, selected_objects=[obj],
                                   selected_editable_objects=[obj]):
        bpy.ops.object.material_slot_remove()


def _material_users():
    """{material name_full: set of object names_full} over every object of the file."""
    users = defaultdict(set)
    for obj in bpy.data.objects:
        for slot in getattr(obj, "material_slots", ()):
            if slot.material is not None:
                users[slot.material.name_full].add(obj.name_full)
    return users


def _principled_tree(mat, colour, metallic=0.0, roughness=0.5):
    """Give `mat` (one the add-on made) a node tree: a Principled BSDF of these values on an output."""
    if not NODE_TREES_ALWAYS:
        mat.use_nodes = True
    tree = mat.node_tree
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    bsdf = tree.nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.inputs["Base Color"].default_value = (*colour[:3], 1.0)
    bsdf.inputs["Metallic"].default_value = metallic
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.location, out.location = (-300, 0), (100, 0)
    tree.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])


def _new_material(source):
    mat = bpy.data.materials.new(f"{GROUP_NAME} ({_label(source)})")
    mat[COPY_TAG] = ""
    _principled_tree(mat, DEFAULT_BASE_COLOR)
    mat.diffuse_color = (*DEFAULT_BASE_COLOR, 1.0)
    return mat


def _copy(mat, source):
    """A copy of `mat` for the objects showing `source`; a material that renders no node tree
    (Blender 4.2, nodes off) gets one that renders as it did: a Principled BSDF of its viewport
    colour, metallic and roughness (what Cycles renders for it)."""
    copy = mat.copy()
    copy.name = f"{mat.name} ({_label(source)})"
    copy[COPY_TAG] = mat.name
    if node_tree(copy) is None:
        _principled_tree(copy, mat.diffuse_color, mat.metallic, mat.roughness)
    return copy


def applied_objects():
    return [o for o in bpy.data.objects if TAG in o]


def is_applied():
    """Whether anything of apply() is in the file (the panel and remove use it)."""
    return bool(applied_objects()) or any(TAG in m or COPY_TAG in m for m in bpy.data.materials)


def apply(objects, attribute):
    """Put the baked light into the materials of `objects` (the selected objects; meshes count) and
    of every object applied before (first everything is removed, so applying again replaces; an
    object without a bake is skipped with a warning). attribute: the colour attribute's name.
    Raises MaterialsError, changing nothing, when no selected mesh has a bake; returns Applied."""
    objects = [o for o in objects if o.type == "MESH"]
    if not objects:
        raise MaterialsError("Select the baked mesh objects first")
    wanted, seen = [], set()
    for obj in objects + applied_objects():
        if obj.type == "MESH" and obj.name_full not in seen:
            seen.add(obj.name_full)
            wanted.append(obj)
    sources, skipped, warnings = {}, [], []
    for obj in wanted:
        if obj.library is not None or obj.data.library is not None:
            warnings.append(f"'{obj.name}' is linked from a library: its materials are not changed")
            continue
        source = baked_source(obj, attribute)
        if source is None:
            skipped.append(obj.name)
        else:
            sources[obj.name_full] = (obj, source)
    if skipped:
        warnings.insert(0, f"Not baked, skipped: {', '.join(repr(n) for n in skipped[:8])}"
                           + (f" and {len(skipped) - 8} more" if len(skipped) > 8 else "")
                           + f" (no lightmap on '{UV_NAME}' and no colour attribute '{attribute}')")
    if not any(o.name_full in sources for o in objects):
        raise MaterialsError(f"Nothing baked to apply: none of the selected objects has a lightmap or the colour "
                             f"attribute '{attribute}' (bake them first)")
    remove()                     # (checked first: a cancelled operator leaves no undo step)
    # plan: (material name_full or None, source) -> [(object, slot index or None)]
    plan, materials = defaultdict(list), {}
    for obj, source in sources.values():
        slots = [(i, s.material) for i, s in enumerate(obj.material_slots)]
        for i, mat in slots:
            if mat is not None:
                materials[mat.name_full] = mat
            plan[(mat.name_full if mat is not None else None, source)].append((obj, i))
        if not slots:
            plan[(None, source)].append((obj, None))
    users = _material_users()
    by_material = defaultdict(list)
    for mat_name, source in plan:
        by_material[mat_name].append(source)
    group = baked_light_group()
    records = defaultdict(list)              # object name_full -> slot records
    edited, copies, new, light_only = [], [], [], []
    for mat_name, keys in by_material.items():
        if mat_name is None:
            for source in keys:
                mat = _new_material(source)
                insert(mat, source, group)
                new.append(mat.name)
                for obj, index in plan[(None, source)]:
                    _assign(obj, _slot_for_bare(obj) if index is None else index, mat, records[obj.name_full])
            continue
        mat = materials[mat_name]
        owners = {n: sources[n][1] for n in users[mat_name] if n in sources}
        in_place = (mat.library is None and node_tree(mat) is not None and len(keys) == 1
                    and set(owners) == users[mat_name])
        if in_place:
            if insert(mat, keys[0], group):
                light_only.append(mat.name)
            edited.append(mat.name)
            continue
        for source in keys:
            copy = _copy(mat, source)
            if insert(copy, source, group):
                light_only.append(copy.name)
            copies.append(copy.name)
            for obj, index in plan[(mat_name, source)]:
                _assign(obj, index, copy, records[obj.name_full])
    for name, (obj, source) in sources.items():
        obj[TAG] = json.dumps({"slots": records.get(name, []), "source": list(source)})
    if light_only:
        warnings.append(f"{', '.join(repr(n) for n in light_only)}: {GLTF_LIGHT_ONLY}")
    return Applied([o.name for o, _ in sources.values()], edited, copies, new, skipped, warnings)


def remove():
    """Undo apply() everywhere in the file: object slots get back their link and object material,
    slots apply() added to meshes are removed, copies and new materials deleted (a copy someone
    else now uses is kept, its tree restored), edited trees restored exactly, the group deleted
    when unused. Returns the number of objects and materials given back."""
    count = 0
    for obj in applied_objects():
        try:
            state = json.loads(obj[TAG])
        except (TypeError, ValueError):
            state = {}
        for index, link, before in reversed(state.get("slots", [])):
            if index < len(obj.material_slots):
                slot = obj.material_slots[index]
                slot.link = "OBJECT"
                slot.material = bpy.data.materials.get(before) if before else None
                slot.link = link
        del obj[TAG]
        count += 1
    for me in bpy.data.meshes:
        if SLOT_TAG in me:
            for _ in range(int(me[SLOT_TAG])):
                _pop_slot(me)
            del me[SLOT_TAG]
    for mat in list(bpy.data.materials):
        made = COPY_TAG in mat
        if restore(mat) or made:
            count += 1
        if made:
            if mat.users == 0:
                bpy.data.materials.remove(mat)
            else:
                del mat[COPY_TAG]
    for group in [g for g in bpy.data.node_groups if g.get(TAG)]:
        if group.users == 0:
            bpy.data.node_groups.remove(group)
    return count
