"""The corpus: small scenes built the way users model, from Blender's own primitives and modifiers.

    from corpus import scenes as corpus_scenes      # with bench/ on sys.path (bench/corpus/_path.py)
    desc = corpus_scenes.build("suzanne_subsurf1_live_smooth")          # seed 0
    desc = corpus_scenes.build("cabinet_gap_5cm_area", seed=3)

Each generator starts from empty factory settings (bench/scenes.py `_start`), builds one scene with
bpy.ops.mesh.primitive_*, modifiers, bmesh edits (delete faces, subdivide, flip normals: what edit mode
does), linked duplicates and collection instances, and returns bench/scenes.py's description

    {"scene", "params", "objects" (compared, i.e. baked), "corners", "notes"}

plus "classes" (the failure classes it probes: modifiers, open, contact, gap, room, lights, emitters,
materials, instances) and "samples" (per seed of its Cycles reference: 1024 open scenes, 2048 half
open, 4096 closed rooms). Every generator takes `seed` (numpy default_rng: small yaw and placement
jitter) and is deterministic from it; the corpus uses seed 0. The scene is identified by
bench/scenes.py's scene_hash (compared corner positions) and setup_hash (lights, world, materials),
and by geometry_hash() here (every rendered mesh as evaluated: modifiers, instances, corner normals,
image pixels) and shading_hash() (node links and node settings), which bench/corpus/refs.py stores with
each reference.

Materials are Diffuse BSDF (roughness 0) with a colour or an Image Texture, or a plain Emission
(Cycles emits from both faces), so that Cycles' COMBINED vertex bake is the diffuse answer the
add-on computes. UV spheres are put in canonical face order (bench/scenes.py canonical_order: the
operator orders their faces differently from run to run); objects whose scale a user would apply are
applied, one scene keeps an unapplied non-uniform scale on purpose.
"""
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
BENCH = os.path.dirname(HERE)
if BENCH not in sys.path:
    sys.path.insert(0, BENCH)

import bpy  # noqa: E402
import bmesh  # noqa: E402
import numpy as np  # noqa: E402

import scenes as bench_scenes  # noqa: E402  (bench/scenes.py)

SKY = bench_scenes.SKY_BLUE
OPEN, HALF_OPEN, CLOSED = 1024, 2048, 4096

#: name -> (generator, keyword arguments); filled by @scene below, in corpus order
SCENES = {}


def scene(name, **fixed):
    """Register a generator under `name` with fixed keyword arguments (several names may share one)."""
    def wrap(fn):
        SCENES[name] = (fn, fixed)
        return fn
    return wrap


def names():
    return list(SCENES)


def build(name, seed=0):
    """Build corpus scene `name` from factory settings with `seed`; returns its description."""
    fn, fixed = SCENES[name]
    bench_scenes._start()
    rng = np.random.default_rng(seed)
    desc = fn(name, rng, **fixed)
    desc["params"] = {"seed": int(seed), **{k: v for k, v in fixed.items()}}
    return desc


# ------------------------------------------------------------------------------------------ helpers
def diffuse(name, rgb):
    return bench_scenes.diffuse_material(name, rgb)


def emission(name, strength, rgb=(1.0, 1.0, 1.0)):
    """A plain Emission material (radiance strength * rgb, both faces, as Cycles emits)."""
    mat, nt = bench_scenes.new_material(name)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (*rgb, 1.0)
    em.inputs["Strength"].default_value = strength
    nt.links.new(em.outputs["Emission"], out.inputs["Surface"])
    return mat


def image_material(name, pixels, interpolation="Linear"):
    """Diffuse BSDF whose Color is an Image Texture of `pixels` ((H, W, 3) sRGB values in [0, 1]),
    made in memory (bpy.data.images.new) and packed, on the mesh's default UV map. Extension EXTEND,
    not the default REPEAT: a corner on the UV border (u or v exactly 0 or 1) would otherwise read, in
    Cycles, a blend with the opposite edge of the image, an artefact of the vertex bake, not of light."""
    h, w = pixels.shape[:2]
    img = bpy.data.images.new(name, w, h, alpha=False)
    rgba = np.concatenate([pixels, np.ones((h, w, 1))], axis=2).astype(np.float32)
    img.pixels.foreach_set(rgba.ravel())
    img.pack()
    mat, nt = bench_scenes.new_material(name)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Roughness"].default_value = 0.0
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = img
    tex.interpolation = interpolation
    tex.extension = "EXTEND"
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Color"])
    nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


def add(op, name, material=None, shading=None, **kwargs):
    """An operator primitive named `name` (object and mesh), its material, shading "smooth", "flat",
    or a float: smooth by angle (radians; Object > Shade Auto Smooth without the modifier)."""
    op(**kwargs)
    obj = bpy.context.object
    obj.name = obj.data.name = name
    if material is not None:
        obj.data.materials.append(material)
    if shading == "smooth":
        obj.data.shade_smooth()
    elif shading == "flat":
        obj.data.shade_flat()
    elif shading is not None:
        _activate(obj)
        bpy.ops.object.shade_smooth_by_angle(angle=float(shading))
    return obj


def _activate(obj):
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj


def apply_transform(obj, location=False, rotation=False, scale=True):
    _activate(obj)
    bpy.ops.object.transform_apply(location=location, rotation=rotation, scale=scale)
    return obj


def edit(obj, fn):
    """Run fn(bm) on the object's mesh as edit mode would (bmesh), write it back."""
    bm = bmesh.new()
    bm.from_mesh(obj.data)
    fn(bm)
    bm.normal_update()
    bm.to_mesh(obj.data)
    bm.free()
    obj.data.update()
    return obj


def subdivide(obj, cuts):
    """Edit mode > Subdivide with `cuts` (grid fill)."""
    return edit(obj, lambda bm: bmesh.ops.subdivide_edges(bm, edges=bm.edges[:], cuts=cuts, use_grid_fill=True))


def flip_normals(obj):
    return edit(obj, lambda bm: bmesh.ops.reverse_faces(bm, faces=bm.faces[:]))


def delete_faces(obj, where):
    """Delete the faces whose (centre, normal) satisfy where(c, n) (mesh space)."""
    def fn(bm):
        bm.normal_update()
        faces = [f for f in bm.faces if where(f.calc_center_median(), f.normal)]
        bmesh.ops.delete(bm, geom=faces, context="FACES")
    return edit(obj, fn)


def modifier(obj, kind, name=None, apply=False, **props):
    mod = obj.modifiers.new(name or kind.title(), kind)
    for k, v in props.items():
        setattr(mod, k, v)
    if apply:
        _activate(obj)
        bpy.ops.object.modifier_apply(modifier=mod.name)
    return mod


def subsurf(obj, levels, apply=False):
    return modifier(obj, "SUBSURF", "Subdivision", apply=apply, levels=levels, render_levels=levels)


