"""Meshes whose modifiers change the topology (Subdivision Surface not applied, Mirror, Bevel, Array,
Solidify): each original corner is baked where Blender's colour-attribute bake computes it, at the
evaluated corner it maps to (blender/extract/origins.py), and the user's mesh and the evaluated
scene are left as they were."""
import bmesh
import bpy
import numpy as np
import pytest
from mathutils import Vector
from mathutils.bvhtree import BVHTree

from radiosity_addon.blender.job import prepare
from radiosity_addon.core.outputs.corners import gather_points
from tests.support.blender import (attribute, cycles_diffuse_bake, diffuse_material, grid, relative_errors,
                                   select_only)

SUN = (0.5, 0.3, 0.0)           # rotation: light from above, in front and to the side


def _lights():
    bpy.ops.object.light_add(type="SUN", rotation=SUN)
    bpy.context.object.data.energy = 3.0
    bpy.ops.object.light_add(type="POINT", location=(1.5, -1.5, 2.5))
    bpy.context.object.data.energy = 300.0
    bpy.context.object.data.shadow_soft_size = 0.0


def _ground():
    return grid("Ground", 6.0, 11, material=diffuse_material("ground", (0.5, 0.5, 0.5)))


def _subdivided(op, name, levels, smooth=True, **kwargs):
    """A primitive with a live Subdivision Surface modifier (viewport and render levels `levels`)."""
    op(**kwargs)
    obj = bpy.context.object
    obj.name = name
    if smooth:
        obj.data.shade_smooth()
    mod = obj.modifiers.new("Subdivision", "SUBSURF")
    mod.levels = mod.render_levels = levels
    obj.data.materials.append(diffuse_material(name, (0.8, 0.6, 0.4)))
    return obj


def _suzanne(levels=1):
    """Suzanne (Subdivision Surface `levels`, smooth) floating above a 6 m ground under a sun and a point lamp."""
    _ground()
    _lights()
    return _subdivided(bpy.ops.mesh.primitive_monkey_add, "Suzanne", levels, location=(0, 0, 1.2))


def _mesh_state(mesh):
    """Everything about a mesh's attributes a bake must leave as it was: names, types, domains and
    values in order, the active attribute, the active and render colour attributes."""
    read = {"FLOAT_COLOR": ("color", 4, np.float32), "BYTE_COLOR": ("color", 4, np.float32),
            "FLOAT_VECTOR": ("vector", 3, np.float32), "FLOAT2": ("vector", 2, np.float32),
            "FLOAT": ("value", 1, np.float32), "INT": ("value", 1, np.int32), "INT8": ("value", 1, np.int32),
            "BOOLEAN": ("value", 1, bool)}
    out = []
    for a in mesh.attributes:
        prop, width, dtype = read.get(a.data_type, (None, 0, np.float32))
        v = np.empty(width * len(a.data), dtype=dtype)
        if prop:
            a.data.foreach_get(prop, v)
        out.append((a.name, a.data_type, a.domain, v.tobytes()))
    active = mesh.attributes.active
    return (out, mesh.attributes.active_index, active.name if active else None,
            mesh.color_attributes.active_color_name, mesh.color_attributes.render_color_index)


def _evaluated_state(obj):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    me = obj.evaluated_get(depsgraph).data
    co = np.empty(3 * len(me.vertices))
    me.vertices.foreach_get("co", co)
    return sorted(a.name for a in me.attributes), co


def _bvh_distance(obj, points):
    """(N,) distance of world points to the evaluated surface of an unscaled, unrotated obj."""
    tree = BVHTree.FromObject(obj, bpy.context.evaluated_depsgraph_get())
    return np.array([tree.find_nearest(Vector(p) - obj.location)[3] for p in points])


# ------------------------------------------------------------------------------- against Cycles
def _against_cycles(addon, obj, label):
    """Bake the selected obj (500 patches per side), and its corners against one 256-sample Cycles
    DIFFUSE bake: (rms, p90, share of corners off by more than 10%, mean error) of the relative errors."""
    addon.auto_patches = 500
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    ours = attribute(obj)[:, :3]
    ref = cycles_diffuse_bake(obj, samples=256, seed=0)
    e = relative_errors(ours, ref)
    mean_error = ours.mean() / ref.mean() - 1
    rms, p90 = np.sqrt((e ** 2).mean()), np.percentile(e, 90)
    print(f"Suzanne, {label}: rms {rms:.3f}, p90 {p90:.3f}, p99 {np.percentile(e, 99):.3f}, {(e > 0.1).sum()} of "
          f"{len(e)} corners off by more than 10%, mean {mean_error:+.3f}")
    return rms, p90, (e > 0.1).mean(), mean_error


