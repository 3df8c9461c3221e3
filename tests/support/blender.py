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