def lowest_z(obj):
    """Lowest world z of the object's evaluated mesh (modifiers included)."""
    bpy.context.view_layer.update()
    ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    me = ev.to_mesh()
    z = min((obj.matrix_world @ v.co).z for v in me.vertices)
    ev.to_mesh_clear()
    return z


def rest_on(obj, z=0.0, sink=0.0):
    """Move obj vertically so its evaluated lowest point is at z - sink."""
    obj.location.z += (z - sink) - lowest_z(obj)
    bpy.context.view_layer.update()
    return obj


def ground(size=4.0, quads=16, rgb=(0.5, 0.5, 0.5), name="ground", material=None, location=(0, 0, 0)):
    """Add > Mesh > Grid: a size x size ground of quads x quads faces, normal +z."""
    return add(bpy.ops.mesh.primitive_grid_add, name, material or diffuse(name, rgb),
               x_subdivisions=quads, y_subdivisions=quads, size=size, location=location)


def wall(name, size, quads, y, rgb, z0=0.0, material=None):
    """A square Grid standing at y (its lower edge at z0), normal -y (facing the origin's side)."""
    return add(bpy.ops.mesh.primitive_grid_add, name, material or diffuse(name, rgb), x_subdivisions=quads,
               y_subdivisions=quads, size=size, location=(0, y, z0 + size / 2), rotation=(math.pi / 2, 0, 0))


def box(name, size, rgb, location, cuts=0, scale=None, rotation=(0, 0, 0), material=None, shading=None):
    """Add > Mesh > Cube of edge `size`, optionally scaled (applied) and subdivided."""
    obj = add(bpy.ops.mesh.primitive_cube_add, name, material or diffuse(name, rgb), shading=shading,
              size=size, location=location, rotation=rotation)
    if scale is not None:
        obj.scale = scale
        apply_transform(obj)
    if cuts:
        subdivide(obj, cuts)
    return obj


def uv_sphere(name, radius, rgb, location, segments=32, rings=16, material=None):
    obj = add(bpy.ops.mesh.primitive_uv_sphere_add, name, material or diffuse(name, rgb), shading="smooth",
              segments=segments, ring_count=rings, radius=radius, location=location)
    return bench_scenes.canonical_order(obj)


def room(name, dims, cuts, rgb, inward=True):
    """A scaled default cube (scale applied) standing on z = 0, subdivided `cuts` times; normals
    flipped inward (Mesh > Normals > Flip) when `inward`."""
    obj = box(name, 1.0, rgb, (0, 0, dims[2] / 2), cuts=cuts, scale=dims)
    if inward:
        flip_normals(obj)
    return obj


def area(name, location, power, shape="SQUARE", size=1.0, size_y=None, direction=(0, 0, -1)):
    props = {"shape": shape, "size": size}
    if size_y is not None:
        props["size_y"] = size_y
    return bench_scenes.lamp(name, "AREA", location, power, direction=direction, **props)


def point(name, location, power, radius=0.0):
    return bench_scenes.lamp(name, "POINT", location, power, radius=radius)


def spot(name, location, power, direction, size_deg, blend, radius=0.1):
    return bench_scenes.lamp(name, "SPOT", location, power, radius=radius, direction=direction,
                             spot_size=math.radians(size_deg), spot_blend=blend)


def sun(direction, strength=3.0, angle_deg=5.0, name="sun"):
    return bench_scenes.sun_lamp(name, direction, strength, angle_deg)


def world(rgb=(0, 0, 0), strength=1.0):
    return bench_scenes.set_world(rgb, strength)


def yaw(rng, spread=0.4):
    return float(rng.uniform(-spread, spread))


def jitter(rng, amount=0.05):
    return float(rng.uniform(-amount, amount))


def describe(name, objects, notes, classes, samples):
    desc = bench_scenes._describe(name, {}, objects, notes)
    desc["classes"] = list(classes)
    desc["samples"] = int(samples)
    return desc


# ------------------------------------------------------------------------------------------ Suzanne
def _suzanne_lights(rng):
    sun((0.45 + jitter(rng), 0.55, -0.7), 3.0, 5.0)
    point("lamp", (-1.3, -1.1, 2.0), 200.0, radius=0.1)
    world(SKY, 0.5)


@scene("suzanne_level0_flat", levels=0, live=True, shading="flat")
@scene("suzanne_level0_smooth", levels=0, live=True, shading="smooth")
@scene("suzanne_subsurf1_live_smooth", levels=1, live=True, shading="smooth")
@scene("suzanne_subsurf1_live_flat", levels=1, live=True, shading="flat")
@scene("suzanne_subsurf1_applied_smooth", levels=1, live=False, shading="smooth")
@scene("suzanne_subsurf2_live_smooth", levels=2, live=True, shading="smooth")
def suzanne(name, rng, levels, live, shading):
    """Add > Monkey (size 1) floating 0.5 m over a 4 m grid ground (16 x 16), turned towards the light,
    with a Subdivision Surface of `levels` live or applied, shaded smooth or flat; a sun 5 degrees
    wide, a 200 W point lamp of radius 0.1 m, a sky of strength 0.5."""
    g = ground(rgb=(0.5, 0.45, 0.35))
    head = add(bpy.ops.mesh.primitive_monkey_add, "suzanne", diffuse("skin", (0.8, 0.55, 0.4)), shading=shading,
               size=1.0, location=(0, 0, 1.0), rotation=(0, 0, math.pi + 0.5 + yaw(rng, 0.2)))
    if levels:
        subsurf(head, levels, apply=not live)
    rest_on(head, 0.5)
    _suzanne_lights(rng)
    how = f"Subdivision Surface level {levels} {'live' if live else 'applied'}" if levels else "no modifier"
    return describe(name, [g, head], [f"Suzanne: {how}, shaded {shading}", "floats 0.5 m over the ground"],
                    ["modifiers"] if levels else ["primitives"], OPEN)


@scene("suzanne_half_mirror_subsurf_live")
def suzanne_mirror(name, rng):
    """Half a Suzanne (the vertices at x < 0 deleted) with a live Mirror (X, clipping) and a live
    Subdivision Surface level 1, smooth, as Suzanne's scenes; only the half's corners are baked."""
    g = ground(rgb=(0.5, 0.45, 0.35))
    head = add(bpy.ops.mesh.primitive_monkey_add, "suzanne_half", diffuse("skin", (0.8, 0.55, 0.4)), shading="smooth",
               size=1.0, location=(0, 0, 1.0))
    edit(head, lambda bm: bmesh.ops.delete(bm, geom=[v for v in bm.verts if v.co.x < -1e-4], context="VERTS"))
    modifier(head, "MIRROR", use_clip=True)
    subsurf(head, 1)
    head.rotation_euler = (0, 0, math.pi + 0.5 + yaw(rng, 0.2))
    rest_on(head, 0.5)
    _suzanne_lights(rng)
    return describe(name, [g, head], ["half Suzanne + Mirror (live) + Subdivision 1 (live)"], ["modifiers"], OPEN)


