"""The baked light in the objects' own materials (bpy.ops.radiosity.apply_to_materials /
remove_from_materials, blender/output/materials.py) and in Blender's glTF export (output/gltf.py):
an exact round trip of every node tree and slot, undo, shared materials, objects without material,
applying twice, bad selections; the glTF file read back (unlit material, lightmap on the texture
coordinate set of RadiosityLightmap and sRGB-encoded, baseColorFactor for LIGHT, COLOR_0 for the
attribute); Cycles and EEVEE renders of the applied material against the lightmap's texels."""
import json
import os
import struct
from urllib.parse import unquote

import bpy
import numpy as np
import pytest

from radiosity_addon.blender.compat import NODE_TREES_ALWAYS
from radiosity_addon.blender.extract.materials import principled_diffuse
from radiosity_addon.blender.output import materials
from radiosity_addon.blender.output.gltf import COPY_KEY, srgb_encode
from radiosity_addon.blender.output.lightmap import UV_NAME
from tests.support.blender import (attribute, box_object, diffuse_material, floor_with_own_uv, grid, image_pixels,
                                   new_material, point_lamp, select_only, uv_coordinates)

W = 16          # lightmap pixels per side


def _bake(addon, *objs, output="TEXTURE", contents="RADIANCE"):
    addon.output = output
    addon.contents = contents
    addon.lightmap_size = W
    addon.quality = "PREVIEW"
    addon.patch_size = 0.5
    select_only(*objs)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}


def _apply(*objs):
    select_only(*objs)
    return bpy.ops.radiosity.apply_to_materials()


# --------------------------------------------------------------------------------------- the dump
_SIMPLE = {"BOOLEAN", "INT", "FLOAT", "STRING", "ENUM"}
_SKIP = {"rna_type", "dimensions", "bl_width_default", "bl_width_min", "bl_width_max", "bl_height_default",
         "bl_height_min", "bl_height_max"}


def _value(v):
    if isinstance(v, bpy.types.ID):
        return ("ID", v.name)
    if isinstance(v, (set, frozenset)):
        return tuple(sorted(v))
    if hasattr(v, "__len__") and not isinstance(v, str):
        return tuple(_value(x) for x in v)
    return v


def _props(struct):
    """Every simple RNA property of a struct (node or socket), ID pointers by name."""
    out = {}
    for p in struct.bl_rna.properties:
        k = p.identifier
        if k in _SKIP:
            continue
        if p.type in _SIMPLE or (p.type == "POINTER" and p.fixed_type is not None
                                 and issubclass(type(getattr(struct, k, None)), bpy.types.ID)):
            out[k] = _value(getattr(struct, k))
        elif p.type == "POINTER" and k == "parent":
            out[k] = getattr(struct, k).name if getattr(struct, k) is not None else None
    return out


def _tree(tree):
    if tree is None:
        return None
    nodes = {n.name: (n.bl_idname, _props(n), [_props(s) for s in n.inputs], [_props(s) for s in n.outputs],
                      sorted(n.keys()))
             for n in tree.nodes}
    links = sorted((k.from_node.name, k.from_socket.identifier, k.to_node.name, k.to_socket.identifier, k.is_muted)
                   for k in tree.links)
    return [n.name for n in tree.nodes], nodes, links, tree.nodes.active.name if tree.nodes.active else None


def _slots(obj):
    """(link, material, object-level material) per slot, and the mesh's own materials."""
    out = []
    for slot in obj.material_slots:
        link = slot.link
        slot.link = "OBJECT"
        own = slot.material.name if slot.material else None
        slot.link = link
        out.append((link, slot.material.name if slot.material else None, own))
    return out, [m.name if m else None for m in obj.data.materials]


def _dump():
    """Every material's node tree and ID properties, every object's slots, every datablock name."""
    mats = {m.name: (_tree(m.node_tree), sorted(m.keys()), None if NODE_TREES_ALWAYS else m.use_nodes)
            for m in bpy.data.materials}
    return (mats, {o.name: _slots(o) for o in bpy.data.objects if o.type == "MESH"},
            sorted(g.name for g in bpy.data.node_groups), sorted(i.name for i in bpy.data.images))


