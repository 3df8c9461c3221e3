"""Scene builders and readers for the Blender-layer tests (real bpy): materials, grids, lamps and boxes,
selection, corner attributes and their means, image pixels and UVs, Cycles reference bakes."""
import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")
from radiosity_addon.blender.compat import ensure_node_tree  # noqa: E402
from radiosity_addon.blender.output.lightmap import UV_NAME  # noqa: E402

#: The repository.
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def new_material(name):
    """A material with a node tree: Blender 5 always has one; 4.2 needs use_nodes switched on."""
    mat = bpy.data.materials.new(name)
    ensure_node_tree(mat)
    return mat


def shader_material(name, node_type, **inputs):
    """A material whose output is one shader node of `node_type` with the given input values."""
    mat = new_material(name)
    tree = mat.node_tree
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    node = tree.nodes.new(node_type)
    for key, value in inputs.items():
        node.inputs[key].default_value = value
    tree.links.new(node.outputs[0], out.inputs["Surface"])
    return mat


def diffuse_material(name, color):
    return shader_material(name, "ShaderNodeBsdfDiffuse", Color=(*color, 1.0))


def emission_material(name, color, strength):
    return shader_material(name, "ShaderNodeEmission", Color=(*color, 1.0), Strength=strength)


def grid(name, size, cuts, location=(0, 0, 0), rotation=(0, 0, 0), material=None):
    """A size x size plane of (cuts+1)^2 quads, normal +Z before `rotation` (radians)."""
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=cuts + 1, y_subdivisions=cuts + 1, size=size,
                                    location=location, rotation=rotation)
    obj = bpy.context.object
    obj.name = name
    if material is not None:
        obj.data.materials.append(material)
    return obj


def select_only(*objs):
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    for o in objs:
        o.select_set(True)
    bpy.context.view_layer.objects.active = objs[0] if objs else None


def attribute(obj, name="Radiosity"):
    """(L,4) float values of a corner colour attribute."""
    a = obj.data.color_attributes[name]
    assert a.domain == "CORNER" and a.data_type == "FLOAT_COLOR"
    v = np.empty(len(a.data) * 4, dtype=np.float32)
    a.data.foreach_get("color", v)
    return v.reshape(-1, 4).astype(np.float64)


def corner_positions(obj):
    """(L,3) world positions of the mesh's face corners."""
    me = obj.data
    co = np.empty(len(me.vertices) * 3)
    me.vertices.foreach_get("co", co)
    m = np.array(obj.matrix_world)
    co = co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]
    cv = np.empty(len(me.loops), dtype=np.int64)
    me.loops.foreach_get("vertex_index", cv)
    return co[cv]


def face_mean(obj, corner_values):
    """Area-weighted mean over the mesh of per-face corner means (linear interpolation's mean for
    triangles and parallelograms)."""
    me = obj.data
    n = len(me.polygons)
    start = np.empty(n, dtype=np.int64)
    total = np.empty(n, dtype=np.int64)
    area = np.empty(n)
    me.polygons.foreach_get("loop_start", start)
    me.polygons.foreach_get("loop_total", total)
    me.polygons.foreach_get("area", area)
    poly = np.repeat(np.arange(n), total)
    per_face = np.stack([np.bincount(poly, weights=corner_values[:, k]) for k in range(corner_values.shape[1])],
                        1) / total[:, None]
    return (per_face * area[:, None]).sum(axis=0) / area.sum()


def cycles_bake(obj, samples=64, name="CyclesRef", type="COMBINED"):
    """Cycles bake of `obj` (COMBINED = exitant radiance B/pi) into a corner colour attribute; returns its
    (L,4) values. Bounces unlimited (128), clamping off, as docs/references.md asks; seed 0 (repeatable)."""
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.samples = samples
    c.seed = 0
    c.use_denoising = False
    c.max_bounces = c.diffuse_bounces = 128
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    c.caustics_reflective = c.caustics_refractive = False
    if name not in obj.data.color_attributes:
        obj.data.color_attributes.new(name, "FLOAT_COLOR", "CORNER")
    obj.data.color_attributes.active_color_name = name
    select_only(obj)
    bpy.ops.object.bake(type=type, target="VERTEX_COLORS")
    return attribute(obj, name)


BLACK = (0.0, 0.0, 0.0)


def image_pixels(name):
    """(H,W,4) float pixels of an image, row 0 at v = 0."""
    im = bpy.data.images[name]
    px = np.empty(im.size[0] * im.size[1] * 4, dtype=np.float32)
    im.pixels.foreach_get(px)
    return px.reshape(im.size[1], im.size[0], 4).astype(np.float64)


def uv_coordinates(obj, name):
    layer = obj.data.uv_layers[name]
    uv = np.empty(2 * len(layer.data))
    layer.data.foreach_get("uv", uv)
    return uv.reshape(-1, 2)


def point_lamp(location, power):
    bpy.ops.object.light_add(type="POINT", location=location)
    lamp = bpy.context.object
    lamp.data.energy = power
    lamp.data.shadow_soft_size = 0.0
    return lamp


def box_object(name, lo, hi, colour=BLACK):
    """An axis-aligned closed box from corner lo to corner hi."""
    lo, hi = np.array(lo, float), np.array(hi, float)
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=tuple((lo + hi) / 2), scale=tuple(hi - lo))
    obj = bpy.context.object
    obj.name = name
    obj.data.materials.append(diffuse_material(name, colour))
    return obj