# ------------------------------------------------------------------------------------------ spheres
@scene("uvsphere_on_ground_area_square")
def uvsphere_on_ground(name, rng):
    """UV sphere (32 x 16, r 0.4 m, smooth) resting on a 4 m grid ground at one point; a 1 m square
    area light (150 W) 1.8 m up, tilted; black world."""
    g = ground()
    s = uv_sphere("sphere", 0.4, (0.8, 0.8, 0.8), (jitter(rng, 0.2), jitter(rng, 0.2), 0.4))
    area("area", (0.8, -0.6, 1.8), 150.0, "SQUARE", 1.0, direction=(-0.3, 0.25, -1.0))
    world()
    return describe(name, [g, s], ["sphere touches the ground at its lowest point"], ["contact", "lights"], HALF_OPEN)


@scene("icosphere_flat_on_box_sun_sharp_sky")
def icosphere_on_box(name, rng):
    """Ico sphere (2 subdivisions, r 0.3 m, flat) resting on a 0.6 m cube (subdivided 3 cuts) standing
    on the ground; a sun without angle (0 degrees, hard shadows) and a sky."""
    g = ground()
    b = box("pedestal", 0.6, (0.35, 0.45, 0.6), (0, 0, 0.3), cuts=3, rotation=(0, 0, yaw(rng)))
    s = add(bpy.ops.mesh.primitive_ico_sphere_add, "icosphere", diffuse("ico", (0.8, 0.3, 0.2)), shading="flat",
            subdivisions=2, radius=0.3, location=(jitter(rng), jitter(rng), 0.9))
    rest_on(s, 0.6)
    sun((0.5, 0.35, -0.8), 3.0, 0.0)
    world(SKY, 1.0)
    return describe(name, [g, b, s], ["ico sphere's lowest vertex on the cube's top", "sun angle 0"],
                    ["contact", "lights"], OPEN)


@scene("uvsphere_sunk_in_floor_point_no_radius")
def uvsphere_sunk(name, rng):
    """UV sphere (r 0.4 m) sunk 0.25 m into the ground (intersecting it); a 150 W point lamp of radius 0."""
    g = ground()
    s = uv_sphere("sphere", 0.4, (0.3, 0.7, 0.4), (jitter(rng), jitter(rng), 0.15))
    point("lamp", (1.0, -0.8, 1.6), 150.0, radius=0.0)
    world()
    return describe(name, [g, s], ["sphere intersects the ground (0.25 m below it)", "point lamp radius 0"],
                    ["contact", "lights"], HALF_OPEN)


@scene("sphere_gap_3cm_over_floor_sun")
def sphere_gap(name, rng):
    """UV sphere (r 0.35 m) floating 3 cm above the ground; sun 2 degrees and sky."""
    g = ground()
    s = uv_sphere("sphere", 0.35, (0.75, 0.75, 0.7), (jitter(rng), jitter(rng), 0.38))
    sun((0.3, 0.4, -0.85), 3.0, 2.0)
    world(SKY, 1.0)
    return describe(name, [g, s], ["3 cm gap between the sphere and the ground"], ["gap"], OPEN)


# ------------------------------------------------------------------------------------------ cylinders, cones
@scene("cylinder_ngon_caps_spot_blend")
def cylinder_spot(name, rng):
    """Cylinder (32 sides, n-gon caps, r 0.3 m, 1 m high, smooth by angle 30 degrees) standing on the
    ground; a spot (300 W, 45 degree cone, blend 0.3, radius 0.1 m) from above and aside."""
    g = ground()
    c = add(bpy.ops.mesh.primitive_cylinder_add, "cylinder", diffuse("cyl", (0.3, 0.6, 0.3)), shading=math.radians(30),
            vertices=32, radius=0.3, depth=1.0, location=(jitter(rng), jitter(rng), 0.5))
    spot("spot", (1.2, -1.0, 2.2), 300.0, (-0.45, 0.4, -0.8), 45.0, 0.3)
    world()
    return describe(name, [g, c], ["n-gon caps; bottom cap coincident with the ground"], ["primitives", "lights"],
                    HALF_OPEN)


@scene("cone_ngon_base_flat_sun_sharp")
def cone_sun(name, rng):
    """Cone (32 sides, n-gon base, r 0.4 m, 0.9 m high, flat) on the ground; sun 0 degrees and sky."""
    g = ground()
    c = add(bpy.ops.mesh.primitive_cone_add, "cone", diffuse("cone", (0.8, 0.6, 0.2)), shading="flat",
            vertices=32, radius1=0.4, depth=0.9, location=(jitter(rng), jitter(rng), 0.45))
    sun((-0.4, 0.5, -0.75), 3.0, 0.0)
    world(SKY, 0.8)
    return describe(name, [g, c], ["n-gon base on the ground", "apex: 32 triangles"], ["primitives", "lights"], OPEN)


@scene("cylinder_lying_line_contact_point_radius")
def cylinder_lying(name, rng):
    """Cylinder (24 sides, r 0.25 m, 1.2 m long, smooth by angle) lying on its side: it touches the
    ground along a line (an edge of its side); a 200 W point lamp of radius 0.25 m."""
    g = ground()
    c = add(bpy.ops.mesh.primitive_cylinder_add, "cylinder", diffuse("cyl", (0.6, 0.6, 0.75)), shading=math.radians(30),
            vertices=24, radius=0.25, depth=1.2, location=(0, 0, 0.5), rotation=(0, math.pi / 2, yaw(rng)))
    c.rotation_euler.x = math.pi / 24          # a side face's edge (not a face) lowest
    rest_on(c, 0.0)
    point("lamp", (0.4, -1.0, 1.5), 200.0, radius=0.25)
    world()
    return describe(name, [g, c], ["touches the ground along one edge of its side"], ["contact", "lights"], HALF_OPEN)


@scene("cylinder_sunk_in_floor_area_rectangle")
def cylinder_sunk(name, rng):
    """Cylinder (32 sides, r 0.3 m, 1 m) sunk 0.25 m into the ground; a rectangular area light
    1.2 x 0.4 m, 200 W."""
    g = ground()
    c = add(bpy.ops.mesh.primitive_cylinder_add, "cylinder", diffuse("cyl", (0.7, 0.4, 0.3)), shading=math.radians(30),
            vertices=32, radius=0.3, depth=1.0, location=(jitter(rng), jitter(rng), 0.25))
    area("area", (-0.7, 0.6, 1.7), 200.0, "RECTANGLE", 1.2, 0.4, direction=(0.35, -0.3, -1.0))
    world()
    return describe(name, [g, c], ["bottom cap 0.25 m below the ground"], ["contact", "lights"], HALF_OPEN)


