"""Benchmark scenes built in the current Blender session (bpy), deterministic, in metres.

Every builder starts from `bpy.ops.wm.read_factory_settings(use_empty=True)`, builds one scene and
returns a small description:

    {"scene": name, "params": {builder keyword arguments}, "objects": [names to bake / compare],
     "corners": {name: face-corner count}, "notes": [text]}

Materials are Diffuse BSDF (roughness 0, i.e. Lambertian) or Emission; Cycles emission is two-sided,
so a one-sided emitter uses a Backfacing mix (black diffuse on the back), as bench/cycles_reference.py
does. Modifiers are applied in the builders (`apply_modifiers=True`, the default) so the mesh data's
face corners are the corners shown and baked; see the notes of each builder.

    build("cornell" | "outdoor" | "interior" | "furnace", **params)
    build("single_point" | "single_spot" | "single_sun" | "single_area" | "single_disk" | "single_world")
"""
import math
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
for _p in (ROOT, os.path.join(ROOT, "scripts")):
    if _p not in sys.path:
        sys.path.insert(0, _p)

import bpy  # noqa: E402
import bmesh  # noqa: E402  (importable only after bpy)
import numpy as np  # noqa: E402
from mathutils import Vector  # noqa: E402

SKY_BLUE = (0.2, 0.35, 0.8)


# ------------------------------------------------------------------ materials
def new_material(name):
    """A material with a node tree, without touching the deprecated `use_nodes` where it is not
    needed (Blender 5 materials always have a tree; 4.x needs it switched on)."""
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:                 # Blender 4.x only
        mat.use_nodes = True
    mat.node_tree.nodes.clear()
    return mat, mat.node_tree


def diffuse_material(name, rgb):
    """Diffuse BSDF, colour `rgb` (albedo), roughness 0 (Lambertian)."""
    mat, nt = new_material(name)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Color"].default_value = (*rgb, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.0
    nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


def front_emission_material(name, strength, rgb=(1.0, 1.0, 1.0)):
    """Emission of radiance strength * rgb from the front face only; black diffuse on the back."""
    mat, nt = new_material(name)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (*rgb, 1.0)
    em.inputs["Strength"].default_value = strength
    black = nt.nodes.new("ShaderNodeBsdfDiffuse")
    black.inputs["Color"].default_value = (0, 0, 0, 1)
    geo = nt.nodes.new("ShaderNodeNewGeometry")
    mix = nt.nodes.new("ShaderNodeMixShader")
    nt.links.new(geo.outputs["Backfacing"], mix.inputs["Fac"])
    nt.links.new(em.outputs["Emission"], mix.inputs[1])
    nt.links.new(black.outputs["BSDF"], mix.inputs[2])
    nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
    return mat


def glowing_diffuse_material(name, albedo, radiance):
    """Add Shader of Emission (white, strength `radiance`, both faces) and Diffuse (albedo, roughness 0)."""
    mat, nt = new_material(name)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (1, 1, 1, 1)
    em.inputs["Strength"].default_value = radiance
    bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Color"].default_value = (albedo, albedo, albedo, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.0
    add = nt.nodes.new("ShaderNodeAddShader")
    nt.links.new(em.outputs["Emission"], add.inputs[0])
    nt.links.new(bsdf.outputs["BSDF"], add.inputs[1])
    nt.links.new(add.outputs["Shader"], out.inputs["Surface"])
    return mat


def set_world(rgb=(0.0, 0.0, 0.0), strength=1.0):
    """Scene world: uniform Background of colour rgb and strength (radiance rgb * strength)."""
    world = bpy.data.worlds.new("World")
    if world.node_tree is None:               # Blender 4.x only
        world.use_nodes = True
    bg = world.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (*rgb, 1.0)
    bg.inputs["Strength"].default_value = strength if any(rgb) else 0.0
    bpy.context.scene.world = world
    return world


