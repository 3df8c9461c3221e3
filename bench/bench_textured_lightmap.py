"""Issue 20's target: a textured one-quad ground's lightmap against Cycles' texture bakes, radiance
and light only, per texel, with Cycles' time at equal error measured in the same run.

    .venv52/bin/python bench/bench_textured_lightmap.py [--size 256] [--ref-samples 256] [--samples 16 64 256]

The scene: a 4 m ground, one quad, whose Base Color is an 8-bit sRGB image (256 x 256: an 8 x 8
checker of two colours with a smooth gradient and fine stripes) through a Mapping node (scale 2:
the image repeats twice each way), a grey cube and a red UV sphere resting on it; a sun (3 degrees),
a 200 W point lamp of radius 0.1 m and a sky of strength 0.5. Only the ground is baked (Output
Texture, --size pixels, on a copy of its UVs as RadiosityLightmap), once with Contents Radiance and
once Light Only, default settings otherwise, each timed. Cycles bakes the same UV layout: Diffuse with
Direct + Indirect + Color (radiance) and with Direct + Indirect (light only), twice (seeds 0, 1) at
--ref-samples for the reference, adaptive sampling off; then at each --samples for the curve.
Compared per texel as bench/metrics.py does (rms of the RGB difference over the reference's rms,
noise-corrected by the two seeds). Blender 5.2 (its texture bake averages each texel's samples
over the whole texel, as the add-on does; 5.0 averages the middle half only).
"""
import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, ROOT)

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import cycles_bake  # noqa: E402
import cycles_curve  # noqa: E402
import metrics  # noqa: E402

UV_NAME = "RadiosityLightmap"
RADIANCE_PASSES = {"DIRECT", "INDIRECT", "COLOR"}
LIGHT_PASSES = {"DIRECT", "INDIRECT"}


def _diffuse(name, rgb):
    mat = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0):
        mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    out, bsdf = nt.nodes.new("ShaderNodeOutputMaterial"), nt.nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Color"].default_value = (*rgb, 1.0)
    nt.links.new(bsdf.outputs[0], out.inputs["Surface"])
    return mat


def _ground_image(n=256):
    y, x = np.mgrid[0:n, 0:n] / n
    check = ((np.floor(x * 8) + np.floor(y * 8)) % 2)[..., None]
    light, dark = np.array([0.85, 0.8, 0.7]), np.array([0.25, 0.3, 0.45])
    rgb = check * light + (1 - check) * dark
    rgb = rgb * (0.8 + 0.2 * x[..., None]) * (0.9 + 0.1 * np.sin(2 * np.pi * 24 * y))[..., None]
    image = bpy.data.images.new("ground texture", n, n, alpha=False)
    image.pixels.foreach_set(np.concatenate([np.clip(rgb, 0, 1), np.ones((n, n, 1))], axis=2).astype(np.float32).ravel())
    image.pack()
    return image


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mesh.primitive_plane_add(size=4.0)
    ground = bpy.context.object
    ground.name = "Ground"
    mat = _diffuse("ground", (1, 1, 1))
    nt = mat.node_tree
    bsdf = next(n for n in nt.nodes if n.type == "BSDF_DIFFUSE")
    tex, mapping, uv = (nt.nodes.new(k) for k in ("ShaderNodeTexImage", "ShaderNodeMapping", "ShaderNodeUVMap"))
    tex.image = _ground_image()
    mapping.inputs["Scale"].default_value = (2.0, 2.0, 1.0)
    uv.uv_map = "UVMap"
    nt.links.new(uv.outputs["UV"], mapping.inputs["Vector"])
    nt.links.new(mapping.outputs["Vector"], tex.inputs["Vector"])
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Color"])
    ground.data.materials.append(mat)
    ground.data.uv_layers.new(name=UV_NAME)
    ground.data.uv_layers.active = ground.data.uv_layers["UVMap"]
    bpy.ops.mesh.primitive_cube_add(size=0.6, location=(0.5, 0.4, 0.3), rotation=(0, 0, 0.4))
    bpy.context.object.data.materials.append(_diffuse("grey", (0.6, 0.6, 0.6)))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.4, location=(-0.6, -0.3, 0.4))
    bpy.ops.object.shade_smooth()
    bpy.context.object.data.materials.append(_diffuse("red", (0.7, 0.15, 0.1)))
    bpy.ops.object.light_add(type="SUN", rotation=(0.6, 0.2, 0.3))
    bpy.context.object.data.energy, bpy.context.object.data.angle = 3.0, np.radians(3.0)
    bpy.ops.object.light_add(type="POINT", location=(1.0, -1.2, 1.8))
    bpy.context.object.data.energy, bpy.context.object.data.shadow_soft_size = 200.0, 0.1
    world = bpy.data.worlds.new("World")
    if bpy.app.version < (5, 0):
        world.use_nodes = True
    world.node_tree.nodes["Background"].inputs[0].default_value = (0.5, 0.6, 0.8, 1.0)
    world.node_tree.nodes["Background"].inputs[1].default_value = 0.5
    bpy.context.scene.world = world
    return ground