# ------------------------------------------------------------------------------------------ cubes
@scene("cube_single_quads_on_grid_sun")
def cube_single(name, rng):
    """The default cube (6 single quads, 24 corners, edge 1 m) standing on a grid ground; sun 5 degrees, sky."""
    g = ground()
    c = box("cube", 1.0, (0.7, 0.7, 0.75), (jitter(rng), jitter(rng), 0.5), rotation=(0, 0, yaw(rng)))
    sun((0.45, 0.6, -0.66), 3.0, 5.0)
    world(SKY, 1.0)
    return describe(name, [g, c], ["cube faces are single quads: a corner stands for a whole face"],
                    ["primitives"], OPEN)


@scene("single_quad_ground_and_cubes_area")
def single_quads(name, rng):
    """Everything single quads: Add > Plane (4 m, one quad) as the ground, two default cubes (0.6 m and
    0.4 m) on it; a 1 m square area light 150 W; black world."""
    g = add(bpy.ops.mesh.primitive_plane_add, "ground", diffuse("ground", (0.5, 0.5, 0.5)), size=4.0)
    a = box("cube_a", 0.6, (0.6, 0.3, 0.3), (-0.4, 0.1, 0.3), rotation=(0, 0, yaw(rng)))
    b = box("cube_b", 0.4, (0.3, 0.3, 0.6), (0.5, -0.3, 0.2), rotation=(0, 0, yaw(rng)))
    area("area", (0.2, -0.4, 1.8), 150.0, "SQUARE", 1.0)
    world()
    return describe(name, [g, a, b], ["ground: 4 corners at +-2 m", "cube bottoms on the ground"],
                    ["primitives", "contact"], HALF_OPEN)


@scene("cube_bevel_live_area_disk")
def cube_bevel_live(name, rng):
    """Cube 0.8 m with a live Bevel (width 0.08 m, 3 segments) on the ground; a disk area light 0.8 m, 200 W."""
    g = ground()
    c = box("cube", 0.8, (0.7, 0.7, 0.75), (jitter(rng), jitter(rng), 0.4), rotation=(0, 0, yaw(rng)))
    modifier(c, "BEVEL", width=0.08, segments=3)
    area("disk", (0.6, -0.8, 1.8), 200.0, "DISK", 0.8, direction=(-0.3, 0.4, -1.0))
    world()
    return describe(name, [g, c], ["Bevel live: 24 original corners, the evaluated mesh has the rounded edges"],
                    ["modifiers"], HALF_OPEN)


@scene("cube_bevel_applied_autosmooth_area_ellipse")
def cube_bevel_applied(name, rng):
    """Cube 0.8 m with a Bevel (0.08 m, 3 segments) applied, smooth by angle 30 degrees, on the ground;
    an elliptic area light 1.0 x 0.5 m, 200 W."""
    g = ground()
    c = box("cube", 0.8, (0.7, 0.7, 0.75), (jitter(rng), jitter(rng), 0.4), rotation=(0, 0, yaw(rng)))
    modifier(c, "BEVEL", apply=True, width=0.08, segments=3)
    _activate(c)
    bpy.ops.object.shade_smooth_by_angle(angle=math.radians(30))
    area("ellipse", (-0.6, -0.7, 1.8), 200.0, "ELLIPSE", 1.0, 0.5, direction=(0.3, 0.4, -1.0))
    world()
    return describe(name, [g, c], ["Bevel applied: rounded edges are real faces"], ["modifiers", "lights"], HALF_OPEN)


@scene("cube_subsurf2_live_on_ground_area")
def cube_subsurf(name, rng):
    """Cube 0.8 m (subdivided 1 cut) with a live Subdivision Surface level 2, smooth, resting on the
    ground (a rounded blob); a 1 m square area light 150 W."""
    g = ground()
    c = box("blob", 0.8, (0.3, 0.5, 0.8), (jitter(rng), jitter(rng), 0.4), cuts=1, shading="smooth")
    subsurf(c, 2)
    rest_on(c, 0.0)
    area("area", (0.7, -0.5, 1.8), 150.0, "SQUARE", 1.0, direction=(-0.3, 0.25, -1.0))
    world()
    return describe(name, [g, c], ["original corners lie outside the subdivided surface"], ["modifiers"], HALF_OPEN)


# ------------------------------------------------------------------------------------------ open meshes
@scene("box_open_bottom_in_room_area")
def box_open_bottom(name, rng):
    """A room 4 x 4 x 2.5 m (scaled cube, 5 cuts, normals flipped inward), a 0.8 m box without its
    bottom faces (cube subdivided 3 cuts, the faces facing down deleted; normals outward) standing on
    the floor, a 1 m square area light 300 W under the ceiling; closed."""
    r = room("room", (4.0, 4.0, 2.5), 5, (0.75, 0.72, 0.68))
    b = box("open_box", 0.8, (0.6, 0.35, 0.25), (0.4 + jitter(rng), 0.2, 0.4), cuts=3, rotation=(0, 0, yaw(rng)))
    delete_faces(b, lambda c, n: n.z < -0.9)
    area("area", (0, 0, 2.45), 300.0, "SQUARE", 1.0)
    world()
    return describe(name, [r, b], ["open box: 5 sides, no bottom; its inside is dark"], ["open", "room"], CLOSED)


@scene("lampshade_open_cone_point")
def lampshade(name, rng):
    """A lamp shade: an open truncated cone (Add > Cone, 32 sides, r 0.35 / 0.2 m, 0.35 m high, no cap,
    smooth) around a 60 W point lamp (radius 0.05 m) 1.2 m over the ground, a back wall 1 m behind."""
    g = ground(size=4.0, quads=16)
    w = wall("wall", 4.0, 16, 1.0, (0.8, 0.8, 0.75))
    shade = add(bpy.ops.mesh.primitive_cone_add, "shade", diffuse("shade", (0.9, 0.85, 0.7)), shading="smooth",
                vertices=32, radius1=0.35, radius2=0.2, depth=0.35, end_fill_type="NOTHING",
                location=(jitter(rng), jitter(rng), 1.2))
    point("bulb", (shade.location.x, shade.location.y, 1.2), 60.0, radius=0.05)
    world()
    return describe(name, [g, w, shade], ["shade: open at both ends, seen from outside and inside"],
                    ["open", "lights"], HALF_OPEN)


