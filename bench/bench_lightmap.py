"""Lightmap texels of the Cornell box against Cycles texture bakes on the same UV layout, and Cycles'
time at equal error, measured in the same run.

    .venv/bin/python bench/bench_lightmap.py [--size 128] [--samples 16 64 256 1024] [--ref-samples 4096]
                                             [--step 0.017] [--uv smart|pack]

Builds bench/scenes.cornell_tessellated(step). Every compared object gets the UV map RadiosityLightmap
before the bake: by default Smart UV Project (coplanar faces in one island; the scene's walls are
grids of about 4 cm faces, and Lightmap Pack, what the add-on makes when the map is missing, would
give every face its own box of a few texels); --uv pack leaves it to the add-on. The add-on bakes with
default settings apart from output TEXTURE and lightmap_size (wall-clock timed, one click). Cycles
then bakes COMBINED (B / pi, as the lightmap) into float images of the same size on the same UV map,
one object at a time (objects share materials), at each --samples, and twice (seeds 0, 1) at
--ref-samples for the reference. Compared: texels wholly inside the UV islands (coverage 1; border
texels are filtered differently by the two), per texel as bench/metrics.py does per corner (rms of
the RGB difference over rms of the reference, noise-corrected by the two reference seeds).
Results also go to bench/results/lightmap.json; the reference images (float16) to bench/refs/, reused
by later runs with the same size, UV method, step, reference samples, geometry and UV layout.
"""
import argparse
import json
import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "scripts"))

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import cycles_bake  # noqa: E402
import cycles_curve  # noqa: E402
import metrics  # noqa: E402
import scenes  # noqa: E402

UV_NAME = "RadiosityLightmap"


def _select(objs):
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    for o in objs:
        o.select_set(True)
    bpy.context.view_layer.objects.active = objs[0]


def smart_uv(objs, margin_px, size):
    """RadiosityLightmap by Smart UV Project on each object (the active UV map is given back)."""
    for o in objs:
        me = o.data
        before = me.uv_layers.active.name if me.uv_layers.active is not None else None
        me.uv_layers.active = me.uv_layers.new(name=UV_NAME)
        _select([o])
        bpy.ops.object.mode_set(mode="EDIT")
        bpy.ops.mesh.select_all(action="SELECT")
        bpy.ops.uv.smart_project(angle_limit=math.radians(66), island_margin=2 * margin_px / size)
        bpy.ops.object.mode_set(mode="OBJECT")
        if before is not None:
            me.uv_layers.active = me.uv_layers[before]


def pixels(image):
    px = np.empty(image.size[0] * image.size[1] * 4, dtype=np.float32)
    image.pixels.foreach_get(px)
    return px.reshape(-1, 4)[:, :3].astype(np.float64)


def full_texels(obj, size):
    """Flat indices of the texels wholly inside obj's RadiosityLightmap triangles."""
    from radiosity_addon.core.outputs.texels import rasterize
    me = obj.data
    me.calc_loop_triangles()
    tri = np.empty(3 * len(me.loop_triangles), dtype=np.int64)
    me.loop_triangles.foreach_get("loops", tri)
    uv = np.empty(2 * len(me.loops))
    me.uv_layers[UV_NAME].data.foreach_get("uv", uv)
    L = len(me.loops)
    tx = rasterize(uv.reshape(-1, 2), np.zeros((L, 3)), np.tile((0.0, 0.0, 1.0), (L, 1)), np.zeros(L, int),
                   tri.reshape(-1, 3), size, size, samples=1)
    return tx.texel[tx.coverage >= 1 - 1e-9]


def cycles_texture_bake(objs, size, samples, seed):
    """{name: (H*W,3)} Cycles COMBINED texture bakes of objs, and the total seconds of the bakes."""
    cycles_bake.configure(samples, seed)
    scene = bpy.context.scene
    scene.render.bake.margin = 0
    out, seconds = {}, 0.0
    for o in objs:
        name = f"{o.name} Cycles"
        image = bpy.data.images.get(name) or bpy.data.images.new(name, size, size, float_buffer=True)
        for slot in o.material_slots:
            nodes = slot.material.node_tree.nodes
            node = nodes.get("bench target") or nodes.new("ShaderNodeTexImage")
            node.name = "bench target"
            node.image = image
            nodes.active = node
        o.data.uv_layers.active = o.data.uv_layers[UV_NAME]
        _select([o])
        t = time.perf_counter()
        if bpy.ops.object.bake(type="COMBINED", target="IMAGE_TEXTURES") != {"FINISHED"}:
            raise RuntimeError(f"Cycles bake of {o.name} failed")
        seconds += time.perf_counter() - t
        out[o.name] = pixels(image)
    return out, seconds


def _ref_path(args):
    return os.path.join(HERE, "refs", f"lightmap_{args.size}_{args.uv}_{args.step:g}_{args.ref_samples}.npz")


def _layout_hash(objs):
    """Hash of the compared objects' vertex positions and RadiosityLightmap UVs: a stored reference
    is only used for the same geometry and layout."""
    import hashlib
    h = hashlib.sha256(bpy.app.version_string.encode())
    for o in objs:
        me = o.data
        co = np.zeros(len(me.vertices) * 3)
        me.vertices.foreach_get("co", co)
        uv = np.zeros(len(me.loops) * 2)
        me.uv_layers[UV_NAME].data.foreach_get("uv", uv)
        h.update(o.name.encode())
        h.update(np.round(co, 6).tobytes())
        h.update(np.round(uv, 6).tobytes())
    return h.hexdigest()


