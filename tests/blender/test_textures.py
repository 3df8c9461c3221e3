"""Image textures and light-only bakes against Cycles (issue 20): a ground whose Base Color is an
8-bit checker image read through a UV Map and a Mapping node (scale, repeat), a grey cube on it,
sun and sky. Radiance ('RADIANCE') against Cycles' DIFFUSE bake with Colour, light only ('LIGHT')
against the same bake without Colour: per corner and per texel, the checker's detail included."""
import bpy
import numpy as np

from tests.support.blender import (attribute, box_object, cycles_diffuse_bake, cycles_texture_bake, grid,
                                   image_pixels, new_material, relative_errors, select_only, sun_and_sky)
from radiosity_addon.blender.output.lightmap import CONTENTS_KEY, UV_NAME

LIGHT_CHECK, DARK_CHECK = (0.9, 0.85, 0.8), (0.15, 0.2, 0.35)


def _checker_material(cells=4, px=32):
    """Diffuse BSDF <- Image Texture (an 8-bit sRGB checker, cells x cells, Linear, Repeat) <- Mapping
    (scale 1.5, moved by 0.1) <- UV Map 'UVMap'."""
    y, x = np.mgrid[0:px, 0:px]
    on = ((x * cells // px) + (y * cells // px)) % 2 == 0
    rgb = np.where(on[..., None], LIGHT_CHECK, DARK_CHECK)
    image = bpy.data.images.new("Checker", px, px, alpha=False)
    image.pixels.foreach_set(np.concatenate([rgb, np.ones((px, px, 1))], axis=2).astype(np.float32).ravel())
    mat = new_material("Checker")
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = image
    mapping = nt.nodes.new("ShaderNodeMapping")
    mapping.inputs["Scale"].default_value = (1.5, 1.5, 1.0)
    mapping.inputs["Location"].default_value = (0.1, 0.0, 0.0)
    uv = nt.nodes.new("ShaderNodeUVMap")
    uv.uv_map = "UVMap"
    nt.links.new(uv.outputs["UV"], mapping.inputs["Vector"])
    nt.links.new(mapping.outputs["Vector"], tex.inputs["Vector"])
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Color"])
    nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


def _scene(cuts):
    ground = grid("Ground", 2.0, cuts, material=_checker_material())
    box_object("Cube", (0.2, 0.1, 0.0), (0.6, 0.5, 0.4), (0.6, 0.6, 0.6))
    sun_and_sky((0.5, 0.3, 0.0), 3.0, 0.05, (0.3, 0.35, 0.4))
    return ground


def test_textured_corners_and_light_only_corners_against_cycles(addon):
    ground = _scene(cuts=15)
    addon.show_in_viewport = False
    select_only(ground)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    radiance = attribute(ground, "Radiosity")[:, :3]
    addon.contents, addon.attribute_name = "LIGHT", "Light"
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    light = attribute(ground, "Light")[:, :3]
    assert ground.data[CONTENTS_KEY] == "LIGHT" and addon["_last_contents"] == "LIGHT"
    ref_radiance = cycles_diffuse_bake(ground, samples=256)
    ref_light = cycles_diffuse_bake(ground, samples=256, name="CyclesLight", colour=False)
    for ours, ref in ((radiance, ref_radiance), (light, ref_light)):
        e = relative_errors(ours, ref)
        assert np.sqrt(np.mean(e ** 2)) < 0.03 and np.quantile(e, 0.99) < 0.1
        assert abs(ours.mean() / ref.mean() - 1) < 0.01
    # the checker shows: radiance over light is the albedo there, and it takes both checks' values
    albedo = radiance[:, 0] / np.maximum(light[:, 0], 1e-9)
    assert albedo.min() < 0.05 and albedo.max() > 0.7


def test_textured_lightmap_texels_and_light_only_texels_against_cycles(addon):
    W = 32
    ground = _scene(cuts=0)
    ground.data.uv_layers.new(name=UV_NAME)         # the lightmap on a copy of the texture's UVs
    ground.data.uv_layers.active = ground.data.uv_layers["UVMap"]
    addon.output, addon.lightmap_size, addon.show_in_viewport = "TEXTURE", W, False
    select_only(ground)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    radiance = image_pixels("Ground Radiosity")[..., :3].copy()
    addon.contents = "LIGHT"
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    image = bpy.data.images["Ground Radiosity"]
    assert image[CONTENTS_KEY] == "LIGHT"
    light = image_pixels("Ground Radiosity")[..., :3]
    ref_radiance = cycles_texture_bake(ground, "CyclesRadiance", W, samples=256, pass_filter={"DIRECT", "INDIRECT",
                                                                                              "COLOR"})
    ref_light = cycles_texture_bake(ground, "CyclesLight", W, samples=256, pass_filter={"DIRECT", "INDIRECT"})
    # texels away from the cube's footprint (its contact texels are tested in test_lightmap_contact.py)
    x = (np.arange(W) + 0.5) / W * 2 - 1
    away = ~(((x > 0.2 - 0.1) & (x < 0.6 + 0.1))[None, :] & ((x > 0.1 - 0.1) & (x < 0.5 + 0.1))[:, None])

    def errors(ours, ref):
        m, r = ours.mean(axis=2), ref.mean(axis=2)
        return np.abs(m - r) / np.maximum(r, 0.05 * r[away].mean())
    # light only has no texture edges, only the cube's shadow's: every texel (on the shadow's edge,
    # Blender 5.0 differs, see below)
    e = errors(light, ref_light)[away]
    assert np.median(e) < 0.01 and np.quantile(e, 0.9) < 0.03
    if bpy.app.version >= (5, 1):
        assert np.sqrt(np.mean(e ** 2)) < 0.03
    # radiance: from Blender 5.1 on every texel; Blender 5.0's texture bake averages a texel's
    # samples over its middle half only (and reads the texture's edges a texel off), where Blender
    # 5.2 averages over the whole texel as the add-on does: there only the median is compared
    e = errors(radiance, ref_radiance)[away]
    if bpy.app.version >= (5, 1):
        assert np.median(e) < 0.005 and np.quantile(e, 0.9) < 0.02 and np.sqrt(np.mean(e ** 2)) < 0.04
    else:
        assert np.median(e) < 0.03
    ratio = radiance[away, 0] / light[away, 0]
    assert ratio.min() < 0.1 and ratio.max() > 0.6          # the checker in the texels