def _rich_material(name):
    """A material with some of everything: Mix Shader of a Diffuse and a Principled whose Base Color is
    an image through Mapping, a reroute, a frame, a second output for EEVEE only."""
    mat = new_material(name)
    tree = mat.node_tree
    nodes, links = tree.nodes, tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    out.target = "CYCLES"
    eevee = nodes.new("ShaderNodeOutputMaterial")
    eevee.target, eevee.location = "EEVEE", (300, -300)
    diffuse = nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (0.4, 0.5, 0.6, 1.0)
    principled = nodes.new("ShaderNodeBsdfPrincipled")
    principled.inputs["Roughness"].default_value = 0.31
    mix = nodes.new("ShaderNodeMixShader")
    mix.inputs[0].default_value = 0.25
    image = nodes.new("ShaderNodeTexImage")
    image.image = bpy.data.images.new("Wood", 4, 4)
    mapping, coords = nodes.new("ShaderNodeMapping"), nodes.new("ShaderNodeTexCoord")
    mapping.inputs["Scale"].default_value = (2.0, 3.0, 1.0)
    reroute, frame = nodes.new("NodeReroute"), nodes.new("NodeFrame")
    for i, node in enumerate(nodes):
        node.location = (-250.0 * i + 0.5, 40.0 * i - 0.25)
    image.parent = frame
    links.new(coords.outputs["UV"], mapping.inputs["Vector"])
    links.new(mapping.outputs["Vector"], image.inputs["Vector"])
    links.new(image.outputs["Color"], reroute.inputs[0])
    links.new(reroute.outputs[0], principled.inputs["Base Color"])
    links.new(diffuse.outputs[0], mix.inputs[1])
    links.new(principled.outputs[0], mix.inputs[2])
    links.new(mix.outputs[0], out.inputs["Surface"])
    links.new(principled.outputs[0], eevee.inputs["Surface"])
    nodes.active = diffuse
    return mat


def _round_trip_scene(addon):
    """A floor (two slots: a rich material linked to the mesh, another linked to the object over a
    third the mesh holds) with a lightmap, and a box whose lightmap image is deleted, so that it
    shows its colour attribute (in Blender 4.2 through a material with nodes off)."""
    floor = grid("Floor", 2.0, 1, material=_rich_material("rich"))
    floor.data.materials.append(bpy.data.materials.new("unused"))
    floor.material_slots[1].link = "OBJECT"
    floor.material_slots[1].material = diffuse_material("own", (0.3, 0.6, 0.2))
    floor.data.polygons[0].material_index = 1
    box = box_object("Box", (-0.3, -0.3, 0.0), (0.3, 0.3, 0.5), (0.5, 0.4, 0.3))
    if not NODE_TREES_ALWAYS:           # Blender 4.2: a material with nodes off (it gets a copy)
        plain = bpy.data.materials.new("plain")
        plain.diffuse_color = (0.5, 0.4, 0.3, 1.0)
        box.data.materials[0] = plain
    point_lamp((0.2, 0.1, 2.0), 200.0)
    _bake(addon, floor, box, output="BOTH")
    bpy.data.images.remove(bpy.data.images["Box Radiosity"])
    return floor, box


