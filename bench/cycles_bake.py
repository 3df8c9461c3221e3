"""Cycles per-corner bakes of named objects of the current Blender scene.

    values, seconds = bake_corners(["floor", "back"], samples=1024, seed=0, adaptive=False)

COMBINED bake (exitant radiance B / pi in W m^-2 sr^-1, emission included, linear RGB) into a CORNER
FLOAT_COLOR attribute (bake target VERTEX_COLORS): Cycles evaluates each face corner at its vertex
with the corner's shading normal (flat faces: the face normal; smooth: the interpolated vertex
normal; sharp edges split it). Settings: CPU, max, diffuse and transparent bounces 128 (glossy,
transmission, volume 0; a ray through a lamp is a transparent bounce, and with 0 the lamps would
absorb the light reaching them, see docs/bench/corpus.md), clamping off, no denoising, caustics off, light tree on, adaptive sampling on
or off with the given threshold, `seed`, `samples`. Only the named objects are selected, and the view
layer's material override (the add-on's preview) is removed during the bake and put back afterwards.
"""
import time

import bpy
import numpy as np

ATTRIBUTE = "CyclesBake"


def configure(samples, seed=0, adaptive=False, threshold=0.01, min_samples=0):
    """Cycles render settings for a reference-grade bake (see module docstring)."""
    scn = bpy.context.scene
    scn.render.engine = "CYCLES"
    cy = scn.cycles
    cy.device = "CPU"
    cy.samples = int(samples)
    cy.seed = int(seed)
    cy.use_animated_seed = False
    cy.use_adaptive_sampling = bool(adaptive)
    cy.adaptive_threshold = float(threshold)
    cy.adaptive_min_samples = int(min_samples)
    cy.time_limit = 0.0
    cy.use_denoising = False
    cy.max_bounces = 128
    cy.diffuse_bounces = 128
    cy.glossy_bounces = 0
    cy.transmission_bounces = 0
    cy.volume_bounces = 0
    # a ray through a lamp (point, spot, area) counts as a transparent bounce: with 0 Cycles' lamps
    # absorb the light that reaches them (a closed room reads up to 13% darker); Blender's default is 8
    cy.transparent_max_bounces = 128
    cy.sample_clamp_direct = 0.0
    cy.sample_clamp_indirect = 0.0
    cy.caustics_reflective = False
    cy.caustics_refractive = False
    cy.blur_glossy = 0.0
    cy.use_light_tree = True
    scn.render.threads_mode = "AUTO"
    b = scn.render.bake
    b.target = "VERTEX_COLORS"
    b.use_selected_to_active = False
    b.use_pass_direct = b.use_pass_indirect = True
    b.use_pass_emit = b.use_pass_diffuse = b.use_pass_glossy = b.use_pass_transmission = True


def read_corners(obj, name):
    """(L,3) float64 RGB of the CORNER FLOAT_COLOR attribute `name` of obj's mesh."""
    a = obj.data.color_attributes[name]
    if a.domain != "CORNER" or a.data_type != "FLOAT_COLOR":
        raise ValueError(f"{obj.name}.{name} is {a.data_type} on {a.domain}, not FLOAT_COLOR on CORNER")
    buf = np.empty(len(a.data) * 4, dtype=np.float32)
    a.data.foreach_get("color", buf)
    return buf.reshape(-1, 4)[:, :3].astype(np.float64)


def bake_corners(names, samples, seed=0, adaptive=False, threshold=0.01, attribute=ATTRIBUTE):
    """Bake `names` (object names) of the current scene; returns ({name: (L,3) float64}, seconds),
    seconds = wall-clock time of the bpy.ops.object.bake call (scene sync included). The attribute
    `attribute` is created (or reused) on each mesh and left there holding the values."""
    configure(samples, seed, adaptive, threshold)
    objs = [bpy.data.objects[n] for n in names]
    vl = bpy.context.view_layer
    override, vl.material_override = vl.material_override, None
    active = []
    try:
        for o in vl.objects:
            o.select_set(False)
        for o in objs:
            me = o.data
            if attribute not in me.color_attributes:
                me.color_attributes.new(attribute, "FLOAT_COLOR", "CORNER")
            active.append(me.color_attributes.active_color_name)
            me.color_attributes.active_color_name = attribute
            o.select_set(True)
        vl.objects.active = objs[0]
        t = time.perf_counter()
        result = bpy.ops.object.bake(type="COMBINED", target="VERTEX_COLORS")
        seconds = time.perf_counter() - t
        if result != {"FINISHED"}:
            raise RuntimeError(f"Cycles bake returned {result}")
        values = {o.name: read_corners(o, attribute) for o in objs}
    finally:
        vl.material_override = override
        for o, name in zip(objs, active):
            if name and name in o.data.color_attributes:
                o.data.color_attributes.active_color_name = name
    return values, seconds
