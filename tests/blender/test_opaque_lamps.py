"""Lamps with a size absorb the light that reaches them, as Cycles' do (rays.element_rays): a closed
2 m room (reflectance 0.7, normals inward) lit by a point lamp of radius 0.2 m 0.3 m under the
ceiling, or by a 0.8 m area light there (whose back lets light through), against Cycles' Diffuse
bake: the room's mean within 1.5% (a lamp that let light through read 8% and 5% too bright)."""
import bpy
import numpy as np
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
    bpy.ops.object.light_add(type=kind, location=(0, 0, 1.7 if kind == "POINT" else 1.8))
    lamp = bpy.context.object.data
    lamp.energy = 100.0
    if kind == "POINT":
        lamp.shadow_soft_size = 0.2
    else:
        lamp.size = 0.8
    addon.show_in_viewport = False
    select_only(room)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    ours = attribute(room, "Radiosity_front")[:, :3]
    ref = cycles_diffuse_bake(room, samples=64)
    assert abs(ours.mean() / ref.mean() - 1) < 0.015, ours.mean() / ref.mean()