def save_reference(args, objs, seed, vals, seconds):
    """Keep a reference seed's images in bench/refs/ (committed, float16), keyed by the layout hash."""
    path = _ref_path(args)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    data = dict(np.load(path)) if os.path.exists(path) else {}
    if str(data.get("hash", "")) != _layout_hash(objs):
        data = {}
    for k, v in vals.items():
        data[f"{seed}/{k}"] = v.astype(np.float16)          # (committed: half the size; 0.05% steps)
    data[f"{seed}/__seconds"] = np.float64(seconds)
    data["hash"] = np.array(_layout_hash(objs))
    np.savez_compressed(path, **data)


def load_reference(args, objs):
    """[(values, seconds)] per seed from bench/refs/, or None when missing or for another layout."""
    path = _ref_path(args)
    if not os.path.exists(path):
        return None
    data = np.load(path)
    if str(data["hash"]) != _layout_hash(objs) or any(f"{s}/__seconds" not in data for s in (0, 1)):
        return None
    return [({o.name: data[f"{s}/{o.name}"].astype(np.float64) for o in objs}, float(data[f"{s}/__seconds"]))
            for s in (0, 1)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--samples", type=int, nargs="+", default=[16, 64, 256, 1024])
    ap.add_argument("--ref-samples", type=int, default=4096)
    ap.add_argument("--step", type=float, default=0.017)
    ap.add_argument("--uv", choices=("smart", "pack"), default="smart")
    ap.add_argument("--exact", action="store_true",
                    help="also bake with Adaptive Texels off (every texel point gathered), in the same run")
    args = ap.parse_args(argv)

    desc = scenes.cornell_tessellated(step=args.step)
    objs = [bpy.data.objects[n] for n in desc["objects"]]
    import radiosity_addon
    radiosity_addon.register()
    rs = bpy.context.scene.radiosity
    if args.uv == "smart":
        smart_uv(objs, rs.lightmap_margin, args.size)
    rs.output = "TEXTURE"
    rs.lightmap_size = args.size
    _select(objs)
    t = time.perf_counter()
    result = bpy.ops.radiosity.bake()
    ours_seconds = time.perf_counter() - t
    if result != {"FINISHED"}:
        print(f"add-on bake failed: {rs.last_error}")
        return 1
    print(f"add-on: {rs.last_summary}; {ours_seconds:.1f} s wall clock")
    keep = {o.name: full_texels(o, args.size) for o in objs}
    ours = {o.name: pixels(bpy.data.images[f"{o.name} Radiosity"])[keep[o.name]] for o in objs}
    exact = None
    if args.exact:
        rs.lightmap_adaptive = False
        _select(objs)
        t = time.perf_counter()
        if bpy.ops.radiosity.bake() != {"FINISHED"}:
            print(f"add-on bake failed: {rs.last_error}")
            return 1
        exact_seconds = time.perf_counter() - t
        rs.lightmap_adaptive = True
        print(f"add-on, Adaptive Texels off: {rs.last_summary}; {exact_seconds:.1f} s wall clock "
              f"(adaptive: {exact_seconds / ours_seconds:.2f}x faster)")
        exact = {o.name: pixels(bpy.data.images[f"{o.name} Radiosity"])[keep[o.name]] for o in objs}
    seeds = []
    cached = load_reference(args, objs)
    for seed in (0, 1):
        if cached is not None:
            vals, sec = cached[seed]
            print(f"Cycles reference {args.ref_samples} samples, seed {seed}: stored ({sec:.1f} s when baked)")
        else:
            vals, sec = cycles_texture_bake(objs, args.size, args.ref_samples, seed)
            save_reference(args, objs, seed, vals, sec)
            print(f"Cycles reference {args.ref_samples} samples, seed {seed}: {sec:.1f} s")
        seeds.append({k: v[keep[k]] for k, v in vals.items()})
    ref = {k: np.stack([s[k] for s in seeds]) for k in keep}
    table = metrics.compare(ours, ref)
    print(metrics.format_table(table, f"add-on texels vs Cycles {args.ref_samples} x 2 seeds "
                                      f"({sum(len(v) for v in keep.values())} full texels)"))
    if exact is not None:
        print(metrics.format_table(metrics.compare(exact, ref), "the same, Adaptive Texels off"))
    curve = []
    for n in args.samples:
        vals, sec = cycles_texture_bake(objs, args.size, n, seed=7)
        row = metrics.compare({k: v[keep[k]] for k, v in vals.items()}, ref)["all"]
        curve.append({"samples": n, "seconds": sec, "adaptive": False, "corrected": row["corrected"],
                      "error": row["error"]})
        print(f"Cycles {n:5d} samples: {sec:7.1f} s, texel error {100 * row['error']:.2f}% "
              f"(corrected {100 * row['corrected']:.2f}%)")
    mine = table["all"]["corrected"]
    at = cycles_curve.time_at_error(curve, mine)["off"]
    print(f"Cycles at the add-on's error ({100 * mine:.2f}%): {cycles_curve.describe_time(at)}; "
          f"add-on {ours_seconds:.1f} s")
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    with open(os.path.join(HERE, "results", "lightmap.json"), "w") as f:
        json.dump({"args": vars(args), "addon_seconds": ours_seconds, "summary": rs.last_summary,
                   "table": table, "curve": curve, "cycles_at_equal_error": at[:3]}, f, indent=1, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
