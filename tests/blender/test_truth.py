"""The operator's attribute against closed forms (docs/references.md): B/pi = rho * E / pi."""
import math

import bpy
import numpy as np
import pytest

from radiosity_addon.blender.extract.materials import principled_diffuse
from radiosity_addon.blender.compat import ensure_node_tree
from tests.support.blender import (attribute, corner_positions, diffuse_material, emission_material, face_mean, grid,
                                   new_material, select_only)


def _sun(strength, rotation):
    bpy.ops.object.light_add(type="SUN", rotation=rotation)
    sun = bpy.context.object
    sun.data.energy = strength
    return sun


@pytest.mark.parametrize("two_sided", [False, True])
def test_sun_on_plane(addon, two_sided):
    rho, S, tilt = 0.5, 3.0, math.radians(30)
    plane = grid("Plane", 2.0, 3, material=diffuse_material("grey", (rho, rho, rho)))
    _sun(S, (tilt, 0, 0))
    addon.two_sided = two_sided
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    L = attribute(plane)
    expected = rho * S * math.cos(tilt) / math.pi
    np.testing.assert_allclose(L[:, :3], expected, rtol=1e-6)
    np.testing.assert_allclose(L[:, 3], 1.0)
    assert plane.data.color_attributes.active_color_name == "Radiosity"
    if two_sided:
        np.testing.assert_allclose(attribute(plane, "Radiosity_back")[:, :3], 0.0, atol=1e-9)


def test_sun_from_below_lights_the_back_side(addon):
    """Two-sided: a plane lit from behind. Its back holds the light (_back); alone in the scene
    neither side sees anything, so the attribute shows the front (the normal's side), unless the
    object asks for its back."""
    rho, S = 0.6, 2.0
    plane = grid("Plane", 1.0, 1, material=diffuse_material("grey", (rho, rho, rho)))
    _sun(S, (math.pi, 0, 0))                  # light travels +Z, the plane's normal is +Z
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    np.testing.assert_allclose(attribute(plane, "Radiosity_back")[:, :3], rho * S / math.pi, rtol=1e-6)
    np.testing.assert_allclose(attribute(plane, "Radiosity_front")[:, :3], 0.0, atol=1e-9)
    np.testing.assert_allclose(attribute(plane)[:, :3], 0.0, atol=1e-9)
    plane.radiosity_side = "BACK"
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    np.testing.assert_allclose(attribute(plane)[:, :3], rho * S / math.pi, rtol=1e-6)


def test_point_light_over_plane(addon):
    """Irradiance of a point light of power P at height h: P h / (4 pi r^3); checked at interior
    vertices (boundary corners average only the patches inside the plane)."""
    rho, P, h = 0.7, 200.0, 1.0
    plane = grid("Plane", 2.0, 19, material=diffuse_material("grey", (rho, 0.5 * rho, rho)))
    bpy.ops.object.light_add(type="POINT", location=(0.3, -0.2, h))
    lamp = bpy.context.object
    lamp.data.energy = P
    lamp.data.shadow_soft_size = 0.0
    addon.patch_size = 0.2                    # one patch per grid face (0.1 m)
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    x = corner_positions(plane)
    interior = (np.abs(x[:, :2]) < 0.95).all(axis=1)
    r = np.linalg.norm(x - np.array(lamp.location), axis=1)
    E = P * h / (4 * math.pi * r ** 3)
    L = attribute(plane)
    np.testing.assert_allclose(L[interior, 0], rho * E[interior] / math.pi, rtol=0.01)
    np.testing.assert_allclose(L[interior, 1], 0.5 * rho * E[interior] / math.pi, rtol=0.01)


def test_emissive_square_facing_receiver(addon):
    """Unit squares 1 m apart (F = 0.199825): the receiver's mean B/pi = rho F S for an Emission
    strength S; the emitter (black) reads S (radiance S everywhere, both sides)."""
    rho, S = 0.5, 4.0
    emitter = grid("Emitter", 1.0, 0, location=(0, 0, 1), rotation=(math.pi, 0, 0),
                   material=emission_material("light", (1, 1, 1), S))
    receiver = grid("Receiver", 1.0, 15, material=diffuse_material("grey", (rho, rho, rho)))
    addon.patch_size = 1 / 16
    select_only(receiver, emitter)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    got = face_mean(receiver, attribute(receiver))[:3]
    np.testing.assert_allclose(got, rho * 0.199825 * S, rtol=0.02)
    np.testing.assert_allclose(attribute(emitter)[:, :3], S, rtol=1e-6)


def test_emitter_back_side_emits_when_two_sided(addon):
    """Cycles emits from both sides: an emitter facing away from the receiver still lights it.
    Principled emission (black base): radiance S * colour."""
    rho, S = 0.5, 4.0
    mat = new_material("principled light")
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0, 0, 0, 1)
    bsdf.inputs["Emission Color"].default_value = (1.0, 0.5, 0.25, 1)
    bsdf.inputs["Emission Strength"].default_value = S
    emitter = grid("Emitter", 1.0, 0, location=(0, 0, 1), material=mat)          # faces +Z, away
    receiver = grid("Receiver", 1.0, 15, material=diffuse_material("grey", (rho, rho, rho)))
    addon.patch_size = 1 / 16
    select_only(receiver)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    got = face_mean(receiver, attribute(receiver))[:3]
    np.testing.assert_allclose(got, rho * 0.199825 * S * np.array([1.0, 0.5, 0.25]), rtol=0.02)
    addon.two_sided = False
    assert bpy.ops.radiosity.bake() == {"FINISHED"}          # one-sided: only the front (+Z) emits
    assert attribute(receiver)[:, :3].max() < 1e-9