@scene("plane_both_sides_sun_behind_area_front")
def plane_both_sides(name, rng):
    """A vertical plane (Grid 1.5 m, 6 x 6) standing on the ground: its front (normal side) faces a
    square area light (100 W), its back the sun (strength 3, 3 degrees); sky 0.3."""
    g = ground()
    p = add(bpy.ops.mesh.primitive_grid_add, "panel", diffuse("panel", (0.8, 0.8, 0.8)), x_subdivisions=6,
            y_subdivisions=6, size=1.5, location=(0, 0, 0.75), rotation=(math.pi / 2, 0, yaw(rng, 0.2)))
    area("area", (0, -1.5, 1.0), 100.0, "SQUARE", 0.8, direction=(0, 1, -0.2))
    sun((0.1, -0.6, -0.8), 3.0, 3.0)
    world(SKY, 0.3)
    return describe(name, [g, p], ["panel normal -y toward the area light; the sun lights its back (+y)"],
                    ["open"], OPEN)


@scene("plane_solidify_live_tilted_sun")
def plane_solidify(name, rng):
    """A tilted board: Grid 1.2 m (6 x 6) with a live Solidify (0.05 m) floating 0.6 m up; sun 3 degrees, sky."""
    g = ground()
    p = add(bpy.ops.mesh.primitive_grid_add, "board", diffuse("board", (0.7, 0.5, 0.3)), x_subdivisions=6,
            y_subdivisions=6, size=1.2, location=(0, 0, 1.0), rotation=(0.6, 0, yaw(rng)))
    modifier(p, "SOLIDIFY", thickness=0.05)
    rest_on(p, 0.6)
    sun((0.3, 0.5, -0.8), 3.0, 3.0)
    world(SKY, 1.0)
    return describe(name, [g, p], ["Solidify live: the original is one sheet, the render a 5 cm slab"],
                    ["modifiers", "open"], OPEN)


# ------------------------------------------------------------------------------------------ contacts
@scene("cubes_stacked_face_contact_area_rectangle")
def cubes_stacked(name, rng):
    """A 0.8 m cube on the ground and a 0.5 m cube standing on it, turned 25 degrees (face contact),
    both subdivided 3 cuts; a rectangular area light 1 x 0.5 m, 200 W."""
    g = ground()
    a = box("lower", 0.8, (0.7, 0.65, 0.6), (0, 0, 0.4), cuts=3, rotation=(0, 0, yaw(rng, 0.1)))
    b = box("upper", 0.5, (0.3, 0.45, 0.7), (0.1, -0.05, 1.05), cuts=3, rotation=(0, 0, 0.44 + yaw(rng, 0.1)))
    area("area", (0.9, -0.9, 2.0), 200.0, "RECTANGLE", 1.0, 0.5, direction=(-0.4, 0.4, -1.0))
    world()
    return describe(name, [g, a, b], ["upper cube's bottom lies on the lower one's top (face contact)"],
                    ["contact"], HALF_OPEN)


@scene("cube_on_edge_sun_sky")
def cube_on_edge(name, rng):
    """A 0.8 m cube (3 cuts) turned 45 degrees about x so one edge rests on the ground; sun 2 degrees, sky."""
    g = ground()
    c = box("cube", 0.8, (0.7, 0.7, 0.75), (0, 0, 0.6), cuts=3, rotation=(math.pi / 4, 0, yaw(rng)))
    rest_on(c, 0.0)
    sun((0.5, 0.45, -0.75), 3.0, 2.0)
    world(SKY, 1.0)
    return describe(name, [g, c], ["one edge on the ground"], ["contact"], OPEN)


@scene("cube_on_vertex_spot")
def cube_on_vertex(name, rng):
    """A 0.7 m cube (3 cuts) balanced on one vertex (its diagonal vertical); a spot 300 W, 40 degrees,
    blend 0.15, radius 0.05 m, from above."""
    g = ground()
    c = box("cube", 0.7, (0.8, 0.5, 0.3), (0, 0, 0.7), cuts=3,
            rotation=(math.radians(45), math.atan(1 / math.sqrt(2)), yaw(rng)))
    rest_on(c, 0.0)
    spot("spot", (0.8, -0.9, 2.4), 300.0, (-0.3, 0.35, -1.0), 40.0, 0.15, radius=0.05)
    world()
    return describe(name, [g, c], ["one vertex on the ground (point contact)"], ["contact", "lights"], HALF_OPEN)


@scene("cubes_intersecting_point_radius")
def cubes_intersecting(name, rng):
    """Two 0.6 m cubes (3 cuts) interpenetrating (the second turned 30 degrees, 0.3 m into the first) on
    the ground; a 150 W point lamp of radius 0.1 m."""
    g = ground()
    a = box("cube_a", 0.6, (0.7, 0.3, 0.3), (-0.15, 0, 0.3), cuts=3)
    b = box("cube_b", 0.6, (0.3, 0.3, 0.7), (0.25, 0.1, 0.3), cuts=3, rotation=(0, 0, 0.52 + yaw(rng, 0.1)))
    point("lamp", (0.9, -1.1, 1.6), 150.0, radius=0.1)
    world()
    return describe(name, [g, a, b], ["the cubes intersect each other; both bottoms on the ground"],
                    ["contact"], HALF_OPEN)


# ------------------------------------------------------------------------------------------ gaps
@scene("cabinet_gap_1cm_area", gap=0.01)
@scene("cabinet_gap_5cm_area", gap=0.05)
@scene("cabinet_gap_10cm_area", gap=0.10)
def cabinet_gap(name, rng, gap):
    """A cabinet (default cube scaled to 0.8 x 0.45 x 1.6 m, scale applied, 3 cuts) standing on a
    3 m floor (12 x 12) `gap` m in front of a wall (Grid 3 m, 12 x 12, normal toward the room); a 1 m
    square area light (200 W) 2.4 m up in front; black world."""
    f = ground(size=3.0, quads=12, rgb=(0.55, 0.5, 0.45), name="floor")
    w = wall("wall", 3.0, 12, 1.0, (0.8, 0.8, 0.78))
    c = box("cabinet", 1.0, (0.45, 0.3, 0.2), (jitter(rng, 0.1), 1.0 - gap - 0.225, 0.8), cuts=3,
            scale=(0.8, 0.45, 1.6))
    area("area", (0.2, -0.3, 2.4), 200.0, "SQUARE", 1.0, direction=(0, 0.35, -1.0))
    world()
    return describe(name, [f, w, c], [f"{100 * gap:.0f} cm between the cabinet's back and the wall"],
                    ["gap"], HALF_OPEN)