def _group_nodes(mat):
    return [n for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeGroup" and n.get(materials.TAG)]


def test_apply_then_remove_restores_every_tree_and_slot(addon):
    """Apply: each output of each material feeds through one group node, the floor's materials read
    its lightmap through a UV Map node naming RadiosityLightmap, the box's the colour attribute; the
    original Surface shader is on the group's Shader input. Remove: every node (type, name, location,
    every property and input value), link, active node and ID property of every material, every
    slot (link, material, object material), every datablock name exactly as before."""
    floor, box = _round_trip_scene(addon)
    before = _dump()
    assert _apply(floor, box) == {"FINISHED"}
    rich, own = bpy.data.materials["rich"], bpy.data.materials["own"]
    assert len(_group_nodes(rich)) == 2 and len(_group_nodes(own)) == 1      # (rich: Cycles and EEVEE outputs)
    for mat in (rich, own):
        uv = next(n for n in mat.node_tree.nodes if n.get(materials.TAG) and n.bl_idname == "ShaderNodeUVMap")
        assert uv.uv_map == UV_NAME
        image = uv.outputs["UV"].links[0].to_node
        assert image.image.name == "Floor Radiosity"
        for node in _group_nodes(mat):
            assert node.inputs["Light"].links[0].from_node == image
            out = node.outputs["Shader"].links[0].to_node
            assert out.bl_idname == "ShaderNodeOutputMaterial"
    cycles = next(n for n in _group_nodes(rich) if n.outputs[0].links[0].to_node.target == "CYCLES")
    assert cycles.inputs["Shader"].links[0].from_node.bl_idname == "ShaderNodeMixShader"
    assert bpy.data.materials["unused"].get(materials.TAG) is None          # (not what renders)
    box_mat = box.material_slots[0].material
    if not NODE_TREES_ALWAYS:
        assert box_mat.name == "plain (Radiosity)" and box.material_slots[0].link == "OBJECT"
        assert not bpy.data.materials["plain"].use_nodes
    colour = _group_nodes(box_mat)[0].inputs["Light"].links[0].from_node
    assert colour.bl_idname == "ShaderNodeVertexColor" and colour.layer_name == "Radiosity"
    assert _dump() != before
    assert bpy.ops.radiosity.remove_from_materials() == {"FINISHED"}
    assert _dump() == before
    assert bpy.ops.radiosity.remove_from_materials() == {"CANCELLED"}      # nothing left to remove


def test_apply_twice_replaces_and_undo_restores(addon):
    """Applying twice leaves the trees as one apply does (one group node per output, one group); one
    undo step after apply gives back the trees of before (undo driven through a window, as the other
    undo tests do: headless bpy pushes no undo step by itself)."""
    window = bpy.context.window_manager.windows[0]
    with bpy.context.temp_override(window=window, screen=window.screen):
        floor, box = _round_trip_scene(addon)
        before = _dump()
        bpy.ops.ed.undo_push(message="before apply")
        assert _apply(floor, box) == {"FINISHED"}
        once = _dump()
        assert _apply(floor) == {"FINISHED"}            # (the box, applied before, is applied again)
        assert _dump() == once
        assert [g.name for g in bpy.data.node_groups] == [materials.GROUP_NAME]
        bpy.ops.ed.undo_push(message="Apply to Materials")
        assert bpy.ops.ed.undo() == {"FINISHED"}
        assert _dump() == before
        assert bpy.ops.ed.redo() == {"FINISHED"}
        assert _dump() == once


def test_shared_material_gets_a_copy_per_lightmap(addon):
    """Two baked planes and an unbaked one share a material (linked to the mesh data): each baked
    plane gets its own copy reading its own lightmap, in a slot linked to the object; the material and
    the unbaked plane are unchanged. With the colour attribute and no other user the material is
    edited in place. Remove deletes the copies and gives back the slots."""
    grey = diffuse_material("grey", (0.5, 0.5, 0.5))
    a = grid("A", 1.0, 1, location=(-1.2, 0, 0), material=grey)
    b = grid("B", 1.0, 1, location=(1.2, 0, 0), material=grey)
    c = grid("C", 1.0, 1, location=(0, 2.0, 0), material=grey)
    point_lamp((0, 0, 1.5), 100.0)
    _bake(addon, a, b)
    before = _dump()
    assert _apply(a, b) == {"FINISHED"}
    for obj in (a, b):
        slot = obj.material_slots[0]
        assert slot.link == "OBJECT" and slot.material.name == f"grey ({obj.name} Radiosity)"
        assert slot.material[materials.COPY_TAG] == "grey"
        image = next(n for n in slot.material.node_tree.nodes if n.bl_idname == "ShaderNodeTexImage"
                     and n.get(materials.TAG))
        assert image.image.name == f"{obj.name} Radiosity"
        assert obj.data.materials[0] == grey
    assert c.material_slots[0].material == grey and materials.TAG not in grey
    assert bpy.ops.radiosity.remove_from_materials() == {"FINISHED"}
    assert _dump() == before and len(bpy.data.materials) == 1
    # colour attribute, no unbaked user: in place
    bpy.data.objects.remove(c)
    for name in ("A Radiosity", "B Radiosity"):
        bpy.data.images.remove(bpy.data.images[name])
    _bake(addon, a, b, output="COLOR_ATTRIBUTE")
    before = _dump()
    assert _apply(a, b) == {"FINISHED"}
    assert a.material_slots[0].material == grey == b.material_slots[0].material and materials.TAG in grey
    assert len(_group_nodes(grey)) == 1 and len(bpy.data.materials) == 1
    assert bpy.ops.radiosity.remove_from_materials() == {"FINISHED"}
    assert _dump() == before


def test_objects_without_material_get_one_and_lose_it_again(addon):
    """A mesh without slots and one with an empty slot get a new material (a Principled BSDF of
    Cycles' default 0.8 and the baked light) in an object-linked slot; remove takes the material
    and the added slot away."""
    bare = grid("Bare", 1.0, 1, location=(-1.2, 0, 0))
    empty = grid("Empty", 1.0, 1, location=(1.2, 0, 0))
    empty.data.materials.append(None)
    point_lamp((0, 0, 1.5), 100.0)
    _bake(addon, bare, empty, output="COLOR_ATTRIBUTE")
    before = _dump()
    assert _apply(bare, empty) == {"FINISHED"}
    for obj in (bare, empty):
        assert len(obj.material_slots) == 1 and obj.material_slots[0].link == "OBJECT"
        mat = obj.material_slots[0].material
        assert mat.name == f"{materials.GROUP_NAME} (Radiosity)" and mat[materials.COPY_TAG] == ""
        bsdf = _group_nodes(mat)[0].inputs["Shader"].links[0].from_node
        np.testing.assert_allclose(bsdf.inputs["Base Color"].default_value[:3], 0.8)
    assert bare.data.materials[:] == [None]
    assert bpy.ops.radiosity.remove_from_materials() == {"FINISHED"}
    assert _dump() == before and len(bare.material_slots) == 0 and len(bpy.data.materials) == 0


def test_bad_selections_are_refused(addon, capfd):
    """Nothing selected, or nothing baked: CANCELLED with a message saying what to do, nothing
    changed; an unbaked object among baked ones is skipped with a warning naming it."""
    plane = grid("Plane", 1.0, 1, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    other = grid("Other", 1.0, 1, location=(2, 0, 0), material=diffuse_material("red", (0.8, 0.1, 0.1)))
    point_lamp((0, 0, 1.5), 100.0)
    select_only()
    assert bpy.ops.radiosity.apply_to_materials() == {"CANCELLED"}
    with pytest.raises(materials.MaterialsError, match="Select the baked mesh objects"):
        materials.apply([], "Radiosity")
    with pytest.raises(materials.MaterialsError, match="Nothing baked.*'Radiosity'.*bake them first"):
        materials.apply([plane], "Radiosity")
    assert _apply(plane) == {"CANCELLED"} and not materials.is_applied()
    _bake(addon, plane, output="COLOR_ATTRIBUTE")
    capfd.readouterr()
    assert _apply(plane, other) == {"FINISHED"}
    err = capfd.readouterr()
    assert "Not baked, skipped: 'Other'" in err.out + err.err
    assert materials.TAG not in bpy.data.materials["red"] and materials.TAG in bpy.data.materials["grey"]
    applied = _dump()
    assert _apply(other) == {"CANCELLED"} and _dump() == applied      # (refused before changing anything)


class _Layout:
    """Stands in for UILayout (headless bpy cannot draw): records the operators, checks they exist."""

    def __init__(self):
        self.operators, self.labels = [], []

    def row(self, **kwargs):
        return self

    def operator(self, idname, **kwargs):
        module, op = idname.split(".")
        assert hasattr(getattr(bpy.ops, module), op), idname
        self.operators.append(idname)

    def label(self, text="", **kwargs):
        self.labels.append(text)


def test_panel_draws_the_buttons(addon):
    """The sub-panel of the Radiosity tab: the two buttons, and a note while materials show the light."""
    from radiosity_addon.blender.ui.material_ops import RADIOSITY_PT_materials

    layout = _Layout()
    RADIOSITY_PT_materials.draw(type("P", (), {"layout": layout})(), bpy.context)
    assert layout.operators == ["radiosity.apply_to_materials", "radiosity.remove_from_materials"]
    assert layout.labels == []
    plane = grid("Plane", 1.0, 1, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    point_lamp((0, 0, 1.5), 100.0)
    _bake(addon, plane, output="COLOR_ATTRIBUTE")
    assert _apply(plane) == {"FINISHED"}
    layout = _Layout()
    RADIOSITY_PT_materials.draw(type("P", (), {"layout": layout})(), bpy.context)
    assert len(layout.labels) == 1


def test_baking_again_after_apply_reads_the_materials_behind_the_group(addon):
    """A bake of objects whose materials hold the baked light (a textured floor and a grey box)
    reads their own shaders behind the group, not its emission: the same corner values and
    lightmap texels as before apply, and no warning about a shader it does not understand."""
    floor = floor_with_own_uv(2.0, 0.5)
    box_object("Box", (-0.3, -0.3, 0.0), (0.3, 0.3, 0.5), (0.5, 0.4, 0.3))
    point_lamp((0.2, 0.1, 2.0), 200.0)
    _bake(addon, floor, output="BOTH")
    values, texels = attribute(floor, "Radiosity"), image_pixels("Floor Radiosity")
    assert _apply(floor) == {"FINISHED"}
    _bake(addon, floor, output="BOTH")
    assert "not understood" not in addon.last_summary + addon.last_error
    np.testing.assert_array_equal(attribute(floor, "Radiosity"), values)
    np.testing.assert_array_equal(image_pixels("Floor Radiosity"), texels)


# --------------------------------------------------------------------------------------- glTF
@pytest.fixture
def gltf(addon):
    """Blender's glTF exporter enabled, and the add-on in the enabled add-ons, where the exporter
    looks for its callbacks (an installed extension is there by itself)."""
    import addon_utils
    if not addon_utils.check("io_scene_gltf2")[1]:
        addon_utils.enable("io_scene_gltf2", default_set=True)
    entry = bpy.context.preferences.addons.new()
    entry.module = "radiosity_addon"
    yield addon
    bpy.context.preferences.addons.remove(entry)


def _read_gltf(path):
    """(JSON, binary buffer) of a .glb, or of a .gltf with its .bin."""
    if path.endswith(".glb"):
        data = open(path, "rb").read()
        n = struct.unpack_from("<I", data, 12)[0]
        assert data[16:20] == b"JSON"
        m = struct.unpack_from("<I", data, 20 + n)[0]
        return json.loads(data[20:20 + n]), data[28 + n:28 + n + m]
    js = json.load(open(path))
    return js, open(os.path.join(os.path.dirname(path), js["buffers"][0]["uri"]), "rb").read()


def _accessor(js, binary, index):
    a = js["accessors"][index]
    view = js["bufferViews"][a["bufferView"]]
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[a["type"]]
    dtype = {5126: np.float32, 5123: np.uint16, 5121: np.uint8}[a["componentType"]]
    assert view.get("byteStride", width * np.dtype(dtype).itemsize) == width * np.dtype(dtype).itemsize
    return np.frombuffer(binary, dtype, a["count"] * width,
                         view.get("byteOffset", 0) + a.get("byteOffset", 0)).reshape(-1, width)


def _image_bytes(js, binary, path, index):
    image = js["images"][index]
    if "uri" in image:
        return open(os.path.join(os.path.dirname(path), unquote(image["uri"])), "rb").read()
    view = js["bufferViews"][image["bufferView"]]
    return binary[view.get("byteOffset", 0):view.get("byteOffset", 0) + view["byteLength"]]


def _png_values(data, tmp_path):
    """(H,W,3) stored values of a PNG (its bytes / 255, not decoded), row 0 at v = 0."""
    path = str(tmp_path / "read.png")
    open(path, "wb").write(data)
    image = bpy.data.images.load(path)
    assert not image.is_float
    px = np.empty(image.size[0] * image.size[1] * 4, dtype=np.float32)
    image.pixels.foreach_get(px)
    out = px.reshape(image.size[1], image.size[0], 4)[..., :3].astype(np.float64)
    bpy.data.images.remove(image)
    return out


def _uv_points(uv):
    return {(round(float(u), 4), round(float(v), 4)) for u, v in uv}


@pytest.mark.parametrize("contents, fmt", [("RADIANCE", "GLB"), ("LIGHT", "GLTF_SEPARATE")])
def test_gltf_export_carries_the_lightmap(gltf, tmp_path, contents, fmt):
    """A plane with UV maps UVMap and Extra gets RadiosityLightmap (the third) from the bake. The
    export: the material unlit (KHR_materials_unlit) with the lightmap as baseColorTexture on
    texCoord 2, whose TEXCOORD_2 holds the RadiosityLightmap UVs (v flipped) and not the others; the
    image the lightmap's texels clipped to 1 and sRGB-encoded (within an 8-bit step). LIGHT (a
    light-only bake): baseColorFactor the material's albedo 0.5, the product glTF shows. Afterwards
    the node reads the float image again and no sRGB copy is left."""
    plane = grid("Plane", 2.0, 2, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    extra = plane.data.uv_layers.new(name="Extra")
    extra.data.foreach_set("uv", np.random.default_rng(3).random(2 * len(plane.data.loops)))
    point_lamp((0.3, -0.2, 1.0), 150.0)
    _bake(gltf, plane, contents=contents)
    image = bpy.data.images["Plane Radiosity"]
    assert image[materials.CONTENTS_KEY] == contents
    assert list(plane.data.uv_layers.keys()) == ["UVMap", "Extra", UV_NAME]
    assert _apply(plane) == {"FINISHED"}
    path = str(tmp_path / ("out.glb" if fmt == "GLB" else "out.gltf"))
    assert bpy.ops.export_scene.gltf(filepath=path, export_format=fmt) == {"FINISHED"}
    js, binary = _read_gltf(path)
    (mat,) = js["materials"]
    assert "KHR_materials_unlit" in mat["extensions"] and "KHR_materials_unlit" in js["extensionsUsed"]
    pbr = mat["pbrMetallicRoughness"]
    assert pbr["baseColorTexture"]["texCoord"] == 2
    if contents == "LIGHT":
        np.testing.assert_allclose(pbr["baseColorFactor"], [0.5, 0.5, 0.5, 1.0], atol=1e-6)
    else:
        assert "baseColorFactor" not in pbr
    (prim,) = js["meshes"][0]["primitives"]
    uv = {n: _uv_points(uv_coordinates(plane, n)) for n in ("UVMap", "Extra", UV_NAME)}
    exported = _accessor(js, binary, prim["attributes"]["TEXCOORD_2"]).astype(np.float64)
    exported[:, 1] = 1.0 - exported[:, 1]
    assert _uv_points(exported) == uv[UV_NAME] != uv["UVMap"]
    texture = js["textures"][pbr["baseColorTexture"]["index"]]
    assert js["images"][texture["source"]]["name"] == "Plane Radiosity (sRGB)"
    stored = _png_values(_image_bytes(js, binary, path, texture["source"]), tmp_path)
    texels = image_pixels("Plane Radiosity")[..., :3]
    assert texels.max() > 1.0                    # (some are clipped)
    np.testing.assert_allclose(stored, srgb_encode(texels), atol=0.6 / 255)
    node = next(n for n in plane.material_slots[0].material.node_tree.nodes if n.bl_idname == "ShaderNodeTexImage"
                and n.get(materials.TAG))
    assert node.image == image and not any(COPY_KEY in i for i in bpy.data.images)


def test_gltf_export_shows_every_baked_object_with_its_own_lightmap(gltf, tmp_path):
    """Three objects of one scene: two planes sharing a material, each baked into its own lightmap,
    and a box baked into the colour attribute. The export holds one unlit material per lightmap, each
    with its object's lightmap (sRGB copy) on the object's RadiosityLightmap texture coordinate set,
    and the box's COLOR_0."""
    grey = diffuse_material("grey", (0.5, 0.5, 0.5))
    a = grid("A", 1.0, 1, location=(-0.7, 0, 0), material=grey)
    b = grid("B", 1.0, 1, location=(0.7, 0, 0), material=grey)
    box = box_object("Box", (-0.2, -0.2, 0.0), (0.2, 0.2, 0.4), (0.6, 0.6, 0.6))
    point_lamp((0.3, -0.2, 1.5), 150.0)
    _bake(gltf, a, b)
    _bake(gltf, box, output="COLOR_ATTRIBUTE")
    assert _apply(a, b, box) == {"FINISHED"}
    path = str(tmp_path / "scene.glb")
    assert bpy.ops.export_scene.gltf(filepath=path, export_format="GLB") == {"FINISHED"}
    js, binary = _read_gltf(path)
    meshes = {node["name"]: js["meshes"][node["mesh"]] for node in js["nodes"] if "mesh" in node}
    assert set(meshes) == {"A", "B", "Box"}
    for name in ("A", "B"):
        (prim,) = meshes[name]["primitives"]
        mat = js["materials"][prim["material"]]
        assert "KHR_materials_unlit" in mat["extensions"]
        tex = mat["pbrMetallicRoughness"]["baseColorTexture"]
        assert js["images"][js["textures"][tex["index"]]["source"]]["name"] == f"{name} Radiosity (sRGB)"
        layers = list(bpy.data.objects[name].data.uv_layers.keys())
        assert f"TEXCOORD_{tex['texCoord']}" in prim["attributes"] and tex["texCoord"] == layers.index(UV_NAME)
    (prim,) = meshes["Box"]["primitives"]
    assert "COLOR_0" in prim["attributes"]
    assert "KHR_materials_unlit" in js["materials"][prim["material"]]["extensions"]


def test_gltf_export_carries_the_colour_attribute(gltf, tmp_path):
    """Colour attribute output: the material is unlit without texture and the primitive's COLOR_0
    holds the attribute's values (float, as baked) at every corner's position."""
    plane = grid("Plane", 2.0, 1, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    point_lamp((0.3, -0.2, 1.0), 150.0)
    _bake(gltf, plane, output="COLOR_ATTRIBUTE")
    assert _apply(plane) == {"FINISHED"}
    path = str(tmp_path / "out.glb")
    assert bpy.ops.export_scene.gltf(filepath=path, export_format="GLB") == {"FINISHED"}
    js, binary = _read_gltf(path)
    (mat,) = js["materials"]
    assert "KHR_materials_unlit" in mat["extensions"]
    assert not {"baseColorTexture", "baseColorFactor"} & set(mat["pbrMetallicRoughness"])
    (prim,) = js["meshes"][0]["primitives"]
    assert js["accessors"][prim["attributes"]["COLOR_0"]]["componentType"] == 5126
    colour = _accessor(js, binary, prim["attributes"]["COLOR_0"])[:, :3].astype(np.float64)
    position = _accessor(js, binary, prim["attributes"]["POSITION"]).astype(np.float64)
    values = attribute(plane)[:, :3]
    me = plane.data
    loops = np.empty(len(me.loops), dtype=np.int64)
    me.loops.foreach_get("vertex_index", loops)
    co = np.array([v.co for v in me.vertices])[loops]
    # glTF is Y up: (x, y, z) -> (x, z, -y)
    co = np.stack([co[:, 0], co[:, 2], -co[:, 1]], 1)
    for p, c in zip(position, colour):             # every vertex exported holds its corners' value
        at = np.linalg.norm(co - p, axis=1) < 1e-5
        assert at.any()
        np.testing.assert_allclose(values[at], np.broadcast_to(c, values[at].shape), rtol=1e-6)
    for p in co:                                    # every corner is exported
        assert (np.linalg.norm(position - p, axis=1) < 1e-5).any()
    assert values.max() > 1.0 and len({tuple(v) for v in values}) > 3       # (not clipped, not uniform)


# --------------------------------------------------------------------------------------- renders
def _render(engine, size=64):
    """An orthographic render from above of the 2 x 2 m square at the origin, `size` pixels a side,
    as linear float (H,W,3), row 0 at y = -1 (the lightmap's v = 0)."""
    scene = bpy.context.scene
    if scene.camera is None:
        bpy.ops.object.camera_add(location=(0, 0, 3))
        scene.camera = bpy.context.object
        scene.camera.data.type, scene.camera.data.ortho_scale = "ORTHO", 2.0
    r = scene.render
    r.resolution_x = r.resolution_y = size
    r.resolution_percentage = 100
    try:
        r.engine = engine
    except TypeError:                         # (Blender 4.2 calls EEVEE so)
        r.engine = "BLENDER_EEVEE_NEXT"
    if engine == "CYCLES":
        c = scene.cycles
        c.device, c.samples, c.use_denoising, c.use_adaptive_sampling = "CPU", 2, False, False
        c.filter_width = 0.01                 # (each pixel's samples at its centre)
    else:
        r.filter_size = 0.0
        scene.eevee.taa_render_samples = 1
    scene.view_settings.view_transform = "Standard"
    r.image_settings.file_format = "OPEN_EXR"
    r.image_settings.color_depth = "32"
    r.filepath = os.path.join(bpy.app.tempdir, f"radiosity_render_{engine}.exr")
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(r.filepath)
    px = np.empty(size * size * 4, dtype=np.float32)
    image.pixels.foreach_get(px)
    bpy.data.images.remove(image)
    return px.reshape(size, size, 4)[..., :3].astype(np.float64)


def _bilinear(texels, size):
    """What a Linear, Extend Image Texture reads at the pixel centres of _render (texels (W,W,3))."""
    n = texels.shape[0]
    c = (np.arange(size) + 0.5) / size * n - 0.5
    i0 = np.clip(np.floor(c).astype(int), 0, n - 1)
    i1 = np.clip(i0 + 1, 0, n - 1)
    f = np.where((c < 0) | (c > n - 1), 0.0, c - np.floor(c))
    rows = texels[i0] * (1 - f)[:, None, None] + texels[i1] * f[:, None, None]
    return rows[:, i0] * (1 - f)[None, :, None] + rows[:, i1] * f[None, :, None]


def _textured_albedo(floor):
    """The floor's material becomes a Principled BSDF, Metallic 0.5, Base Color a 2 x 2 float
    checker (Closest) on UVMap; returns the (64,64,3) diffuse albedo the render pixels see (times
    the share of its specular coat leaves the diffuse lobe)."""
    checker = np.array([[[0.9, 0.2, 0.1], [0.1, 0.7, 0.3]], [[0.2, 0.3, 0.8], [0.6, 0.6, 0.6]]])
    image = bpy.data.images.new("Checker", 2, 2, float_buffer=True)
    image.colorspace_settings.name = "Linear Rec.709" if "Linear Rec.709" in [
        i.identifier for i in image.colorspace_settings.bl_rna.properties["name"].enum_items] else "Linear"
    rgba = np.ones((2, 2, 4), np.float32)
    rgba[..., :3] = checker
    image.pixels.foreach_set(rgba.ravel())
    tree = floor.material_slots[0].material.node_tree
    tree.nodes.clear()
    out, bsdf = tree.nodes.new("ShaderNodeOutputMaterial"), tree.nodes.new("ShaderNodeBsdfPrincipled")
    tex = tree.nodes.new("ShaderNodeTexImage")
    tex.image, tex.interpolation = image, "Closest"
    bsdf.inputs["Metallic"].default_value = 0.5
    tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    tree.links.new(bsdf.outputs[0], out.inputs["Surface"])
    inp = bsdf.inputs
    share = principled_diffuse(inp["Roughness"].default_value, inp["IOR"].default_value,
                               inp["Specular IOR Level"].default_value)
    return 0.5 * share * np.repeat(np.repeat(checker, 32, axis=0), 32, axis=1)


@pytest.mark.parametrize("engine, contents", [("CYCLES", "RADIANCE"), ("CYCLES", "LIGHT"),
                                              ("BLENDER_EEVEE", "RADIANCE")])
def test_renders_show_the_baked_light(addon, engine, contents):
    """A one-quad floor under a point lamp is baked into a 16 x 16 lightmap, then the lamp is
    switched off: a render of the original material is black (checked after remove). After apply, a
    64 x 64 render from above reads the lightmap (bilinear at each pixel centre): RADIANCE as it
    is; LIGHT (a light-only bake) times the material's diffuse albedo, here a Principled BSDF of
    Metallic 0.5 whose Base Color is a checker texture. Within 1% (Cycles) and 2% (EEVEE, which
    filters textures a little)."""
    floor = floor_with_own_uv(rho=0.5)
    lamp = point_lamp((0.3, -0.2, 1.0), 150.0)
    _bake(addon, floor, contents=contents)
    lamp.data.energy = 0.0
    texels = image_pixels("Floor Radiosity")[..., :3]
    albedo = np.ones((64, 64, 3))
    if contents == "LIGHT":
        albedo = _textured_albedo(floor)
    assert _apply(floor) == {"FINISHED"}
    try:
        shown = _render(engine)
    except RuntimeError as exc:                # (EEVEE needs a GPU context)
        pytest.skip(f"{engine} cannot render here: {exc}")
    expected = albedo * _bilinear(texels, 64)
    assert expected.min() > 0.01
    np.testing.assert_allclose(shown, expected, rtol=0.01 if engine == "CYCLES" else 0.02)
    assert bpy.ops.radiosity.remove_from_materials() == {"FINISHED"}
    assert _render(engine).max() < 1e-4 * expected.mean()