def test_live_subdivision_suzanne_matches_cycles_per_corner(addon):
    """Suzanne under a live Subdivision Surface (level 1, smooth) against a Cycles DIFFUSE bake of the
    same scene, corner by corner. Before the fix her corners were gathered at the original cage's
    vertices, off the surface (outside at the ears, inside at concave parts): rms 155%, p90 100%, 57%
    of the corners off by more than 10%, mean -29%. Now (measured): rms 13%, p90 11%, 11% of the
    corners (most of them inside her eyeballs and in creases), mean +0.5%; the reference's own noise
    at 256 samples: rms 4.3%, p90 6.0% (two seeds). 500 patches per side instead of 2,000: 40% less
    time, the same corner error against a 2 x 1,024-sample reference (13.6% and 12.4% rms): the
    corners' placement is what is tested."""
    obj = _suzanne(levels=1)
    select_only(obj)
    rms, p90, off, mean_error = _against_cycles(addon, obj, "live subsurf 1")
    assert rms < 0.3 and p90 < 0.2
    assert off < 0.2
    assert abs(mean_error) < 0.03

def test_applied_subdivision_suzanne_matches_cycles_per_corner(addon):
    """The same Suzanne with her Subdivision Surface applied (no modifier left, 7,872 corners): on a
    concave smooth surface (eye sockets, nose, the joins of the ears) moving a corner's gather point
    within the shading normal's tangent plane took it under its own triangle, where it read nearly
    dark: against this 256-sample reference rms 39%, p90 82%, 1,804 corners off by more than 10%, mean
    -9.6%. It now moves in its triangle's plane there (CornerMesh.corner_face_normal, set for every
    mesh; outputs.corners.UNDER_TOL): rms 29.5% (the rest: inside the eyeballs and in creases), p90
    9.8%, 768 corners, mean +0.1%."""
    obj = _suzanne(levels=1)
    select_only(obj)
    bpy.ops.object.modifier_apply(modifier="Subdivision")
    rms, p90, off, mean_error = _against_cycles(addon, obj, "applied subsurf 1")
    assert rms < 0.35 and p90 < 0.2
    assert off < 0.15
    assert abs(mean_error) < 0.03

def _modified(kind):
    """One object with the modifiers the issue names, above a ground under a sun and a point lamp."""
    _ground()
    _lights()
    if kind == "mirror":                     # half a Suzanne, Mirror + Subdivision Surface 1, smooth
        obj = _subdivided(bpy.ops.mesh.primitive_monkey_add, "Half", 1, location=(0, 0, 1.2))
        bm = bmesh.new()
        bm.from_mesh(obj.data)
        bmesh.ops.delete(bm, geom=[v for v in bm.verts if v.co.x < -1e-4], context="VERTS")
        bm.to_mesh(obj.data)
        bm.free()
        obj.modifiers.new("Mirror", "MIRROR")
        obj.modifiers.move(len(obj.modifiers) - 1, 0)
        return obj
    if kind == "bevel":
        bpy.ops.mesh.primitive_cube_add(size=1.0, location=(0, 0, 0.8))
        mod = bpy.context.object.modifiers.new("Bevel", "BEVEL")
        mod.width, mod.segments = 0.1, 3
    elif kind == "array":                    # a column of four cubes
        bpy.ops.mesh.primitive_cube_add(size=0.4, location=(0.3, 0.2, 0.2))
        mod = bpy.context.object.modifiers.new("Array", "ARRAY")
        mod.count, mod.relative_offset_displace = 4, (0, 0, 1)
    else:                                    # "solidify <offset>": a tilted 4 x 4 grid
        bpy.ops.mesh.primitive_grid_add(x_subdivisions=4, y_subdivisions=4, size=1.0, location=(0, 0, 0.6),
                                        rotation=(0.3, 0, 0))
        mod = bpy.context.object.modifiers.new("Solidify", "SOLIDIFY")
        mod.thickness, mod.offset = 0.05, float(kind.split()[1])
    obj = bpy.context.object
    obj.data.materials.append(diffuse_material("object", (0.8, 0.6, 0.4)))
    return obj


def _cycles_corners(obj, kind):
    """(L,3) what a Cycles bake of `kind` (POSITION: world; NORMAL: object space, made world here)
    writes into a corner attribute: where and with which normal Blender bakes each corner."""
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 1
    me = obj.data
    me.color_attributes.new(kind, "FLOAT_COLOR", "CORNER")
    me.color_attributes.active_color_name = kind
    select_only(obj)
    assert bpy.ops.object.bake(type=kind, target="VERTEX_COLORS", normal_space="OBJECT") == {"FINISHED"}
    v = attribute(obj, kind)[:, :3]
    if kind == "NORMAL":
        v = (2 * v - 1) @ np.array(obj.matrix_world.to_3x3()).T
        v /= np.linalg.norm(v, axis=1, keepdims=True)
    return v