@scene("shelf_unapplied_scale_gap_2cm_spot")
def shelf_gap(name, rng):
    """A shelf board (default cube with an UNAPPLIED scale 1.2 x 0.3 x 0.04) 2 cm in front of a wall and
    a box (cube 0.4 m, 2 cuts) under it on the floor; a spot 200 W, 60 degrees, blend 0.5."""
    f = ground(size=3.0, quads=12, rgb=(0.55, 0.5, 0.45), name="floor")
    w = wall("wall", 3.0, 12, 1.0, (0.8, 0.8, 0.78))
    s = add(bpy.ops.mesh.primitive_cube_add, "shelf", diffuse("shelf", (0.6, 0.45, 0.3)), size=1.0,
            location=(jitter(rng), 1.0 - 0.02 - 0.15, 1.0))
    s.scale = (1.2, 0.3, 0.04)                 # as modelled in object mode, not applied
    b = box("box", 0.4, (0.3, 0.5, 0.4), (0.1 + jitter(rng), 0.5, 0.2), cuts=2)
    spot("spot", (0.3, -0.8, 2.2), 200.0, (-0.1, 0.8, -0.6), 60.0, 0.5, radius=0.05)
    world()
    return describe(name, [f, w, s, b], ["shelf: non-uniform object scale not applied (corner weights approximate)",
                                         "2 cm gap to the wall"], ["gap", "lights"], HALF_OPEN)


# ------------------------------------------------------------------------------------------ rooms
@scene("room_inward_normals_point_radius", inward=True)
@scene("room_outward_normals_point_radius", inward=False)
def room_point(name, rng, inward):
    """A closed room 4 x 3 x 2.5 m (scaled default cube, 5 cuts), normals flipped inward or left
    outward (as the cube came), with an ico sphere (r 0.4, 2 subdivisions, smooth) and a 0.6 m box
    (2 cuts) on the floor; a 300 W point lamp of radius 0.2 m under the ceiling; closed."""
    r = room("room", (4.0, 3.0, 2.5), 5, (0.75, 0.72, 0.68), inward=inward)
    s = add(bpy.ops.mesh.primitive_ico_sphere_add, "ball", diffuse("ball", (0.8, 0.3, 0.2)), shading="smooth",
            subdivisions=2, radius=0.4, location=(-0.7 + jitter(rng), 0.3, 0.4))
    rest_on(s, 0.0)
    b = box("box", 0.6, (0.3, 0.45, 0.65), (0.8, -0.4 + jitter(rng), 0.3), cuts=2, rotation=(0, 0, yaw(rng)))
    point("lamp", (0.2, 0.1, 2.2), 300.0, radius=0.2)
    world()
    side = "inward" if inward else "outward (Cycles' reference bakes the side the normals point to: outside)"
    desc = describe(name, [r, s, b], [f"room normals {side}"], ["room"], CLOSED)
    if not inward:
        # the inside the user sees is the inward room's front: Cycles shades both sides of a diffuse surface
        # alike, so that scene's reference of "room" is this room's inside (matched by face and vertex)
        desc["inside_reference"] = {"scene": "room_inward_normals_point_radius", "objects": ["room"]}
    return desc


@scene("room_ceiling_area_ellipse_furnished")
def room_ellipse(name, rng):
    """A room 4 x 4 x 2.5 m (normals inward, 5 cuts) with a table (scaled cube top on four cube legs,
    one object) and a smooth UV sphere on it; an elliptic ceiling area light 1.2 x 0.6 m, 300 W; closed."""
    r = room("room", (4.0, 4.0, 2.5), 5, (0.75, 0.72, 0.68))
    top = box("table", 1.0, (0.55, 0.35, 0.2), (0.3, 0.2, 0.72), cuts=2, scale=(1.2, 0.7, 0.05))
    legs = [box(f"leg{k}", 1.0, None, (0.3 + dx, 0.2 + dy, 0.3475), scale=(0.05, 0.05, 0.695),
                material=top.data.materials[0])
            for k, (dx, dy) in enumerate(((-0.55, -0.3), (0.55, -0.3), (-0.55, 0.3), (0.55, 0.3)))]
    _activate(top)
    for leg in legs:
        leg.select_set(True)
    bpy.ops.object.join()                     # Ctrl+J: one object "table"
    s = uv_sphere("sphere", 0.2, (0.8, 0.8, 0.8), (0.3 + jitter(rng), 0.2, 0.945))
    area("ellipse", (0, 0, 2.45), 300.0, "ELLIPSE", 1.2, 0.6)
    world()
    return describe(name, [r, top, s], ["table: top and legs joined (legs touch the top and the floor)",
                                        "sphere rests on the table"], ["room", "contact", "lights"], CLOSED)


# ------------------------------------------------------------------------------------------ emitters
@scene("emitter_small_sphere_in_room")
def emitter_small(name, rng):
    """A room 3 x 3 x 2.5 m (normals inward, 5 cuts) lit only by a small emitting ico sphere (r 0.08 m,
    Emission 60) hanging at 2 m; a 0.5 m box (2 cuts) on the floor; closed."""
    r = room("room", (3.0, 3.0, 2.5), 5, (0.75, 0.72, 0.68))
    e = add(bpy.ops.mesh.primitive_ico_sphere_add, "bulb", emission("bulb", 60.0), shading="smooth",
            subdivisions=2, radius=0.08, location=(jitter(rng, 0.2), jitter(rng, 0.2), 2.0))
    b = box("box", 0.5, (0.3, 0.45, 0.65), (0.5, 0.3, 0.25), cuts=2, rotation=(0, 0, yaw(rng)))
    world()
    return describe(name, [r, b], ["the only light: an emitting mesh of 0.08 m radius (tiny share of the area)",
                                   f"bulb not baked ({len(e.data.polygons)} faces)"], ["emitters", "room"], CLOSED)


@scene("emitter_large_panel_over_floor")
def emitter_large(name, rng):
    """Issue 18 #4: an emitting 0.6 m square (Add > Plane, one quad, normal down, Emission 5) 0.8 m over
    a 2 m floor (Grid 20 x 20) with a 0.3 m cube (2 cuts) on it; black world."""
    f = ground(size=2.0, quads=20, rgb=(0.6, 0.6, 0.6), name="floor")
    e = add(bpy.ops.mesh.primitive_plane_add, "panel", emission("panel", 5.0), size=0.6,
            location=(jitter(rng), jitter(rng), 0.8), rotation=(math.pi, 0, 0))
    b = box("cube", 0.3, (0.7, 0.4, 0.3), (0.45, -0.3, 0.15), cuts=2, rotation=(0, 0, yaw(rng)))
    world()
    return describe(name, [f, b], [f"panel: {0.36 / (4 + 0.54 + 0.36):.0%} of the scene's area, emits both faces",
                                   "panel not baked"], ["emitters"], HALF_OPEN)


@scene("emitter_neon_strip_on_wall")
def emitter_strip(name, rng):
    """A neon strip: a long thin emitting box (cube scaled 1.5 x 0.03 x 0.03, applied, Emission 20) on a
    wall 1.6 m up, a floor and a 0.5 m cube (2 cuts); black world."""
    f = ground(size=3.0, quads=12, rgb=(0.55, 0.5, 0.45), name="floor")
    w = wall("wall", 3.0, 12, 1.0, (0.8, 0.8, 0.78))
    add(bpy.ops.mesh.primitive_cube_add, "neon", emission("neon", 20.0, (1.0, 0.6, 0.4)), size=1.0,
        location=(jitter(rng), 1.0 - 0.015, 1.6))
    neon = bpy.data.objects["neon"]
    neon.scale = (1.5, 0.03, 0.03)
    apply_transform(neon)
    b = box("cube", 0.5, (0.4, 0.6, 0.7), (0.2, 0.4, 0.25), cuts=2, rotation=(0, 0, yaw(rng)))
    world()
    return describe(name, [f, w, b], ["neon touches the wall; orange emission"], ["emitters", "contact"], HALF_OPEN)


