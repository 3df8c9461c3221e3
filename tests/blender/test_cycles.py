"""Radiosity against a Cycles bake of the same scene (COMBINED bake = exitant radiance B/pi)."""
import bpy
import numpy as np
import pytest

from tests.support.blender import (attribute, cycles_bake, diffuse_material, emission_material, face_mean, grid,
                                   select_only)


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


def _by_face_and_vertex(obj, values):
    """{(polygon, vertex): value} of a corner attribute, independent of the corner order."""
    me = obj.data
    cv = [loop.vertex_index for loop in me.loops]
    return {(p.index, cv[c]): values[c] for p in me.polygons for c in range(p.loop_start, p.loop_start + p.loop_total)}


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
    ours_corners = _by_face_and_vertex(room, attribute(room)[:, :3])
    ours = _side_means(room, attribute(room)[:, :3])
    # Cycles shades both sides; flipping the normals makes its bake look from inside.
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    bpy.ops.mesh.flip_normals()
    bpy.ops.object.mode_set(mode="OBJECT")
    cycles = cycles_bake(room, samples=128)[:, :3]
    ref = _side_means(room, cycles)
    # corner by corner (flipping reversed the corner order, so match by face and vertex), away from
    # the room's edges where a corner reads half a patch inwards (docs/blender.md)
    ref_corners = _by_face_and_vertex(room, cycles)
    keys = [k for k in ours_corners if (np.abs(room.data.vertices[k[1]].co) > 0.999).sum() < 2]
    ratio = np.array([ours_corners[k] / ref_corners[k] for k in keys]) - 1
    assert abs(ratio.mean()) < 0.02 and np.sqrt((ratio ** 2).mean()) < 0.08, (ratio.mean(), ratio.std())
    for key in ours:
        np.testing.assert_allclose(ours[key], ref[key], rtol=0.03, err_msg=f"cube side {key}")
    for k in ours:
        print(k, ours[k] / ref[k] - 1)
    total = np.mean([ours[k] / ref[k] - 1 for k in ours], axis=0)
    print("mean radiosity/Cycles - 1 over the six sides:", total)


def _light(kind, **props):
    bpy.ops.object.light_add(type=kind, location=props.pop("location", (0, 0, 1)),
                             rotation=props.pop("rotation", (0, 0, 0)))
    lamp = bpy.context.object
    lamp.scale = props.pop("scale", (1, 1, 1))
    for key, value in props.items():
        setattr(lamp.data, key, value)
    return lamp


LIGHTS = {
    "point (exposure, colour)": lambda: _light("POINT", location=(0.2, 0.1, 1.0), energy=50.0, exposure=1.0,
                                               color=(1.0, 0.5, 0.25), shadow_soft_size=0.0),
    "point, not normalized": lambda: _light("POINT", location=(0, 0, 1.0), energy=100.0, shadow_soft_size=0.0,
                                            normalize=False),
    "point, not normalized, radius 0.1": lambda: _light("POINT", location=(0, 0, 1.0), energy=100.0,
                                                        shadow_soft_size=0.1, normalize=False),
    "spot": lambda: _light("SPOT", location=(0.1, 0, 1.0), energy=200.0, spot_size=1.2, spot_blend=0.3,
                           shadow_soft_size=0.0),
    "sun": lambda: _light("SUN", rotation=(0.35, 0.2, 0), energy=3.0),
    "area square": lambda: _light("AREA", location=(0, 0, 0.8), energy=50.0, size=0.5),
    "area square, object scaled": lambda: _light("AREA", location=(0, 0, 0.8), energy=50.0, size=0.3,
                                                 scale=(2, 1, 1)),
    "area square, mirrored": lambda: _light("AREA", location=(0, 0, 0.8), energy=50.0, size=0.5,
                                            scale=(-1, 1, 1)),
    "area disk": lambda: _light("AREA", location=(0.1, 0, 0.6), rotation=(0.3, 0, 0), energy=50.0,
                                shape="DISK", size=0.6),
    "area rectangle, not normalized": lambda: _light("AREA", location=(0, 0, 0.7), energy=5.0,
                                                     shape="RECTANGLE", size=0.4, size_y=0.8, normalize=False),
}


def _world(color, strength):
    world = bpy.data.worlds.new("World")
    bg = world.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (*color, 1.0)
    bg.inputs["Strength"].default_value = strength
    bpy.context.scene.world = world


