"""Lamps with a size let light through, in Cycles with Blender's default transparent bounces and in
the add-on: a closed 2 m room (reflectance 0.7, normals inward) lit by a point lamp of radius 0.2 m
0.3 m under the ceiling, or by a 1.4 m area light 0.1 m under it (where it matters most: much of
the light between the ceiling and the room passes through the lamp), against Cycles' Diffuse bake
with transparent bounces 128. (With 0 a ray through a lamp ends there and the room reads 12-15%
darker.)"""
import bpy
import pytest

from tests.support.blender import attribute, cycles_diffuse_bake, diffuse_material, select_only


@pytest.mark.parametrize("kind", ["POINT", "AREA"])
def test_a_closed_room_lit_by_a_lamp_with_a_size_against_cycles(addon, kind):
    bpy.ops.mesh.primitive_cube_add(size=2.0, location=(0, 0, 1.0))
    room = bpy.context.object
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.subdivide(number_cuts=5)
    bpy.ops.mesh.flip_normals()
    bpy.ops.object.mode_set(mode="OBJECT")
    room.data.materials.append(diffuse_material("wall", (0.7, 0.7, 0.7)))
    bpy.ops.object.light_add(type=kind, location=(0, 0, 1.7 if kind == "POINT" else 1.9))
    lamp = bpy.context.object.data
    lamp.energy = 100.0
    if kind == "POINT":
        lamp.shadow_soft_size = 0.2
    else:
        lamp.size = 1.4
    addon.show_in_viewport = False
    select_only(room)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    ours = attribute(room, "Radiosity_front")[:, :3]
    ref = cycles_diffuse_bake(room, samples=64)
    assert bpy.context.scene.cycles.transparent_max_bounces >= 8
    assert abs(ours.mean() / ref.mean() - 1) < 0.015, ours.mean() / ref.mean()