# ------------------------------------------------------------------------------------------ world, materials
@scene("world_only_sky_objects")
def world_only(name, rng):
    """Only the world lights it (Background (0.6, 0.7, 0.9) strength 1): a Suzanne (no modifier, smooth)
    sitting on the ground and a 0.6 m cube (2 cuts) beside it."""
    g = ground()
    h = add(bpy.ops.mesh.primitive_monkey_add, "suzanne", diffuse("skin", (0.8, 0.8, 0.8)), shading="smooth",
            size=0.8, location=(-0.4, 0, 0.5), rotation=(0, 0, math.pi + yaw(rng)))
    rest_on(h, 0.0, sink=0.02)
    c = box("cube", 0.6, (0.7, 0.5, 0.3), (0.6, 0.2, 0.3), cuts=2, rotation=(0, 0, yaw(rng)))
    world((0.6, 0.7, 0.9), 1.0)
    return describe(name, [g, h, c], ["Suzanne sunk 2 cm into the ground", "sky only"], ["lights", "contact"], OPEN)


@scene("colour_bleeding_corner_area")
def colour_bleeding(name, rng):
    """An open corner: white floor (3 m, 12 x 12), a red wall behind and a green wall on the left (Grids),
    a white 0.6 m cube (2 cuts) near them; a 1 m square area light 200 W; black world."""
    f = ground(size=3.0, quads=12, rgb=(0.8, 0.8, 0.8), name="floor")
    back = wall("red_wall", 3.0, 12, 1.5, (0.8, 0.1, 0.08))
    left = add(bpy.ops.mesh.primitive_grid_add, "green_wall", diffuse("green_wall", (0.1, 0.7, 0.1)),
               x_subdivisions=12, y_subdivisions=12, size=3.0, location=(-1.5, 0, 1.5),
               rotation=(0, math.pi / 2, 0))
    c = box("cube", 0.6, (0.8, 0.8, 0.8), (-0.6, 0.8, 0.3), cuts=2, rotation=(0, 0, yaw(rng)))
    area("area", (0.4, -0.2, 2.2), 200.0, "SQUARE", 1.0, direction=(-0.2, 0.2, -1.0))
    world()
    return describe(name, [f, back, left, c], ["walls meet the floor and each other at edges"],
                    ["materials", "contact"], HALF_OPEN)


def _gradient_pixels(n=64):
    y, x = np.mgrid[0:n, 0:n] / (n - 1.0)
    r = 0.25 + 0.6 * x
    g = 0.3 + 0.4 * (0.5 + 0.5 * np.sin(2 * np.pi * y))
    b = 0.7 - 0.5 * x * y
    return np.clip(np.stack([r, g, b], axis=2), 0, 1)


