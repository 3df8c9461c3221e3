"""Radiosity against a Cycles bake of the same scene (COMBINED bake = exitant radiance B/pi)."""
import bpy
import numpy as np

from conftest import attribute, cycles_bake, diffuse_material, face_mean, select_only

RHO = (0.5, 0.6, 0.7)


def _room(cuts):
    """Blender's default 2 m cube (outward normals) seen from inside, subdivided, lit by a point lamp."""
    bpy.ops.mesh.primitive_cube_add(size=2.0)
    room = bpy.context.object
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.subdivide(number_cuts=cuts)
    bpy.ops.object.mode_set(mode="OBJECT")
    room.data.materials.append(diffuse_material("walls", RHO))
    bpy.ops.object.light_add(type="POINT", location=(0.3, -0.2, 0.4))
    lamp = bpy.context.object
    lamp.data.energy = 100.0
    lamp.data.shadow_soft_size = 0.0
    return room


def _side_means(obj, values):
    """Area-weighted mean per cube side, the sides found by where the faces are (not their normals)."""
    polys = obj.data.polygons
    return {(axis, sign): _mean_of(obj, values, [p.index for p in polys if p.center[axis] * sign > 0.99])
            for axis in range(3) for sign in (-1, 1)}


def _mean_of(obj, values, polys):
    me = obj.data
    num = np.zeros(values.shape[1])
    den = 0.0
    for p in polys:
        poly = me.polygons[p]
        s, t = poly.loop_start, poly.loop_total
        num += values[s:s + t].mean(axis=0) * poly.area
        den += poly.area
    return num / den


def test_inside_of_default_cube_matches_cycles(addon):
    room = _room(cuts=7)                       # 8 x 8 quads per side
    addon.patch_size = 0.3                     # one patch per quad (0.25 m)
    addon.tolerance = 1e-6
    select_only(room)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    ours = _side_means(room, attribute(room)[:, :3])
    # Cycles shades both sides; flipping the normals makes its bake look from inside.
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    bpy.ops.mesh.flip_normals()
    bpy.ops.object.mode_set(mode="OBJECT")
    ref = _side_means(room, cycles_bake(room, samples=128)[:, :3])
    for key in ours:
        np.testing.assert_allclose(ours[key], ref[key], rtol=0.03, err_msg=f"cube side {key}")
    for k in ours:
        print(k, ours[k] / ref[k] - 1)
    total = np.mean([ours[k] / ref[k] - 1 for k in ours], axis=0)
    print("mean radiosity/Cycles - 1 over the six sides:", total)
