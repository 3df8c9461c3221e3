"""The add-on with its DEFAULT settings against per-corner Cycles references, and Cycles' time at equal
error, measured in the same run.

    .venv/bin/python bench/bench_scenes.py --scene cornell|outdoor|interior|furnace|all
                                           [--samples 16 64 256 1024 4096] [--no-curve] [--param KEY=VALUE]
                                           [--max-memory-gb 16]

For each scene: build it (bench/scenes.py), register the add-on, select the compared objects, run
bpy.ops.radiosity.bake() with scene.radiosity untouched (what one click gives; wall-clock timed),
read the corner colour attribute `scene.radiosity.attribute_name` ("Radiosity", B / pi) and, when the
bake is two-sided, "<name>_front" (the side the normal points to, which is the side a Cycles vertex
bake evaluates), and compare per corner (bench/metrics.py) with bench/refs/<scene>.npz (bench/refs.py),
or for the furnace with the exact 0.2 (rms, min, max, worst corners). Then Cycles' curve
(bench/cycles_curve.py, adaptive on and off) on the same scene, and "Cycles needs X s for the same
per-corner error" (noise-corrected errors on both sides; flags say when that is an extrapolation).
Results also go to bench/results/scenes_<scene>.json. Only public add-on API is used
(bpy.ops.radiosity.bake, scene.radiosity, attribute names).
"""
import argparse
import json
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
import scenes  # noqa: E402

SCENE_NAMES = ("cornell", "outdoor", "interior", "furnace")


def addon_bake(desc, overrides=None):
    """Register the add-on, bake the compared objects with default settings (or these `overrides` of
    scene.radiosity's, set in order). Returns ({attribute: {name: (L,3)}}, seconds, settings dict,
    summary, error)."""
    import radiosity_addon
    radiosity_addon.register()
    rs = bpy.context.scene.radiosity
    for k, v in (overrides or {}).items():
        setattr(rs, k, v)
    objs = [bpy.data.objects[n] for n in desc["objects"]]
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    for o in objs:
        o.select_set(True)
    bpy.context.view_layer.objects.active = objs[0]
    settings = {k: getattr(rs, k) for k in ("quality", "patch_size", "auto_patches", "form_factors", "solver",
                                             "tolerance", "rays_per_pair", "gather_error", "two_sided",
                                             "smooth_angle", "attribute_name", "preview_material") if hasattr(rs, k)}
    t = time.perf_counter()
    try:
        result = bpy.ops.radiosity.bake()
    except (MemoryError, RuntimeError) as exc:        # RuntimeError: what bpy.ops makes of a failure
        result = {"FAILED"}
        print(f"add-on bake raised {type(exc).__name__}: {exc}")
    seconds = time.perf_counter() - t
    values = {}
    if result == {"FINISHED"}:
        for attr in (rs.attribute_name, rs.attribute_name + "_front"):
            if all(attr in o.data.color_attributes for o in objs):
                values[attr] = {o.name: cycles_bake.read_corners(o, attr) for o in objs}
    return values, seconds, settings, rs.last_summary, rs.last_error


def furnace_report(vals, exact=cycles_curve.FURNACE_VALUE, worst=5):
    """rms relative error per object and pooled, min / max channel value, the worst corners."""
    rows, pooled, allv = {}, [], []
    for n, v in vals.items():
        d = np.linalg.norm(v - exact, axis=1) / (exact * np.sqrt(3))
        rows[n] = {"rms": metrics.rms(d), "min": float(v.min()), "max": float(v.max()), "corners": len(v)}
        pooled.append(d)
        allv.append(v)
    d = np.concatenate(pooled)
    rows["all"] = {"rms": metrics.rms(d), "min": float(np.concatenate(allv).min()),
                   "max": float(np.concatenate(allv).max()), "corners": len(d)}
    where = []
    for n, v in vals.items():
        obj = bpy.data.objects[n]
        pos = scenes.corner_positions(obj)
        dd = np.abs(v - exact).max(axis=1)
        for i in np.argsort(dd)[::-1][:worst]:
            where.append((float(dd[i]), n, int(i), pos[i].round(3).tolist(), v[i].round(4).tolist()))
    where.sort(reverse=True)
    return rows, where[:worst]