def _checker_pixels(n=64, cells=5):
    y, x = np.mgrid[0:n, 0:n]
    on = ((x * cells // n) + (y * cells // n)) % 2 == 0
    c = np.where(on[..., None], np.array([0.9, 0.85, 0.8]), np.array([0.15, 0.2, 0.35]))
    return c


@scene("texture_gradient_ground_sphere_sun")
def texture_gradient(name, rng):
    """A ground with a smooth image texture (64 x 64 px, colour gradient) on its UVs, a UV sphere
    (r 0.4, smooth) resting on it; sun 3 degrees and sky."""
    g = ground(material=image_material("gradient", _gradient_pixels()))
    s = uv_sphere("sphere", 0.4, (0.8, 0.8, 0.8), (jitter(rng, 0.2), jitter(rng, 0.2), 0.4))
    sun((0.4, 0.5, -0.75), 3.0, 3.0)
    world(SKY, 0.8)
    return describe(name, [g, s], ["ground albedo varies smoothly across its UVs"], ["materials"], OPEN)


@scene("texture_checker_ground_cube_point")
def texture_checker(name, rng):
    """A ground with a 5 x 5 checker image (64 x 64 px, cells not aligned with the 16 x 16 faces), a
    default cube 0.6 m (2 cuts) on it; a 200 W point lamp of radius 0.1 m."""
    g = ground(material=image_material("checker", _checker_pixels()))
    c = box("cube", 0.6, (0.7, 0.7, 0.7), (jitter(rng), jitter(rng), 0.3), cuts=2, rotation=(0, 0, yaw(rng)))
    point("lamp", (0.8, -0.9, 1.6), 200.0, radius=0.1)
    world()
    return describe(name, [g, c], ["Cycles reads the checker at each corner, a face may straddle cells"],
                    ["materials"], HALF_OPEN)


# ------------------------------------------------------------------------------------------ modifiers, instances
@scene("array_column_live_sun")
def array_column(name, rng):
    """A column: a cylinder segment (16 sides, r 0.15 m, 0.5 m, smooth by angle) with a live Array
    (count 4, relative offset z 1) standing on the ground; sun 3 degrees, sky."""
    g = ground()
    c = add(bpy.ops.mesh.primitive_cylinder_add, "column", diffuse("column", (0.8, 0.78, 0.7)), shading=math.radians(30),
            vertices=16, radius=0.15, depth=0.5, location=(jitter(rng), jitter(rng), 0.25))
    modifier(c, "ARRAY", count=4, relative_offset_displace=(0, 0, 1))
    sun((0.5, 0.3, -0.8), 3.0, 3.0)
    world(SKY, 1.0)
    return describe(name, [g, c], ["Array live: the original segment's corners are the first copy's",
                                   "copies' caps coincide"], ["modifiers"], OPEN)


@scene("linked_duplicates_icospheres_sun")
def linked_duplicates(name, rng):
    """Three linked duplicates (Alt+D: one mesh) of a smooth ico sphere (r 0.3, 2 subdivisions) resting on
    the ground in a row; sun 5 degrees, sky. Baked: the ground and the first sphere (the mesh is shared,
    so it holds one set of corner values)."""
    g = ground()
    a = add(bpy.ops.mesh.primitive_ico_sphere_add, "ball", diffuse("ball", (0.7, 0.7, 0.3)), shading="smooth",
            subdivisions=2, radius=0.3, location=(-0.8, 0, 0.3))
    rest_on(a, 0.0)
    for k, x in enumerate((0.0, 0.8)):
        d = a.copy()                          # linked duplicate: same mesh data
        d.name = f"ball_dup{k + 1}"
        d.location = (x, jitter(rng, 0.1), a.location.z)
        d.rotation_euler = (0, 0, yaw(rng))
        bpy.context.scene.collection.objects.link(d)
    sun((0.2, 0.6, -0.75), 3.0, 5.0)
    world(SKY, 1.0)
    return describe(name, [g, a], ["two more objects share the sphere's mesh"], ["instances"], OPEN)


@scene("collection_instances_chairs_area")
def collection_instances(name, rng):
    """A 'chair' collection (seat: cube scaled 0.45 x 0.45 x 0.05 at 0.45 m on four thin legs; back:
    cube 0.45 x 0.05 x 0.5), excluded from the view layer, instanced three times by empties (Add >
    Collection Instance) around a baked pillar (cube 0.4 x 0.4 x 1.2, 2 cuts); a 1 m square area light
    250 W. Baked: the ground and the pillar (instances cannot hold attributes)."""
    g = ground()
    chair = bpy.data.collections.new("chair")
    bpy.context.scene.collection.children.link(chair)
    wood = diffuse("wood", (0.55, 0.35, 0.2))
    parts = [box("seat", 1.0, None, (0, 0, 0.45), scale=(0.45, 0.45, 0.05), material=wood),
             box("back", 1.0, None, (0, 0.2, 0.725), scale=(0.45, 0.05, 0.5), material=wood)]
    for k, (dx, dy) in enumerate(((-0.2, -0.2), (0.2, -0.2), (-0.2, 0.2), (0.2, 0.2))):
        parts.append(box(f"leg{k}", 1.0, None, (dx, dy, 0.2125), scale=(0.04, 0.04, 0.425), material=wood))
    for p in parts:
        bpy.context.scene.collection.objects.unlink(p)
        chair.objects.link(p)
    bpy.context.view_layer.layer_collection.children[chair.name].exclude = True
    for k, (x, y, rz) in enumerate(((-0.7, -0.1, 0.3), (0.7, 0.1, -0.4), (0.0, -0.8, 1.5))):
        e = bpy.data.objects.new(f"chair_instance{k}", None)
        e.instance_type = "COLLECTION"
        e.instance_collection = chair
        e.location = (x + jitter(rng, 0.03), y, 0.0)
        e.rotation_euler = (0, 0, rz + yaw(rng, 0.1))
        bpy.context.scene.collection.objects.link(e)
    pillar = box("pillar", 1.0, (0.8, 0.8, 0.8), (0, 0.3, 0.6), cuts=2, scale=(0.4, 0.4, 1.2))
    area("area", (0.3, -0.6, 2.2), 250.0, "SQUARE", 1.0, direction=(-0.1, 0.3, -1.0))
    world()
    return describe(name, [g, pillar], ["three instances of an excluded collection (6 boxes each)"],
                    ["instances", "contact"], HALF_OPEN)


# ------------------------------------------------------------------------------------------ identity
def geometry_hash():
    """sha256 (hex, 16 chars) of what Cycles renders, as evaluated: every mesh instance of the depsgraph
    (modifiers, linked duplicates, collection instances) by name, its corner positions (0.01 mm) and
    corner normals (1e-3), its materials' names; and every image's pixels (1e-4). Complements
    bench/scenes.py's scene_hash (compared corners of the original meshes) and setup_hash."""
    import hashlib
    bpy.context.view_layer.update()
    dg = bpy.context.evaluated_depsgraph_get()
    items = []
    for inst in dg.object_instances:
        ob = inst.object
        if ob.type != "MESH":
            continue
        me = ob.data
        m = np.array(inst.matrix_world)
        co = np.empty(len(me.vertices) * 3)
        me.vertices.foreach_get("co", co)
        co = co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]
        lv = np.empty(len(me.loops), dtype=np.int64)
        me.loops.foreach_get("vertex_index", lv)
        nrm = np.empty(len(me.loops) * 3)
        me.corner_normals.foreach_get("vector", nrm)
        nrm = nrm.reshape(-1, 3) @ np.linalg.inv(m[:3, :3])
        nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-30)
        key = (inst.parent.original.name + "/" if inst.is_instance and inst.parent else "") + ob.original.name
        blob = (np.round(co[lv] * 1e5).astype(np.int64).tobytes() + np.round(nrm * 1e3).astype(np.int64).tobytes()
                + repr([mt.name if mt else None for mt in me.materials]).encode())
        items.append((key, blob))
    h = hashlib.sha256()
    for key, blob in sorted(items):
        h.update(key.encode())
        h.update(blob)
    for img in sorted(bpy.data.images, key=lambda i: i.name):
        n = img.size[0] * img.size[1] * img.channels
        if n:
            px = np.empty(n, dtype=np.float32)
            img.pixels.foreach_get(px)
            h.update(img.name.encode())
            h.update(np.round(px * 1e4).astype(np.int64).tobytes())
    return h.hexdigest()[:16]


#: node settings that change what renders (a fixed list, so that a Blender version adding node properties
#: does not change the hash)
_NODE_SETTINGS = ("interpolation", "extension", "projection", "blend_type", "data_type", "operation", "use_clamp",
                  "clamp_factor", "clamp_result", "target", "distribution", "factor_mode")


def shading_hash():
    """sha256 (hex, 16 chars) of what bench/scenes.py's setup_hash leaves out of the shading: the node links
    of every material and world, each node's settings of _NODE_SETTINGS (an Image Texture's
    interpolation and extension, a Mix's blend type, ...) and image."""
    import hashlib
    h = hashlib.sha256()
    trees = [("M:" + m.name, m.node_tree) for m in bpy.data.materials if m.node_tree is not None]
    trees += [("W:" + w.name, w.node_tree) for w in bpy.data.worlds if w.node_tree is not None]
    for key, tree in sorted(trees, key=lambda t: t[0]):
        h.update(key.encode())
        for node in sorted(tree.nodes, key=lambda n: n.name):
            vals = [(k, getattr(node, k)) for k in _NODE_SETTINGS if hasattr(node, k)]
            if getattr(node, "image", None) is not None:
                vals.append(("image", node.image.name))
            h.update(repr((node.name, node.bl_idname, vals)).encode())
        links = sorted((lk.from_node.name, lk.from_socket.identifier, lk.to_node.name, lk.to_socket.identifier)
                       for lk in tree.links)
        h.update(repr(links).encode())
    return h.hexdigest()[:16]


def scene_hashes(desc):
    """{"scene_hash", "setup_hash", "geometry_hash", "shading_hash"} of the current (built) scene."""
    objs = [bpy.data.objects[n] for n in desc["objects"]]
    return {"scene_hash": bench_scenes.scene_hash(objs), "setup_hash": bench_scenes.setup_hash(objs),
            "geometry_hash": geometry_hash(), "shading_hash": shading_hash()}