# ------------------------------------------------------------------ geometry
def rect(origin, u, v, step, hole=None):
    """Planar rectangle origin + s u + t v (s, t in [0,1]) as a grid of quads no longer than `step`
    metres; normal u x v. `hole` = (s0, s1, t0, t1): grid lines run along its edges and the cells
    inside are left out (a real opening). Returns (points (N,3), quads (Q,4))."""
    o, u, v = (np.asarray(x, dtype=np.float64) for x in (origin, u, v))

    def breaks(length, cuts):
        knots = [0.0] + sorted(cuts) + [1.0]
        out = [0.0]
        for a, b in zip(knots[:-1], knots[1:]):
            n = max(1, int(math.ceil((b - a) * length / step - 1e-9)))
            out.extend(np.linspace(a, b, n + 1)[1:].tolist())
        return np.array(out)

    s = breaks(np.linalg.norm(u), hole[:2] if hole else [])
    t = breaks(np.linalg.norm(v), hole[2:] if hole else [])
    S, T = np.meshgrid(s, t, indexing="ij")
    pts = o + S[..., None] * u + T[..., None] * v
    idx = np.arange(len(s) * len(t)).reshape(len(s), len(t))
    quads = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], axis=-1)
    if hole:
        sc, tc = 0.5 * (s[:-1] + s[1:]), 0.5 * (t[:-1] + t[1:])
        inside = ((sc > hole[0]) & (sc < hole[1]))[:, None] & ((tc > hole[2]) & (tc < hole[3]))[None, :]
        quads = quads[~inside]
    return pts.reshape(-1, 3), quads.reshape(-1, 4)