@pytest.mark.parametrize("kind", ["mirror", "bevel", "array", "solidify -1", "solidify 0", "solidify 1"])
def test_corners_are_baked_where_blenders_bake_puts_them(addon, kind):
    """Every original corner is gathered at the point (Cycles POSITION bake, which Blender offsets by
    about 1e-4 into the triangle) and, but for Bevel, with the normal (NORMAL bake) Blender's own
    colour-attribute bake uses. Before, they were the cage's vertices: a solidified plane's middle
    (offset 0) or back (offset +1) read dark, half a Suzanne read 128% off. Bevel's normals are not
    compared: its new polygons copy the attributes of a face it picks differently once the mesh has
    corner attributes, as during Cycles' bake, which then takes 8 of the cube's 24 normals from the
    other polygon at the same point."""
    obj = _modified(kind)
    select_only(obj)
    part = prepare(bpy.context).extracted.targets[0]
    exact = part.original_exact.sum()
    assert (part.original_poly >= 0).all() and exact == (0 if kind == "bevel" else len(part.original_exact))
    points = _cycles_corners(obj, "POSITION")
    normals = _cycles_corners(obj, "NORMAL")
    np.testing.assert_allclose(part.original.corner_pos, points, atol=1e-3)
    if kind != "bevel":
        np.testing.assert_allclose(part.original.corner_normal, normals, atol=0.02)


# ------------------------------------------------------------------------------- without Cycles
def test_live_subdivision_corners_are_gathered_on_the_evaluated_surface(addon):
    """A rounded cube (live Subdivision Surface 2, smooth: convex everywhere) above a ground. Each
    original corner is gathered at the evaluated vertex its original vertex becomes (on the evaluated
    surface, where Blender bakes it), not at the cage vertex (over 0.1 m off). Applying the modifier and
    baking again gives the same values at those corners (the applied corner of that vertex on the
    polygon the original corner is baked on: where the shading normal is tilted from the triangle,
    corners of one vertex read different light, none from behind their own triangle): the same
    geometry, the same points, normals and gather points (on a convex surface both place the point the
    same way; on a concave one the live bake keeps it on its triangle, where the applied bake's
    tangent-plane move takes it under)."""
    _ground()
    _lights()
    obj = _subdivided(bpy.ops.mesh.primitive_cube_add, "Rounded", 2, size=1.0, location=(0.2, 0.1, 1.0))
    before = _mesh_state(obj.data)
    select_only(obj)
    job = prepare(bpy.context)
    part = job.extracted.targets[0]
    mesh = part.original
    cage = np.array([obj.matrix_world @ obj.data.vertices[lp.vertex_index].co for lp in obj.data.loops])
    assert _bvh_distance(obj, cage).min() > 0.1                          # the old gather points: off the surface
    assert _bvh_distance(obj, mesh.corner_pos).max() < 1e-5              # the new ones: on it
    assert (part.original_poly >= 0).all() and part.original_exact.all()
    key, points, _, _, _, _ = gather_points(mesh, job.extracted.scene.ray_epsilon)
    assert _bvh_distance(obj, points).max() < 1e-3                       # a few ray epsilons into the face
    assert _mesh_state(obj.data) == before
    job.run()
    job.finish(bpy.context)
    live = attribute(obj)[:, :3]
    # the original vertex k is the evaluated (and applied) vertex k for Subdivision Surface
    cv = np.array([lp.vertex_index for lp in obj.data.loops])
    co = np.array([obj.matrix_world @ v.co for v in obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data.vertices])
    np.testing.assert_allclose(mesh.corner_pos, co[cv], atol=1e-9)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.modifier_apply(modifier="Subdivision")
    select_only(obj)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    applied = attribute(obj)[:, :3]
    loop_of = {(p.index, obj.data.loops[k].vertex_index): k for p in obj.data.polygons for k in p.loop_indices}
    same = np.array([loop_of[(p, v)] for p, v in zip(part.original_poly, cv)])
    e = relative_errors(live, applied[same])
    print(f"live vs applied: rms {np.sqrt((e ** 2).mean()):.4f}, max {e.max():.4f}")
    assert np.sqrt((e ** 2).mean()) < 0.01 and e.max() < 0.05