def _pixels(image):
    px = np.empty(image.size[0] * image.size[1] * 4, dtype=np.float32)
    image.pixels.foreach_get(px)
    return px.reshape(-1, 4)[:, :3].astype(np.float64)


def cycles_bake_texture(obj, size, samples, seed, passes):
    """(H*W,3) Cycles Diffuse texture bake of obj with `passes`, and its seconds."""
    cycles_bake.configure(samples, seed)
    bpy.context.scene.render.bake.margin = 0
    image = bpy.data.images.get("cycles target") or bpy.data.images.new("cycles target", size, size, float_buffer=True)
    nodes = obj.material_slots[0].material.node_tree.nodes
    node = nodes.get("bench target") or nodes.new("ShaderNodeTexImage")
    node.name, node.image = "bench target", image
    nodes.active = node
    obj.data.uv_layers.active = obj.data.uv_layers[UV_NAME]
    for o in bpy.context.view_layer.objects:
        o.select_set(o == obj)
    bpy.context.view_layer.objects.active = obj
    t = time.perf_counter()
    if bpy.ops.object.bake(type="DIFFUSE", pass_filter=passes, target="IMAGE_TEXTURES") != {"FINISHED"}:
        raise RuntimeError("Cycles bake failed")
    seconds = time.perf_counter() - t
    obj.data.uv_layers.active = obj.data.uv_layers["UVMap"]
    return _pixels(image), seconds


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--ref-samples", type=int, default=256)
    ap.add_argument("--samples", type=int, nargs="*", default=[16, 64, 256])
    ap.add_argument("--exact", action="store_true",
                    help="also bake with Adaptive Texels off (every texel point gathered), in the same run")
    args = ap.parse_args(argv)
    ground = build()
    import radiosity_addon
    radiosity_addon.register()
    rs = bpy.context.scene.radiosity
    rs.output, rs.lightmap_size, rs.show_in_viewport = "TEXTURE", args.size, False
    print(f"Blender {bpy.app.version_string}, {os.cpu_count()} CPUs, load {os.getloadavg()}")
    for contents, passes in (("RADIANCE", RADIANCE_PASSES), ("LIGHT", LIGHT_PASSES)):
        rs.contents = contents
        for o in bpy.context.view_layer.objects:
            o.select_set(o == ground)
        bpy.context.view_layer.objects.active = ground
        seeds = [cycles_bake_texture(ground, args.size, args.ref_samples, seed, passes) for seed in (0, 1)]
        ref = {"ground": np.stack([s[0] for s in seeds])}
        rows = []
        for adaptive in (True, False) if args.exact else (True,):
            rs.lightmap_adaptive = adaptive
            for o in bpy.context.view_layer.objects:
                o.select_set(o == ground)
            bpy.context.view_layer.objects.active = ground
            t = time.perf_counter()
            if bpy.ops.radiosity.bake() != {"FINISHED"}:
                print(f"add-on bake failed: {rs.last_error}")
                return 1
            seconds = time.perf_counter() - t
            row = metrics.compare({"ground": _pixels(bpy.data.images["Ground Radiosity"])}, ref)["all"]
            rows.append((seconds, row))
            print(f"{contents}: add-on, Adaptive Texels {'on' if adaptive else 'off'}, {seconds:.1f} s "
                  f"({rs.last_summary}); per texel vs Cycles {args.ref_samples} x 2 seeds ({seeds[0][1]:.1f} s "
                  f"each): error {100 * row['error']:.2f}%, noise-corrected {100 * row['corrected']:.2f}%")
        rs.lightmap_adaptive = True
        ours_seconds, row = rows[0]
        curve = []
        for n in args.samples:
            vals, sec = cycles_bake_texture(ground, args.size, n, 7, passes)
            r = metrics.compare({"ground": vals}, ref)["all"]
            curve.append({"samples": n, "seconds": sec, "adaptive": False, "corrected": r["corrected"],
                          "error": r["error"]})
            print(f"  Cycles {n:5d} samples: {sec:6.1f} s, texel error {100 * r['error']:.2f}% "
                  f"(corrected {100 * r['corrected']:.2f}%)")
        at = cycles_curve.time_at_error(curve, row["corrected"])["off"]
        print(f"  Cycles at the add-on's error: {cycles_curve.describe_time(at)}; add-on {ours_seconds:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