def box_rects(lo, hi, inward=False):
    """The six faces of the axis-aligned box [lo, hi] as (origin, u, v) with u x v pointing out
    (or in): order bottom, top, front (-y), back (+y), left (-x), right (+x)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    d = hi - lo
    X, Y, Z = np.diag(d)
    faces = [(lo, Y, X), (lo + Z, X, Y), (lo, X, Z), (lo + Y, Z, X), (lo, Z, Y), (lo + X, Y, Z)]
    return [(o, v, u) if inward else (o, u, v) for o, u, v in faces]


def mesh_object(name, pieces, material, smooth=False, weld=1e-6):
    """One mesh object from (points, polygons) pieces (polygons: lists of indices into their piece's
    points), welded at `weld` metres, linked to the scene collection."""
    verts, polys, n = [], [], 0
    for pts, pp in pieces:
        verts.append(np.asarray(pts, dtype=np.float64))
        polys.extend([[int(i) + n for i in p] for p in pp])
        n += len(pts)
    me = bpy.data.meshes.new(name)
    me.from_pydata(np.concatenate(verts).tolist(), [], polys)
    if weld:
        bm = bmesh.new()
        bm.from_mesh(me)
        bmesh.ops.remove_doubles(bm, verts=bm.verts, dist=weld)
        bm.to_mesh(me)
        bm.free()
    me.update()
    if smooth:
        me.shade_smooth()
    me.materials.append(material)
    obj = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def box_object(name, lo, hi, step, material, inward=False, holes=None):
    """Closed axis-aligned box, each face gridded at `step`; holes: {face index: (s0, s1, t0, t1)}."""
    holes = holes or {}
    pieces = [rect(o, u, v, step, holes.get(k)) for k, (o, u, v) in enumerate(box_rects(lo, hi, inward))]
    return mesh_object(name, pieces, material)


def boxes_object(name, boxes, step, material):
    """Several closed boxes (list of (lo, hi)) in one object, not welded to each other."""
    pieces = []
    for lo, hi in boxes:
        pts_all, quads_all, n = [], [], 0
        for o, u, v in box_rects(lo, hi):
            p, q = rect(o, u, v, step)
            pts_all.append(p)
            quads_all.append(q + n)
            n += len(p)
        pts, quads = _weld(np.concatenate(pts_all), np.concatenate(quads_all))
        pieces.append((pts, quads))
    return mesh_object(name, pieces, material, weld=0)


def _weld(pts, quads, tol=1e-6):
    key = np.round(pts / tol).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return pts[first], inverse.reshape(-1)[quads]


def cylinder_object(name, radius, z0, z1, center_xy, sides, rings, material, smooth=True):
    """Closed cylinder of `sides` sides, its side cut into `rings` rows, n-gon caps at z0 and z1
    (outward normals). Smooth-shaded side with the rim edges marked sharp (flat caps)."""
    a = 2 * np.pi * np.arange(sides) / sides
    cx, cy = center_xy
    ring = np.stack([cx + radius * np.cos(a), cy + radius * np.sin(a)], 1)
    zs = np.linspace(z0, z1, rings + 1)
    pts = np.concatenate([np.column_stack([ring, np.full(sides, z)]) for z in zs])
    polys = []
    for r in range(rings):
        for k in range(sides):
            k1 = (k + 1) % sides
            polys.append([r * sides + k, r * sides + k1, (r + 1) * sides + k1, (r + 1) * sides + k])
    polys.append(list(range(sides))[::-1])                              # bottom, normal -z
    polys.append(list(range(rings * sides, (rings + 1) * sides)))        # top, normal +z
    obj = mesh_object(name, [(pts, polys)], material, smooth=smooth, weld=0)
    if smooth:
        me = obj.data
        sharp = me.attributes.get("sharp_edge") or me.attributes.new("sharp_edge", "BOOLEAN", "EDGE")
        ev = np.empty(len(me.edges) * 2, dtype=np.int64)
        me.edges.foreach_get("vertices", ev)
        ev = ev.reshape(-1, 2)
        rim = lambda i: (i < sides) | (i >= rings * sides)                      # noqa: E731
        ring_edge = rim(ev[:, 0]) & rim(ev[:, 1]) & ((ev[:, 0] < sides) == (ev[:, 1] < sides))
        sharp.data.foreach_set("value", ring_edge.tolist())
        me.update()
    return obj


def _primitive(op, name, material, smooth, subsurf_levels=0, apply_modifiers=True, **kwargs):
    """An operator primitive (bpy.ops.mesh.primitive_*_add), optional Subdivision Surface."""
    op(**kwargs)
    obj = bpy.context.object
    obj.name = obj.data.name = name
    obj.data.materials.append(material)
    if smooth:
        obj.data.shade_smooth()
    if subsurf_levels:
        mod = obj.modifiers.new("Subdivision", "SUBSURF")
        mod.levels = mod.render_levels = subsurf_levels
        if apply_modifiers:
            bpy.ops.object.modifier_apply(modifier=mod.name)
    return obj


def canonical_order(obj, decimals=6):
    """Rebuild obj's mesh with vertices sorted by position and faces sorted by their vertex tuples
    (each rotated to start at its smallest vertex, winding kept), so that corner order does not
    depend on how an operator happened to create the faces (bpy.ops.mesh.primitive_uv_sphere_add
    orders its faces differently from run to run). Keeps smooth shading per face and materials."""
    me = obj.data
    co = np.array([v.co[:] for v in me.vertices])
    order = np.lexsort(np.round(co, decimals).T[::-1])
    new_index = np.empty(len(order), dtype=np.int64)
    new_index[order] = np.arange(len(order))
    faces = []
    for p in me.polygons:
        vs = [int(new_index[v]) for v in p.vertices]
        k = vs.index(min(vs))
        faces.append((tuple(vs[k:] + vs[:k]), p.use_smooth, p.material_index))
    faces.sort()
    mats = list(me.materials)
    new = bpy.data.meshes.new(me.name)
    new.from_pydata(co[order].tolist(), [], [list(f[0]) for f in faces])
    new.update()
    new.polygons.foreach_set("use_smooth", [f[1] for f in faces])
    new.polygons.foreach_set("material_index", [f[2] for f in faces])
    for m in mats:
        new.materials.append(m)
    old, obj.data = me, new
    bpy.data.meshes.remove(old)
    new.name = obj.name
    new.update()
    return obj


def sun_lamp(name, direction, strength, angle_deg):
    """Sun light travelling along `direction` (world), irradiance `strength` W/m^2 normal to it."""
    light = bpy.data.lights.new(name, "SUN")
    light.energy = strength
    light.angle = math.radians(angle_deg)
    obj = bpy.data.objects.new(name, light)
    obj.rotation_euler = Vector(direction).normalized().to_track_quat("-Z", "Y").to_euler()
    bpy.context.scene.collection.objects.link(obj)
    return obj


def lamp(name, kind, location, power, radius=0.0, direction=(0, 0, -1), **props):
    """Point / spot / area lamp of `power` W at `location`, pointing along `direction`."""
    light = bpy.data.lights.new(name, kind)
    light.energy = power
    if kind in ("POINT", "SPOT"):
        light.shadow_soft_size = radius
    for k, v in props.items():
        setattr(light, k, v)
    obj = bpy.data.objects.new(name, light)
    obj.location = location
    obj.rotation_euler = Vector(direction).normalized().to_track_quat("-Z", "Y").to_euler()
    bpy.context.scene.collection.objects.link(obj)
    return obj


def _describe(name, params, objects, notes):
    bpy.context.view_layer.update()
    return {"scene": name, "params": params, "objects": [o.name for o in objects],
            "corners": {o.name: len(o.data.loops) for o in objects}, "notes": notes}


def _start():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.scene.render.engine = "CYCLES"


# ------------------------------------------------------------------ scenes
def cornell_tessellated(step=0.017, light="front"):
    """The Cornell box of tests.support.scenes.cornell_box(), built as scripts/demo_blender.py's
    build_cornell(step) does (one object per group, faces gridded to about `step` m, z up), open at
    the front; black world. light="front": the light quad emits radiance 50 from its front face only
    (Backfacing mix); light="plain": a plain Emission 50 (both faces, as Cycles emits). The quad fills
    the ceiling hole facing -z, so its back faces the empty half-space z > 0.5488 m: inside the box
    Cycles gives the same values for both (checked by baking, see bench/refs.py's reference meta
    "equivalent_setup_hashes"). Compared objects: every group but the light."""
    if light not in ("front", "plain"):
        raise ValueError("light must be 'front' or 'plain'")
    _start()
    from demo_blender import build_cornell        # scripts/demo_blender.py
    objects, _ = build_cornell(step)
    lamp_obj = objects["light"]
    lamp_obj.data.materials.clear()
    if light == "front":
        lamp_obj.data.materials.append(front_emission_material("light_front", 50.0))
    else:
        mat, nt = new_material("light_plain")
        out = nt.nodes.new("ShaderNodeOutputMaterial")
        em = nt.nodes.new("ShaderNodeEmission")
        em.inputs["Color"].default_value = (1, 1, 1, 1)
        em.inputs["Strength"].default_value = 50.0
        nt.links.new(em.outputs["Emission"], out.inputs["Surface"])
        lamp_obj.data.materials.append(mat)
    set_world()
    targets = [o for n, o in objects.items() if n != "light"]
    notes = [f"light: Emission 50, {'front face only (Backfacing mix)' if light == 'front' else 'both faces'}, "
             "facing -z into the box", "floor: the block footprints are covered (pockets read ~0 in Cycles)"]
    params = {"step": step} if light == "front" else {"step": step, "light": light}
    return _describe("cornell", params, targets, notes)


def outdoor(apply_modifiers=True):
    """Ground 6 x 6 m in 30 x 30 quads (normal +z); an icosphere (1 subdivision, radius 0.6 m) with a
    Subdivision Surface level 2, shade smooth, floating with its lowest point ~0.5 m above the ground;
    a 32-sided cylinder (r 0.3 m, 1.2 m high, side in 6 rows, smooth side with sharp rims, n-gon caps)
    whose bottom cap lies on the ground; a 0.8 m cube (4 x 4 quads per face) rotated 45 degrees about
    x so one edge touches the ground. Sun 5 degrees wide (strength 3), point lamp (300 W, radius 0.1 m),
    sky Background (0.2, 0.35, 0.8) strength 1."""
    _start()
    ground = mesh_object("ground", [rect((-3, -3, 0), (6, 0, 0), (0, 6, 0), 0.2)],
                         diffuse_material("ground", (0.5, 0.45, 0.35)))
    blob = _primitive(bpy.ops.mesh.primitive_ico_sphere_add, "blob", diffuse_material("blob", (0.8, 0.3, 0.2)),
                      smooth=True, subsurf_levels=2, apply_modifiers=apply_modifiers,
                      subdivisions=1, radius=0.6, location=(0, 0, 0))
    bpy.context.view_layer.update()
    zmin = min((blob.matrix_world @ v.co).z for v in blob.evaluated_get(
        bpy.context.evaluated_depsgraph_get()).data.vertices)
    blob.location = (-0.9, 0.6, 0.5 - zmin)
    cyl = cylinder_object("cylinder", 0.3, 0.0, 1.2, (1.1, 0.9), 32, 6, diffuse_material("cylinder", (0.3, 0.6, 0.3)))
    h = 0.4 * math.sqrt(2.0)
    cube = box_object("cube", (-0.4, -0.4, -0.4), (0.4, 0.4, 0.4), 0.2, diffuse_material("cube", (0.7, 0.7, 0.75)))
    cube.rotation_euler = (math.radians(45.0), 0.0, math.radians(20.0))
    cube.location = (0.6, -1.2, h)
    sun_lamp("sun", (0.45, 0.6, -0.66), 3.0, 5.0)
    lamp("lamp", "POINT", (-1.5, -1.0, 2.2), 300.0, radius=0.1)
    set_world(SKY_BLUE, 1.0)
    notes = ["blob: Subdivision Surface level 2 " + ("applied" if apply_modifiers else "as modifier"),
             "cylinder: bottom cap coincident with the ground", "cube: one edge on the ground"]
    return _describe("outdoor", {"apply_modifiers": apply_modifiers}, [ground, blob, cyl, cube], notes)


def interior(step=0.25):
    """Room 5 x 4 x 3 m ([0,5] x [0,4] x [0,3]), one mesh, normals inward, faces of about `step` m, a
    1.2 x 1.0 m window (x 1.9..3.1, z 1.0..2.0) cut into the y = 0 wall. A table (1.4 x 0.8 m top slab
    0.05 m thick at 0.70..0.75 m, four 0.06 m legs standing on the floor, all closed boxes), a cabinet
    (0.8 x 0.5 x 1.8 m box on the floor), a UV sphere (32 x 16, r 0.25 m, smooth, faces put in a
    canonical order: the operator's face order varies between runs) resting on the table.
    Sun 1 degree wide (strength 5) shining in through the window, sky (0.2, 0.35, 0.8) strength 1."""
    _start()
    L, W, H = 5.0, 4.0, 3.0
    # the front (y = 0) wall is face 2; facing inward its (u, v) run along (z, x): hole as (s, t) ranges
    window = (1.0 / H, 2.0 / H, 1.9 / L, 3.1 / L)
    pieces = [rect(o, u, v, step, window if k == 2 else None)
              for k, (o, u, v) in enumerate(box_rects((0, 0, 0), (L, W, H), inward=True))]
    room = mesh_object("room", pieces, diffuse_material("walls", (0.75, 0.72, 0.68)))
    tx, ty = 2.5, 2.2                                            # table centre
    legs = [((tx + sx * 0.62 - 0.03, ty + sy * 0.32 - 0.03, 0.0), (tx + sx * 0.62 + 0.03, ty + sy * 0.32 + 0.03, 0.70))
            for sx in (-1, 1) for sy in (-1, 1)]
    table = boxes_object("table", [((tx - 0.7, ty - 0.4, 0.70), (tx + 0.7, ty + 0.4, 0.75))] + legs, 0.1,
                         diffuse_material("wood", (0.55, 0.35, 0.2)))
    cabinet = box_object("cabinet", (4.0, 3.2, 0.0), (4.8, 3.7, 1.8), 0.2, diffuse_material("cabinet", (0.3, 0.4, 0.6)))
    sphere = canonical_order(_primitive(bpy.ops.mesh.primitive_uv_sphere_add, "sphere",
                                        diffuse_material("sphere", (0.8, 0.8, 0.8)), smooth=True, segments=32,
                                        ring_count=16, radius=0.25, location=(tx + 0.3, ty + 0.1, 1.0)))
    sun_lamp("sun", (-0.15, 0.75, -0.55), 5.0, 1.0)
    set_world(SKY_BLUE, 1.0)
    notes = ["room: one-sided walls, normals inward; the outside of the walls sees sun and sky",
             "table legs and cabinet: bottom faces coincide with the floor",
             "sphere: touches the table top at one point"]
    return _describe("interior", {"step": step}, [room, table, cabinet, sphere], notes)


def furnace(columns=True, head_levels=1, step=0.25, apply_modifiers=True):
    """Closed room 4 x 4 x 3 m (normals inward, faces of about `step` m) in which every surface has
    Emission white strength 0.1 (both faces) + Diffuse albedo 0.5 (Add Shader): the exact exitant
    radiance everywhere is 0.1 / (1 - 0.5) = 0.2. Inside: two Suzanne heads (Subdivision Surface
    `head_levels`, smooth, self-intersecting), and with `columns` two 24-sided cylinders (r 0.2 m)
    from the floor to the ceiling (caps coincident with both). Black world."""
    _start()
    mat = glowing_diffuse_material("glow", 0.5, 0.1)
    pieces = [rect(o, u, v, step) for o, u, v in box_rects((0, 0, 0), (4, 4, 3), inward=True)]
    objs = [mesh_object("room", pieces, mat)]
    for k, (loc, rot) in enumerate((((1.3, 1.4, 1.2), (0.0, 0.0, 0.4)), ((2.7, 2.5, 1.6), (0.5, 0.2, 2.6)))):
        head = _primitive(bpy.ops.mesh.primitive_monkey_add, f"head{k + 1}", mat, smooth=True,
                          subsurf_levels=head_levels, apply_modifiers=apply_modifiers,
                          size=1.2, location=loc, rotation=rot)
        objs.append(head)
    if columns:
        for k, xy in enumerate(((1.0, 3.0), (3.0, 1.0))):
            objs.append(cylinder_object(f"column{k + 1}", 0.2, 0.0, 3.0, xy, 24, 12, mat))
    set_world()
    notes = ["exact exitant radiance 0.2 on every corner", "heads: Suzanne, self-intersecting",
             "columns: caps coincide with floor and ceiling" if columns else "no columns"]
    return _describe("furnace", {"columns": columns, "head_levels": head_levels, "step": step,
                                 "apply_modifiers": apply_modifiers}, objs, notes)


SINGLE_KINDS = ("point", "spot", "sun", "area", "disk", "world")


def single_light(kind):
    """Small scene with one light: ground 2 x 2 m in 20 x 20 quads, a 0.4 m box (2 x 2 quads per face)
    standing on it (bottom coincident with the ground), a 0.4 x 0.4 m plate (2 x 2 quads, normal up)
    floating at 0.6 m casting a shadow; black world except for kind 'world'. Lights: point (100 W,
    r 0.1 m), spot (100 W, r 0.1 m, cone 60 deg, blend 0.2), sun (strength 3, 5 deg), area (square
    0.5 m, 100 W), disk (area disk 0.5 m, 100 W), world (uniform sky (0.5, 0.6, 0.8) strength 1)."""
    if kind not in SINGLE_KINDS:
        raise ValueError(f"kind must be one of {SINGLE_KINDS}")
    _start()
    ground = mesh_object("ground", [rect((-1, -1, 0), (2, 0, 0), (0, 2, 0), 0.1)],
                         diffuse_material("ground", (0.6, 0.6, 0.6)))
    box = box_object("box", (0.1, 0.1, 0.0), (0.5, 0.5, 0.4), 0.2, diffuse_material("box", (0.7, 0.4, 0.3)))
    plate = mesh_object("plate", [rect((-0.6, -0.5, 0.6), (0.4, 0, 0), (0, 0.4, 0), 0.2)],
                        diffuse_material("plate", (0.3, 0.5, 0.7)))
    pos, down = (-0.25, -0.2, 1.4), (0.1, 0.05, -1.0)
    if kind == "point":
        lamp("light", "POINT", pos, 100.0, radius=0.1)
    elif kind == "spot":
        lamp("light", "SPOT", pos, 100.0, radius=0.1, direction=down, spot_size=math.radians(60.0), spot_blend=0.2)
    elif kind == "sun":
        sun_lamp("light", (0.3, 0.25, -1.0), 3.0, 5.0)
    elif kind in ("area", "disk"):
        lamp("light", "AREA", pos, 100.0, direction=down, shape="SQUARE" if kind == "area" else "DISK", size=0.5)
    set_world((0.5, 0.6, 0.8) if kind == "world" else (0, 0, 0), 1.0)
    return _describe(f"single_{kind}", {"kind": kind}, [ground, box, plate],
                     ["box bottom coincident with the ground", "plate floats at 0.6 m"])


def furnished(glow=True, rug_step=0.014, head_levels=2, room_step=0.1, apply_modifiers=True):
    """A furnished room of about 100,000 mesh faces: room 8 x 6 x 3 m (one mesh, normals inward, faces of
    `room_step` m), a rug 3 x 2 m lying 5 mm above the floor in quads of `rug_step` m (about 27k faces),
    four 32-sided columns from the floor to the ceiling (caps coincident with both), two tables (boxes:
    top and legs, legs standing on the floor), ten smooth UV spheres (48 x 24, some resting on the rug
    and the tables), four smooth Suzanne heads (Subdivision Surface `head_levels`: 7,872 faces each at
    level 2, self-intersecting) and four smooth tori.
    glow=True: every surface emits white radiance 0.1 (both faces) and reflects 0.5, black world: the
    exact exitant radiance is 0.2 at every corner (a furnace). glow=False: coloured diffuse materials
    lit by two point lamps (radius 0.1 m) and a ceiling area light, black world. The spheres' faces are
    put in canonical order (Blender's UV sphere orders them differently from run to run), so the
    scene, and the bake, is the same in every run."""
    _start()
    if glow:
        mats = {k: glowing_diffuse_material("glow", 0.5, 0.1) for k in ("room", "rug", "wood", "a", "b", "c")}
        mats = {k: mats["room"] for k in mats}
    else:
        mats = {"room": diffuse_material("plaster", (0.7, 0.7, 0.68)), "rug": diffuse_material("rug", (0.6, 0.15, 0.1)),
                "wood": diffuse_material("wood", (0.45, 0.3, 0.15)), "a": diffuse_material("blue", (0.15, 0.25, 0.6)),
                "b": diffuse_material("green", (0.2, 0.55, 0.2)), "c": diffuse_material("white", (0.8, 0.8, 0.8))}
    L, W, H = 8.0, 6.0, 3.0
    objs = [box_object("room", (0, 0, 0), (L, W, H), room_step, mats["room"], inward=True)]
    objs.append(mesh_object("rug", [rect((2.5, 2.0, 0.005), (3.0, 0, 0), (0, 2.0, 0), rug_step)], mats["rug"]))
    for k, xy in enumerate(((1.5, 1.5), (6.5, 1.5), (1.5, 4.5), (6.5, 4.5))):
        objs.append(cylinder_object(f"column{k + 1}", 0.15, 0.0, H, xy, 32, 24, mats["c"]))
    tables = []
    for k, (x0, y0) in enumerate(((0.6, 2.4), (6.2, 2.6))):
        top = ((x0, y0, 0.72), (x0 + 1.2, y0 + 0.8, 0.76))
        legs = [((x0 + dx, y0 + dy, 0.0), (x0 + dx + 0.06, y0 + dy + 0.06, 0.72))
                for dx in (0.0, 1.14) for dy in (0.0, 0.74)]
        objs.append(boxes_object(f"table{k + 1}", [top] + legs, 0.05, mats["wood"]))
        tables.append((x0, y0))
    spheres = [((3.0, 2.5, 0.255), 0.25), ((5.0, 3.5, 0.205), 0.2), ((4.0, 3.0, 0.305), 0.3), ((3.4, 3.6, 0.155), 0.15),
               ((1.0, 2.8, 0.91), 0.15), ((1.4, 2.9, 0.86), 0.1), ((6.6, 3.0, 0.91), 0.15), ((7.0, 0.6, 0.4), 0.4),
               ((0.6, 5.4, 0.35), 0.35), ((4.0, 1.0, 2.2), 0.3)]
    for k, (c, r) in enumerate(spheres):
        objs.append(canonical_order(_primitive(bpy.ops.mesh.primitive_uv_sphere_add, f"sphere{k + 1}",
                                               mats["ab"[k % 2]], smooth=True, segments=48, ring_count=24,
                                               radius=r, location=c)))
    for k, (loc, rot) in enumerate((((2.0, 1.0, 1.2), (0.0, 0.0, 0.4)), ((5.5, 5.0, 1.5), (0.5, 0.2, 2.6)),
                                    ((3.5, 4.8, 0.5), (0.3, 0.0, 1.0)), ((6.0, 1.2, 2.0), (-0.4, 0.3, 0.2)))):
        objs.append(_primitive(bpy.ops.mesh.primitive_monkey_add, f"head{k + 1}", mats["c"], smooth=True,
                               subsurf_levels=head_levels, apply_modifiers=apply_modifiers,
                               size=0.8, location=loc, rotation=rot))
    for k, (loc, rot) in enumerate((((2.2, 4.5, 1.8), (1.2, 0.0, 0.0)), ((5.8, 2.2, 1.0), (0.0, 1.0, 0.3)),
                                    ((4.5, 1.8, 0.1), (0.0, 0.0, 0.0)), ((7.2, 4.0, 2.4), (0.6, 0.6, 0.0)))):
        objs.append(_primitive(bpy.ops.mesh.primitive_torus_add, f"torus{k + 1}", mats["b"], smooth=True,
                               major_segments=48, minor_segments=24, major_radius=0.35, minor_radius=0.1,
                               location=loc, rotation=rot))
    if glow:
        set_world()
    else:
        set_world()
        lamp("lamp1", "POINT", (2.5, 2.0, 2.4), 300.0, radius=0.1)
        lamp("lamp2", "POINT", (6.0, 4.0, 2.2), 200.0, radius=0.1)
        lamp("panel", "AREA", (4.0, 3.0, 2.98), 400.0, size=1.0)
    notes = ["exact exitant radiance 0.2 on every corner" if glow else "two point lamps and a ceiling area light",
             "rug 5 mm above the floor", "columns: caps coincide with floor and ceiling",
             "spheres rest on the rug and the tables", "heads: Suzanne, self-intersecting"]
    return _describe("furnished", {"glow": glow, "rug_step": rug_step, "head_levels": head_levels,
                                   "room_step": room_step, "apply_modifiers": apply_modifiers}, objs, notes)


SCENES = {"cornell": cornell_tessellated, "outdoor": outdoor, "interior": interior, "furnace": furnace,
          "furnished": furnished}
SCENES.update({f"single_{k}": (lambda k=k: single_light(k)) for k in SINGLE_KINDS})


def build(name, **params):
    """Build scene `name` (a key of SCENES; single_<kind> take no parameters) and describe it."""
    if name.startswith("single_"):
        return single_light(name[len("single_"):])
    return SCENES[name](**params)


def corner_positions(obj):
    """(L,3) world positions of the face corners of the mesh data."""
    me = obj.data
    co = np.empty(len(me.vertices) * 3)
    me.vertices.foreach_get("co", co)
    m = np.array(obj.matrix_world)
    co = co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]
    cv = np.empty(len(me.loops), dtype=np.int64)
    me.loops.foreach_get("vertex_index", cv)
    return co[cv]


def corner_areas(obj):
    """(L,) world area per corner: each face's area shared equally among its corners (m^2)."""
    me = obj.data
    n = len(me.polygons)
    total = np.empty(n, dtype=np.int64)
    me.polygons.foreach_get("loop_total", total)
    scale = abs(np.linalg.det(np.array(obj.matrix_world)[:3, :3])) ** (2.0 / 3.0)   # uniform scale only
    area = np.empty(n)
    me.polygons.foreach_get("area", area)
    return np.repeat(area * scale / total, total)


def corner_normals(obj):
    """(L,3) world shading normal per corner (Blender's corner normals: smooth, flat, sharp edges)."""
    me = obj.data
    nrm = np.empty(len(me.loops) * 3)
    me.corner_normals.foreach_get("vector", nrm)
    m = np.linalg.inv(np.array(obj.matrix_world)[:3, :3]).T
    nrm = nrm.reshape(-1, 3) @ m.T
    return nrm / np.linalg.norm(nrm, axis=1, keepdims=True)


def scene_hash(objects):
    """sha256 (hex, 16 chars) of the objects' names and corner positions rounded to 0.01 mm."""
    import hashlib
    h = hashlib.sha256()
    for o in objects:
        h.update(o.name.encode())
        h.update(np.round(corner_positions(o) * 1e5).astype(np.int64).tobytes())
    return h.hexdigest()[:16]


def setup_hash(objects):
    """sha256 (hex, 16 chars) of what lights the scene: every light (type, power, colour, size, angle,
    cone, world matrix), the world's Background, and the materials (node types and input values) of
    every mesh object of the scene (`objects` is accepted for symmetry with scene_hash; emitters and
    occluders that are not compared count too). Together with scene_hash it identifies a scene."""
    import hashlib
    h = hashlib.sha256()

    def put(*vals):
        for v in vals:
            if isinstance(v, float):
                v = round(v, 6)
            elif hasattr(v, "__len__") and not isinstance(v, str):
                v = [round(float(x), 6) for x in np.ravel(np.array(v, dtype=np.float64))]
            h.update(repr(v).encode())

    for o in sorted((o for o in bpy.context.scene.objects if o.type == "LIGHT"), key=lambda o: o.name):
        li = o.data
        put(o.name, li.type, li.energy, tuple(li.color), np.array(o.matrix_world))
        for attr in ("shadow_soft_size", "angle", "spot_size", "spot_blend", "shape", "size", "size_y", "normalize"):
            if hasattr(li, attr):
                put(attr, getattr(li, attr))
    world = bpy.context.scene.world
    if world is not None and world.node_tree is not None:
        bg = world.node_tree.nodes.get("Background")
        if bg is not None:
            put("world", tuple(bg.inputs["Color"].default_value), bg.inputs["Strength"].default_value)
    meshes = sorted((o for o in bpy.context.scene.objects if o.type == "MESH"), key=lambda o: o.name)
    for o in meshes:                          # every mesh: emitters need not be among `objects`
        put(o.name)
        for mat in o.data.materials:
            if mat is None or mat.node_tree is None:
                continue
            for node in sorted(mat.node_tree.nodes, key=lambda n: n.name):
                put(mat.name, node.bl_idname)
                for inp in node.inputs:
                    if hasattr(inp, "default_value"):
                        dv = inp.default_value
                        put(inp.identifier, tuple(dv) if hasattr(dv, "__len__") else dv)
    return h.hexdigest()[:16]