def test_values_jump_at_creases_and_material_borders(addon):
    """Sun from straight above on the default cube: the top reads rho S / pi up to its edges (not
    averaged with the unlit sides); two materials on one flat grid keep their own values at the border."""
    rho, S = 0.6, 2.0
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(0, 0, 0.5))
    cube = bpy.context.object
    cube.data.materials.append(diffuse_material("grey", (rho, rho, rho)))
    flat = grid("Flat", 1.0, 1, location=(3, 0, 0))
    flat.data.materials.append(diffuse_material("dark", (0.2, 0.2, 0.2)))
    flat.data.materials.append(diffuse_material("light", (0.8, 0.8, 0.8)))
    for poly in flat.data.polygons:
        poly.material_index = int(poly.center[0] > 0)
    _sun(S, (0, 0, 0)).data.angle = 0.0        # a point-like sun: the sides get no sliver of its disc
    addon.two_sided = False
    flat.hide_set(True)                       # bake each alone: no light between them
    select_only(cube)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    L = attribute(cube)[:, 0]
    for poly in cube.data.polygons:
        corners = L[poly.loop_start:poly.loop_start + poly.loop_total]
        expected = rho * S / math.pi if poly.normal.z > 0.9 else 0.0
        np.testing.assert_allclose(corners, expected, atol=1e-6)
    flat.hide_set(False)
    cube.hide_set(True)
    select_only(flat)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    Lf = attribute(flat)[:, 0]
    for poly in flat.data.polygons:
        corners = Lf[poly.loop_start:poly.loop_start + poly.loop_total]
        np.testing.assert_allclose(corners, (0.8 if poly.material_index else 0.2) * S / math.pi, rtol=1e-6)


@pytest.mark.parametrize("two_sided", [False, True])
def test_mirrored_object_keeps_its_normal_side(addon, two_sided):
    """Scale (-1, 1, 1) reverses the winding in world space, but Blender's normal stays +Z: the
    front (normal) side is the one the sun from above lights."""
    rho, S = 0.5, 2.0
    plane = grid("Plane", 1.0, 1, material=diffuse_material("grey", (rho, rho, rho)))
    plane.scale = (-1, 1, 1)
    _sun(S, (0, 0, 0))
    addon.two_sided = two_sided
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    name = "Radiosity_front" if two_sided else "Radiosity"
    np.testing.assert_allclose(attribute(plane, name)[:, :3], rho * S / math.pi, rtol=1e-6)


def test_two_sided_choice_is_per_island(addon):
    """A sunlit floor partly shadowed by a blocker, with a dim sky below: under the blocker the back
    (seeing the sky) is brighter than the front, yet the floor as a whole keeps its lit front side."""
    plane = grid("Plane", 2.0, 9, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    grid("Blocker", 1.2, 0, location=(0, 0, 0.2), material=diffuse_material("black", (0, 0, 0)))
    _sun(2.0, (0, 0, 0))
    world = bpy.data.worlds.new("World")
    ensure_node_tree(world)                # Blender 4.2: node trees are opt-in
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.1, 0.1, 0.1, 1)
    bpy.context.scene.world = world
    addon.patch_size = 0.25
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    front, back = attribute(plane, "Radiosity_front"), attribute(plane, "Radiosity_back")
    centre = (np.abs(corner_positions(plane)[:, :2]) < 0.15).all(axis=1)
    assert (back[centre, 0] > front[centre, 0]).all()          # locally the back is brighter
    np.testing.assert_array_equal(attribute(plane), front)      # but the island keeps its front


def test_image_texture_is_read_at_each_corner(addon):
    """A 2 x 2 texel float image on Base Color over a 2 x 2 grid (UVs span the image; Closest,
    Extend): each quad's reflectance is its own texel, not the image mean, and the corners at the
    grid's outer corners read their texel: rho_texel * S / pi exactly. (With Repeat, a corner at
    u = 1 reads the wrapped column 0, as Cycles does.)"""
    texels = np.array([[[0.8, 0.1, 0.1], [0.1, 0.8, 0.1]],          # row v = 0: u = 0, u = 1
                       [[0.1, 0.1, 0.8], [0.6, 0.6, 0.6]]])         # row v = 1
    image = bpy.data.images.new("texels", 2, 2, float_buffer=True)
    image.pixels.foreach_set(np.concatenate([texels, np.ones((2, 2, 1))], axis=2).ravel().astype(np.float32))
    mat = new_material("textured")
    tree = mat.node_tree
    bsdf = next(n for n in tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Metallic"].default_value = 0.0
    # the diffuse lobe's share under the Principled BSDF's specular coat (defaults: 0.963)
    share = principled_diffuse(bsdf.inputs["Roughness"].default_value, bsdf.inputs["IOR"].default_value,
                               bsdf.inputs["Specular IOR Level"].default_value)
    tex = tree.nodes.new("ShaderNodeTexImage")
    tex.image = image
    tex.interpolation, tex.extension = "Closest", "EXTEND"
    tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    plane = grid("Plane", 2.0, 1, material=mat)
    S = 2.0
    _sun(S, (0, 0, 0))
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    L, pos = attribute(plane)[:, :3], corner_positions(plane)
    for (x, y), (row, col) in {(-1, -1): (0, 0), (1, -1): (0, 1), (-1, 1): (1, 0), (1, 1): (1, 1)}.items():
        at = np.flatnonzero((np.abs(pos[:, 0] - x) < 1e-6) & (np.abs(pos[:, 1] - y) < 1e-6))
        assert at.size == 1
        np.testing.assert_allclose(L[at[0]], texels[row, col] * share * S / math.pi, rtol=1e-6)