def floor_with_own_uv(size=2.0, rho=0.5):
    """One quad, size x size centred at the origin, whose RadiosityLightmap UV is the grid's UVMap:
    u = x / size + 1/2, v = y / size + 1/2 (texel (i, j) centre at x = size ((i + 0.5) / W - 1/2))."""
    floor = grid("Floor", size, 0, material=diffuse_material("floor", (rho, rho, rho)))
    floor.data.uv_layers.new(name=UV_NAME)          # a copy of the active UVMap
    return floor


def cycles_diffuse_bake(obj, samples=64, seed=0, name="CyclesDiffuse", colour=True):
    """Cycles DIFFUSE bake (direct + indirect + colour: the diffuse exitant radiance B/pi, no emission)
    of `obj` into a corner colour attribute, as Blender's colour-attribute bake computes it (each
    original corner at the evaluated corner it maps to); returns its (L,3) values (colour=False:
    without the colour pass, the light alone, as a white surface reflects it). Bounces 128,
    clamping and adaptive sampling off, the given seed. The active colour attribute is put back."""
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.samples = samples
    c.seed = seed
    c.use_animated_seed = False
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.max_bounces = c.diffuse_bounces = 128
    c.glossy_bounces = c.transmission_bounces = c.volume_bounces = 0
    c.transparent_max_bounces = 128     # a ray through a lamp is a transparent bounce: 0 makes lamps absorb
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    c.caustics_reflective = c.caustics_refractive = False
    colours = obj.data.color_attributes
    active = colours.active_color_name
    if name not in colours:
        colours.new(name, "FLOAT_COLOR", "CORNER")
    colours.active_color_name = name
    select_only(obj)
    try:
        passes = {"DIRECT", "INDIRECT", "COLOR"} if colour else {"DIRECT", "INDIRECT"}
        assert bpy.ops.object.bake(type="DIFFUSE", pass_filter=passes, target="VERTEX_COLORS") == {"FINISHED"}
        return attribute(obj, name)[:, :3]
    finally:
        if active and active in colours:
            colours.active_color_name = active


def relative_errors(ours, reference, floor=0.05):
    """(L,) per-corner relative error |ours - reference| / reference of the RGB means, the reference
    clipped below at `floor` times its mean over the corners (so dark corners count by their absolute
    error against that floor)."""
    ours, reference = np.asarray(ours)[:, :3].mean(axis=1), np.asarray(reference)[:, :3].mean(axis=1)
    return np.abs(ours - reference) / np.maximum(reference, floor * reference.mean())


def point_irradiance(location, power, points, normals):
    """(N,) irradiance W/m^2 straight from an unshadowed point lamp of `power` W (radius 0) at points
    with the given unit normals: P cos / (4 pi r^2), 0 behind."""
    d = np.asarray(location, float) - np.asarray(points, float)
    r = np.linalg.norm(d, axis=1)
    cos = np.einsum("ij,ij->i", d, np.asarray(normals, float)) / r
    return power * np.maximum(cos, 0.0) / (4 * np.pi * r * r)


def cycles_texture_bake(obj, name, size, samples=256, pass_filter=None):
    """Cycles COMBINED bake (exitant radiance B/pi) of obj into a new size x size float image `name`
    on its UV map UV_NAME (with pass_filter: a DIFFUSE bake of those passes, e.g. {"DIRECT",
    "INDIRECT"}: light only); returns the (H,W,3) pixels, row 0 at v = 0. Bounces unlimited (128),
    clamping, denoising and adaptive sampling off, seed 0, margin 0 (texels no face covers stay
    empty). Blender 5.2 averages each texel's samples over the texel, Blender 5.0 over the middle
    half of the texel (its jitter spans half the UV derivatives)."""
    image = bpy.data.images.new(name, size, size, float_buffer=True)
    tree = obj.data.materials[0].node_tree
    node = tree.nodes.new("ShaderNodeTexImage")
    node.image = image
    tree.nodes.active = node
    obj.data.uv_layers.active = obj.data.uv_layers[UV_NAME]
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device, c.samples, c.seed = "CPU", samples, 0
    c.use_denoising = c.use_adaptive_sampling = False
    c.max_bounces = c.diffuse_bounces = 128
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    c.caustics_reflective = c.caustics_refractive = False
    scene.render.bake.margin = 0
    select_only(obj)
    if pass_filter is None:
        assert bpy.ops.object.bake(type="COMBINED", target="IMAGE_TEXTURES") == {"FINISHED"}
    else:
        assert bpy.ops.object.bake(type="DIFFUSE", pass_filter=set(pass_filter),
                                   target="IMAGE_TEXTURES") == {"FINISHED"}
    tree.nodes.remove(node)
    return image_pixels(name)[..., :3]


def sun_and_sky(rotation, strength, angle, sky):
    """A sun lamp (rotation in radians, strength W/m^2, angle in radians) and a uniform world colour
    `sky` (strength 1)."""
    bpy.ops.object.light_add(type="SUN", rotation=rotation)
    sun = bpy.context.object
    sun.data.energy, sun.data.angle = strength, angle
    world = bpy.data.worlds.new("World")
    ensure_node_tree(world)
    world.node_tree.nodes["Background"].inputs[0].default_value = (*sky, 1.0)
    bpy.context.scene.world = world
    return sun
