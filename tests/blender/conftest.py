"""Shared fixtures for the Blender-layer tests (real bpy). Every test starts from empty factory
settings with the add-on registered; scenes are built in the tests with bpy.ops / bpy.data."""
import os
import sys
import warnings

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

bpy = pytest.importorskip("bpy")
import radiosity_addon  # noqa: E402
from radiosity_addon.blender.compat import ensure_node_tree  # noqa: E402


@pytest.fixture(autouse=True)
def no_deprecated_api():
    """A DeprecationWarning raised in the add-on's Blender layer or in these tests fails the test: the
    code must not use what the newest Blender deprecates (5.2: Material.use_nodes, World.use_nodes)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("error", category=DeprecationWarning,
                                module=r"(radiosity_addon\.blender|conftest|test_)")
        yield


@pytest.fixture
def addon():
    """Empty scene, add-on registered; unregistered afterwards."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    radiosity_addon.register()
    yield bpy.context.scene.radiosity
    radiosity_addon.unregister()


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
    (L,4) values. Bounces unlimited (128), clamping off, as references.md asks; seed 0 (repeatable)."""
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