# ------------------------------------------------------------------------------- the data left as it was
def test_mapping_leaves_the_mesh_the_depsgraph_and_undo_as_they_were(addon):
    """The temporary attributes are gone after the bake: the user's attributes (order, values, active,
    render colour) and the evaluated mesh are as before, also for linked duplicates sharing the mesh;
    one undo step goes back to the scene before the bake."""
    bpy.ops.object.light_add(type="SUN", rotation=SUN)
    addon.quality = "PREVIEW"
    obj = _subdivided(bpy.ops.mesh.primitive_cube_add, "Cube", 1)
    me = obj.data
    me.attributes.new("weight", "FLOAT", "POINT").data.foreach_set("value", np.linspace(0, 1, len(me.vertices)))
    me.color_attributes.new("Paint", "FLOAT_COLOR", "CORNER")
    me.color_attributes.new("Mask", "BYTE_COLOR", "POINT")
    me.color_attributes.active_color_name = "Paint"
    me.color_attributes.render_color_index = me.color_attributes.find("Mask")
    me.attributes.active = me.attributes["Paint"]
    twin = obj.copy()                                   # a linked duplicate with its own modifiers
    twin.location = (3.0, 0.0, 0.0)
    twin.modifiers["Subdivision"].levels = 2
    bpy.context.scene.collection.objects.link(twin)
    bpy.context.view_layer.update()
    before, evaluated = _mesh_state(me), [_evaluated_state(o) for o in (obj, twin)]
    select_only(obj, twin)
    job = prepare(bpy.context)
    assert _mesh_state(me) == before
    for o, (names, co) in zip((obj, twin), evaluated):
        n, c = _evaluated_state(o)
        assert n == names and np.array_equal(c, co)
    assert all(p.original_exact.all() for p in job.extracted.targets)
    window = bpy.context.window_manager.windows[0]
    with bpy.context.temp_override(window=window, screen=window.screen):
        bpy.ops.ed.undo_push(message="before bake")
        select_only(obj, twin)
        assert bpy.ops.radiosity.bake() == {"FINISHED"}
        bpy.ops.ed.undo_push(message="Bake Radiosity")
        baked = _mesh_state(bpy.data.objects["Cube"].data)
        assert not any(name.startswith(".radiosity") for name, *_ in baked[0])
        assert bpy.ops.ed.undo() == {"FINISHED"}
        assert _mesh_state(bpy.data.objects["Cube"].data) == before
        assert bpy.ops.ed.redo() == {"FINISHED"}
        assert _mesh_state(bpy.data.objects["Cube"].data) == baked


def test_a_failed_mapping_removes_its_attributes(addon, monkeypatch):
    """A failure while the evaluated mesh is read leaves the mesh and the evaluated scene as they were."""
    from radiosity_addon.blender.extract import origins
    obj = _suzanne(levels=1)
    before, evaluated = _mesh_state(obj.data), _evaluated_state(obj)

    def broken(*args):
        raise RuntimeError("broken")
    monkeypatch.setattr(origins, "_match", broken)
    select_only(obj)
    with pytest.raises(RuntimeError, match="broken"):
        prepare(bpy.context)
    assert _mesh_state(obj.data) == before
    names, co = _evaluated_state(obj)
    assert names == evaluated[0] and np.array_equal(co, evaluated[1])


def test_corners_a_modifier_removes_fall_back_and_are_reported(addon):
    """A Mask modifier keeps half of a grid: the other half's corners have no evaluated corner; they are
    gathered at their original vertices as before, and the report says how many."""
    bpy.ops.object.light_add(type="SUN", rotation=SUN)
    obj = grid("Masked", 2.0, 3, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    group = obj.vertex_groups.new(name="keep")
    group.add([v.index for v in obj.data.vertices if v.co.x < 0.1], 1.0, "REPLACE")
    obj.modifiers.new("Mask", "MASK").vertex_group = "keep"
    select_only(obj)
    job = prepare(bpy.context)
    part = job.extracted.targets[0]
    kept = np.array([all(obj.data.vertices[v].co.x < 0.1 for v in p.vertices) for p in obj.data.polygons])
    corner_kept = np.repeat(kept, [p.loop_total for p in obj.data.polygons])
    assert np.array_equal(part.original_poly >= 0, corner_kept)
    missing = int((~corner_kept).sum())
    assert any(f"'Masked': {missing} of {len(corner_kept)} corner(s)" in r for r in job.extracted.reports)
    job.run()
    job.finish(bpy.context)
    values = attribute(obj)[:, :3]                      # a sunlit plane: the same everywhere
    np.testing.assert_allclose(values, np.broadcast_to(values[corner_kept].mean(axis=0), values.shape), rtol=0.02)
