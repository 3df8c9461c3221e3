"""What a bake shows and what it leaves alone. By default a bake changes only solid viewports: renders
and Cycles bakes of the same objects give what they gave before. Render with Baked Light is an
explicit view-layer override; Clear Preview undoes both exactly, also after save and reload, with or
without the add-on in between."""
import bpy
import numpy as np
import pytest

import radiosity_addon
from radiosity_addon.blender.output.preview import PREVIEW_MATERIAL, SHADING
from tests.support.blender import attribute, cycles_bake, diffuse_material, grid, new_material, select_only

COL = (0.2, 0.4, 0.6)            # the plane's own colour attribute, which its material renders
USER_SHADING = ("MATERIAL", "OBJECT", "MATCAP")    # a viewport state the user chose (not Blender's default)


def _scene():
    """A plane whose Diffuse BSDF takes its colour from the render colour attribute 'Col' (a Color
    Attribute node without a name), a grey plane beside it, a sun; the viewports in USER_SHADING."""
    plane = grid("Plane", 1.0, 2)
    col = plane.data.color_attributes.new("Col", "FLOAT_COLOR", "CORNER")
    col.data.foreach_set("color", np.tile((*COL, 1.0), len(col.data)).astype(np.float32))
    mat = new_material("painted")
    tree = mat.node_tree
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    bsdf = tree.nodes.new("ShaderNodeBsdfDiffuse")
    attr = tree.nodes.new("ShaderNodeVertexColor")            # layer_name "": the render colour
    tree.links.new(attr.outputs["Color"], bsdf.inputs["Color"])
    tree.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    plane.data.materials.append(mat)
    grid("Side", 1.0, 1, location=(1.2, 0, 0), material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    bpy.ops.object.light_add(type="SUN", rotation=(0.3, 0, 0))
    bpy.context.object.data.energy = 2.0
    for shading in _shadings():
        shading.type, shading.color_type, shading.light = USER_SHADING
    select_only(plane, bpy.data.objects["Side"])
    return plane


def _shadings():
    return [space.shading for area in bpy.context.screen.areas for space in area.spaces if space.type == "VIEW_3D"]


def _tree(mat):
    """Nodes (name, type, input values) and links of a material's node tree."""
    tree = mat.node_tree
    if tree is None:
        return None
    def value(socket):
        v = getattr(socket, "default_value", None)
        return tuple(v) if hasattr(v, "__len__") and not isinstance(v, str) else v
    nodes = sorted((n.name, n.bl_idname, tuple(value(i) for i in n.inputs)) for n in tree.nodes)
    links = sorted((k.from_node.name, k.from_socket.identifier, k.to_node.name, k.to_socket.identifier)
                   for k in tree.links)
    return nodes, links


def _state():
    """Everything a preview may touch and Clear Preview must give back."""
    vl, screen = bpy.context.view_layer, bpy.context.screen
    return {
        "override": vl.material_override.name if vl.material_override else None,
        "materials": {m.name: (_tree(m), sorted(m.keys())) for m in bpy.data.materials},
        "slots": {o.name: [s.material.name if s.material else None for s in o.material_slots]
                  for o in bpy.data.objects},
        "shading": [(s.type, s.color_type, s.light) for s in _shadings()],
        "view layer props": sorted(vl.keys()),
        "screen props": sorted(screen.keys()),
        "render colour": {m.name: m.color_attributes[m.color_attributes.render_color_index].name
                          for m in bpy.data.meshes if len(m.color_attributes)},
    }


def _assert_restored(state):
    """The state is `state` again. A mesh without colour attributes before the bake has the baked one
    as its render colour now (Blender makes a mesh's first colour attribute the render colour)."""
    now = _state()
    now["render colour"] = {k: v for k, v in now["render colour"].items() if k in state["render colour"]}
    assert now == state


def test_default_bake_changes_no_render(addon):
    """No override, no material or render-colour change: a Cycles DIFFUSE bake of the same object reads
    the same before and after; only the viewports show the attribute, until Clear Preview."""
    plane = _scene()
    before = cycles_bake(plane, samples=4, type="DIFFUSE")
    # the bake reads the plane's colour attribute through its material: colour ratios of COL
    np.testing.assert_allclose(before[:, :3] / before[:, :1], np.broadcast_to(np.array(COL) / COL[0],
                               before[:, :3].shape), rtol=1e-4)
    state = _state()
    select_only(plane, bpy.data.objects["Side"])
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    assert bpy.context.view_layer.material_override is None
    assert all((s.type, s.color_type, s.light) == SHADING for s in _shadings())
    assert plane.data.color_attributes.active_color_name == "Radiosity"       # what the viewports show
    after = cycles_bake(plane, samples=4, type="DIFFUSE")
    np.testing.assert_array_equal(after, before)
    assert bpy.ops.radiosity.clear_preview() == {"FINISHED"}
    _assert_restored(state)


def test_show_in_viewport_off_touches_nothing(addon):
    plane = _scene()
    addon.preview_material = False           # the former name still works
    assert addon.show_in_viewport is False
    state = _state()
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    assert "Radiosity" in plane.data.color_attributes
    _assert_restored(state)


@pytest.mark.parametrize("user_override", [False, True])
def test_render_with_baked_light_is_undone_exactly(addon, user_override):
    """The opt-in override renders the baked radiance (a Cycles COMBINED bake of an emission of the
    attribute gives the attribute back); Clear Preview restores the override the user had, the
    viewports and every material."""
    plane = _scene()
    if user_override:
        bpy.context.view_layer.material_override = diffuse_material("Clay", (0.7, 0.7, 0.7))
    state = _state()
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    assert _state()["override"] == state["override"]
    assert bpy.ops.radiosity.render_preview() == {"FINISHED"}
    assert bpy.context.view_layer.material_override.name == PREVIEW_MATERIAL
    assert bpy.ops.radiosity.render_preview() == {"FINISHED"}    # twice: still undone to the user's
    baked = cycles_bake(plane, samples=1)
    np.testing.assert_allclose(baked[:, :3], attribute(plane, "Radiosity_front")[:, :3], rtol=1e-4, atol=1e-6)
    assert bpy.ops.radiosity.clear_preview() == {"FINISHED"}
    _assert_restored(state)
    assert PREVIEW_MATERIAL not in bpy.data.materials


def test_render_with_baked_light_needs_a_bake(addon):
    _scene()
    state = _state()
    assert bpy.ops.radiosity.render_preview() == {"CANCELLED"}
    _assert_restored(state)


@pytest.mark.usefixtures("addon")       # not an argument: its scene is gone after the reload
@pytest.mark.parametrize("addon_on_reload", [True, False])
def test_render_with_baked_light_survives_save_and_reload(tmp_path, addon_on_reload):
    """Saved with the override on, the file reopens rendering the baked light (also without the add-on:
    the override is Blender's own setting, and the file opens cleanly); Clear Preview then restores the
    state from before the bake, viewports included, and a file saved after that has no trace left."""
    plane = _scene()
    state = _state()
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    values = attribute(plane, "Radiosity_front")
    assert bpy.ops.radiosity.render_preview() == {"FINISHED"}
    path = str(tmp_path / "preview.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    if not addon_on_reload:
        radiosity_addon.unregister()
    bpy.ops.wm.open_mainfile(filepath=path)
    assert hasattr(bpy.types.Scene, "radiosity") == addon_on_reload
    assert bpy.context.view_layer.material_override.name == PREVIEW_MATERIAL
    plane = bpy.data.objects["Plane"]
    baked = cycles_bake(plane, samples=1)
    np.testing.assert_allclose(baked[:, :3], values[:, :3], rtol=1e-4, atol=1e-6)
    if not addon_on_reload:
        radiosity_addon.register()
    assert bpy.ops.radiosity.clear_preview() == {"FINISHED"}
    _assert_restored(state)
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    _assert_restored(state)
    assert PREVIEW_MATERIAL not in bpy.data.materials