def _plane_against_cycles(addon, make_light, samples):
    plane = grid("Plane", 2.0, 9, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    make_light()
    addon.patch_size = 0.25                   # one patch per grid face (0.2 m)
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    ours = face_mean(plane, attribute(plane))[:3]
    ref = face_mean(plane, cycles_bake(plane, samples=samples))[:3]
    return ours, ref


@pytest.mark.parametrize("name", list(LIGHTS))
def test_lamp_conversion_matches_cycles(addon, name):
    ours, ref = _plane_against_cycles(addon, LIGHTS[name], samples=64)
    print(name, ours / ref - 1)
    np.testing.assert_allclose(ours, ref, rtol=0.03)


def test_world_background_matches_cycles(addon):
    ours, ref = _plane_against_cycles(addon, lambda: _world((0.2, 0.3, 0.4), 1.5), samples=128)
    print("world", ours / ref - 1)
    np.testing.assert_allclose(ours, ref, rtol=0.03)


def test_render_with_baked_light_renders_the_baked_radiance(addon, tmp_path):
    """With Render with Baked Light a Cycles render shows the attribute: B/pi = rho S / pi, front and back."""
    plane = grid("Plane", 2.0, 1, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    bpy.ops.object.light_add(type="SUN", rotation=(np.pi, 0, 0))      # lights the back (-Z) side
    bpy.context.object.data.energy = 2.0
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    assert bpy.ops.radiosity.render_preview() == {"FINISHED"}
    scene = bpy.context.scene
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = 1.0
    scene.collection.objects.link(cam)
    scene.camera = cam
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 4
    scene.cycles.use_denoising = False
    scene.render.resolution_x = scene.render.resolution_y = 16
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.view_settings.view_transform = "Standard"
    values = {}
    for side, z, rot in (("front", 1.0, 0.0), ("back", -1.0, np.pi)):
        cam.location, cam.rotation_euler = (0, 0, z), (rot, 0, 0)
        path = str(tmp_path / f"{side}.exr")
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True)
        img = bpy.data.images.load(path)
        px = np.empty(16 * 16 * 4, dtype=np.float32)
        img.pixels.foreach_get(px)
        values[side] = px.reshape(-1, 4)[:, :3].mean(axis=0)
    np.testing.assert_allclose(values["back"], 0.5 * 2 / np.pi, rtol=1e-3)
    np.testing.assert_allclose(values["front"], 0.0, atol=1e-6)


def test_emissive_square_matches_cycles_and_closed_form(addon):
    """Emission strength S on a unit square 1 m above a unit receiver (rho 0.5): mean B/pi = rho F S,
    F = 0.199825, in the radiosity bake and in Cycles."""
    S, rho = 4.0, 0.5
    grid("Emitter", 1.0, 0, location=(0, 0, 1), rotation=(np.pi, 0, 0),
         material=emission_material("light", (1, 1, 1), S))
    receiver = grid("Receiver", 1.0, 15, material=diffuse_material("grey", (rho, rho, rho)))
    addon.patch_size = 1 / 16
    select_only(receiver)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    ours = face_mean(receiver, attribute(receiver))[:3]
    ref = face_mean(receiver, cycles_bake(receiver, samples=64))[:3]
    truth = rho * 0.199825 * S
    print("emitter: radiosity", ours / truth - 1, "Cycles", ref / truth - 1)
    np.testing.assert_allclose(ref, truth, rtol=0.01)
    np.testing.assert_allclose(ours, ref, rtol=0.01)


def test_smooth_ball_in_a_furnace_matches_cycles(addon):
    """A UV sphere of 8 segments and 4 rings shaded smooth inside a closed room, every surface
    emitting radiance 1 and reflecting 0.5 (the furnace radiance is 2 for the full hemisphere).
    Cycles' diffuse surface takes no light from behind a corner's triangle where its smooth normal
    is tilted from it, but it samples the emitting surfaces as lights and keeps part of their light
    there: where 5-10% of the hemisphere lies behind, Cycles reads 1.954 (1024 samples), 2.3% under
    the furnace radiance, between the add-on's 1.970 (emission left in) and 1.939 (everything behind
    taken away). Per corner the add-on is within 0.88% rms of Cycles (mean +0.69%); reading the
    whole hemisphere (2.0 everywhere) it was 2.31% rms, mean +2.22%."""
    from radiosity_addon.blender.compat import ensure_node_tree
    m = bpy.data.materials.new("furnace")
    ensure_node_tree(m)
    nt = m.node_tree
    nt.nodes.clear()
    out, add = nt.nodes.new("ShaderNodeOutputMaterial"), nt.nodes.new("ShaderNodeAddShader")
    d, e = nt.nodes.new("ShaderNodeBsdfDiffuse"), nt.nodes.new("ShaderNodeEmission")
    d.inputs[0].default_value = (0.5, 0.5, 0.5, 1.0)
    e.inputs[0].default_value, e.inputs[1].default_value = (1.0, 1.0, 1.0, 1.0), 1.0
    nt.links.new(d.outputs[0], add.inputs[0])
    nt.links.new(e.outputs[0], add.inputs[1])
    nt.links.new(add.outputs[0], out.inputs[0])
    bpy.ops.mesh.primitive_cube_add(size=4.0, location=(0, 0, 2))
    room = bpy.context.object
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.flip_normals()
    bpy.ops.object.mode_set(mode="OBJECT")
    room.data.materials.append(m)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=8, ring_count=4, radius=0.5, location=(0, 0, 2))
    ball = bpy.context.object
    ball.data.shade_smooth()
    ball.data.materials.append(m)
    world = bpy.data.worlds.new("Black")
    ensure_node_tree(world)
    world.node_tree.nodes["Background"].inputs[0].default_value = (0.0, 0.0, 0.0, 1.0)
    bpy.context.scene.world = world
    select_only(ball)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    ours = attribute(ball)[:, :3].mean(axis=1)
    bpy.context.scene.cycles.use_adaptive_sampling = False
    ref = cycles_bake(ball, samples=1024)[:, :3].mean(axis=1)
    e = ours / ref - 1
    print(f"smooth ball in a furnace: rms {np.sqrt(np.mean(e ** 2)):.4f}, max {np.abs(e).max():.4f}, "
          f"mean {ours.mean() / ref.mean() - 1:+.4f}; Cycles {ref.min():.3f}-{ref.max():.3f}")
    assert np.sqrt(np.mean(e ** 2)) < 0.015 and abs(ours.mean() / ref.mean() - 1) < 0.012
    assert ref.min() < 0.985 * 2.0 and ours.min() < 0.99 * 2.0     # both below the full-hemisphere value