def run_scene(name, samples, curve=True, params=None, log=print, overrides=None):
    out = {"scene": name}
    desc = scenes.build(name, **(params or {}))
    out["params"] = desc["params"]
    out["objects"], out["corners"] = desc["objects"], desc["corners"]
    log(f"\n=== {name}: {len(desc['objects'])} objects, {sum(desc['corners'].values())} corners {desc['corners']}")
    ref_seeds, weights, meta = cycles_curve.reference_for(desc)
    out["reference"] = {k: meta.get(k) for k in ("samples", "seeds", "seconds", "blender", "exact")}
    values, seconds, settings, summary, error = addon_bake(desc, overrides)
    out.update(addon_seconds=seconds, addon_settings=settings, addon_summary=summary, addon_error=error)
    log(f"add-on {'default ' if not overrides else ''}bake ({settings.get('quality')}, two_sided={settings.get('two_sided')}): {seconds:.1f} s  "
        f"{summary}" + (f"  PROBLEM: {error}" if error else ""))
    out["compare"] = {}
    for attr, vals in values.items():
        res = metrics.compare(vals, ref_seeds, weights)
        out["compare"][attr] = res
        log(metrics.format_table(res, f"per-corner error of '{attr}' against the "
                                 + ("exact 0.2" if name == "furnace" else f"Cycles reference ({meta['samples']} samples x 2)")))
        if name == "furnace":
            rows, worst = furnace_report(vals)
            out.setdefault("furnace", {})[attr] = {"rows": rows, "worst": worst}
            log(f"  furnace '{attr}': exact 0.2; per object rms |v - 0.2| / |0.2|, min, max channel value:")
            for n, r in rows.items():
                log(f"    {n:<10} {r['corners']:>6d} corners  rms {100 * r['rms']:6.2f}%  min {r['min']:.4f}  max {r['max']:.4f}")
            for d, n, i, p, v in worst:
                log(f"    worst: {n} corner {i} at {p}: {v} (off by {d:.4f})")
    if not values:
        log("  no attribute written: nothing to compare")
    if curve:
        rows = cycles_curve.measure(desc, ref_seeds, weights, samples, log=log)
        out["curve"] = rows
        for attr, res in out["compare"].items():
            e = res["all"]["corrected"]
            t = cycles_curve.time_at_error(rows, e)
            out.setdefault("cycles_at_equal_error", {})[attr] = t
            log(f"Cycles needs {cycles_curve.describe_time(t['best'])} [adaptive {t['best'][3]}] for the same "
                f"per-corner error as '{attr}' ({100 * e:.2f}% noise-corrected; add-on {seconds:.1f} s); "
                f"adaptive on: {cycles_curve.describe_time(t['on'])}, off: {cycles_curve.describe_time(t['off'])}")
    import radiosity_addon
    radiosity_addon.unregister()
    return out


def _key_values(items):
    """{key: value} of KEY=VALUE strings, each value read as JSON where it parses (numbers, true) and
    kept as a string otherwise (PREVIEW)."""
    out = {}
    for kv in items:
        k, v = kv.split("=", 1)
        try:
            out[k] = json.loads(v)
        except ValueError:
            out[k] = v
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="all", choices=SCENE_NAMES + ("all",))
    ap.add_argument("--samples", type=int, nargs="+", default=[16, 64, 256, 1024, 4096], help="Cycles curve samples")
    ap.add_argument("--no-curve", action="store_true", help="skip the Cycles curve")
    ap.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                    help="scene builder parameter (one scene only), e.g. --param light=plain for the Cornell "
                         "box with a plain two-sided Emission light (same Cycles reference)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="add-on setting instead of its default (scene.radiosity, in order), e.g. --set quality=PREVIEW "
                         "or --set auto_patches=500; results then go to scenes_<name>_custom.json")
    ap.add_argument("--max-memory-gb", type=float, default=16.0,
                    help="address-space limit of this process (default 16; 0 = none): a bake that needs more "
                         "fails with MemoryError instead of waking the system's OOM killer")
    args = ap.parse_args(argv)
    names = SCENE_NAMES if args.scene == "all" else (args.scene,)
    params, overrides = _key_values(args.param), _key_values(args.set)
    if params and len(names) > 1:
        ap.error("--param needs one --scene")
    if args.max_memory_gb > 0:
        import resource
        lim = int(args.max_memory_gb * 2 ** 30)
        resource.setrlimit(resource.RLIMIT_AS, (lim, lim))
    os.makedirs(os.path.join(ROOT, "bench", "results"), exist_ok=True)
    for name in names:
        out = run_scene(name, args.samples, curve=not args.no_curve, params=params,
                        log=lambda s: print(s, flush=True), overrides=overrides)
        path = os.path.join(ROOT, "bench", "results", f"scenes_{name}{'_custom' if overrides else ''}.json")
        with open(path, "w") as f:
            json.dump(out, f, indent=1, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o))
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
