"""High-sample per-corner Cycles references of the benchmark scenes (bench/scenes.py).

    .venv/bin/python bench/refs.py SCENE [--samples N] [--seeds 0 1] [--out bench/refs]
    .venv/bin/python bench/refs.py SCENE --rebake OBJECT ...   (replace those objects' values only)
    .venv/bin/python bench/refs.py SCENE --rehash              (update hashes / noise, no bake)

Builds SCENE, bakes its compared objects with Cycles WITHOUT adaptive sampling once per seed
(bench/cycles_bake.py: COMBINED = exitant radiance B / pi, CORNER attribute, 128 bounces, no clamp,
no denoiser) and writes OUT/<scene>.npz:

    <object>            (S, L, 3) float32: the corner values of each seed
    <object>__weights   (L,) float32: corner areas (face area / corners of the face), m^2
    meta                JSON: scene, params, objects, corners, samples, seeds, seconds per seed,
                        Blender version, scene_hash (corner positions), setup_hash (lights, world,
                        materials), noise per object, date

and prints the reference's own noise per object (bench/metrics.py reference_noise): per seed
N_1 = rms_c |s0 - s1| / sqrt(2) / rms_c |mean|, and of the mean of the seeds N_mean = N_1 / sqrt(2),
over all corners and over the lit ones. load() rebuilds nothing; it checks the stored hash against the
current scene's corner positions, lights, world and materials so a stale reference is refused.
"""
import argparse
import datetime
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import cycles_bake  # noqa: E402
import metrics  # noqa: E402
import scenes  # noqa: E402

REFS = os.path.join(HERE, "refs")
#: default reference samples per scene (chosen from measured noise; see the docstring of main)
DEFAULT_SAMPLES = {"cornell": 8192, "outdoor": 4096, "interior": 32768, "furnace": 1024}


def _bake_seeds(names, samples, seeds, log):
    per_seed, seconds = [], []
    for seed in seeds:
        vals, sec = cycles_bake.bake_corners(names, samples, seed=seed, adaptive=False)
        per_seed.append(vals)
        seconds.append(sec)
        log(f"  seed {seed}: {samples} samples, {sec:.1f} s ({', '.join(names)})")
    arrays = {}
    for n in names:
        arrays[n] = np.stack([v[n] for v in per_seed]).astype(np.float32)
        arrays[n + "__weights"] = scenes.corner_areas(bpy.data.objects[n]).astype(np.float32)
    return arrays, seconds


def make_reference(desc, samples, seeds=(0, 1), log=print):
    """Bake the described (already built) scene once per seed. Returns (arrays dict, meta dict)."""
    arrays, seconds = _bake_seeds(desc["objects"], samples, seeds, log)
    meta = {"scene": desc["scene"], "params": desc["params"], "objects": desc["objects"], "corners": desc["corners"],
            "notes": desc["notes"], "samples": int(samples), "seeds": [int(s) for s in seeds],
            "adaptive": False, "seconds": seconds, "blender": bpy.app.version_string,
            "date": datetime.datetime.now().isoformat(timespec="seconds"), "cpus": os.cpu_count()}
    return arrays, _finish_meta(arrays, meta)


def rebake_objects(path, desc, names, log=print):
    """Re-bake only `names` of the scene (the rest of the scene present and lit as before) with the
    stored samples and seeds, and replace their arrays in the reference at `path`. For objects whose
    corner order (not geometry) changed; the other objects' values stay. Returns (arrays, meta)."""
    with np.load(path) as z:
        meta = json.loads(str(z["meta"]))
        arrays = {k: z[k] for k in z.files if k != "meta"}
    new, seconds = _bake_seeds(list(names), meta["samples"], meta["seeds"], log)
    arrays.update(new)
    meta.setdefault("rebaked", []).append({"objects": list(names), "seconds": seconds,
                                          "date": datetime.datetime.now().isoformat(timespec="seconds")})
    meta["corners"] = desc["corners"]
    return arrays, _finish_meta(arrays, meta)


def rehash(path, desc):
    """Recompute the hashes and noise of an existing reference (no bake) after checking that its
    stored corner-position hash is the current scene's. Returns (arrays, meta)."""
    with np.load(path) as z:
        meta = json.loads(str(z["meta"]))
        arrays = {k: z[k] for k in z.files if k != "meta"}
    h = scenes.scene_hash([bpy.data.objects[n] for n in meta["objects"]])
    if h != meta["scene_hash"]:
        raise ValueError(f"{path}: corner positions changed ({meta['scene_hash']} -> {h}): re-bake instead")
    return arrays, _finish_meta(arrays, meta)


def _finish_meta(arrays, meta):
    """Hashes and noise of the reference (meta updated in place and returned)."""
    objs = [bpy.data.objects[n] for n in meta["objects"]]
    meta["scene_hash"] = scenes.scene_hash(objs)
    meta["setup_hash"] = scenes.setup_hash(objs)
    meta["object_hashes"] = {o.name: scenes.scene_hash([o]) for o in objs}
    noise = {}
    for o in objs:
        s = arrays[o.name]
        lit = metrics.lit_mask(s.mean(axis=0))
        n1, nm = metrics.reference_noise(s)
        n1l, nml = metrics.reference_noise(s, lit)
        noise[o.name] = {"seed": n1, "mean": nm, "seed_lit": n1l, "mean_lit": nml}
    every = {o.name: np.ones(len(arrays[o.name][0]), bool) for o in objs}
    lits = {o.name: metrics.lit_mask(arrays[o.name].mean(axis=0)) for o in objs}
    n1, nm = metrics._pooled_noise({o.name: arrays[o.name] for o in objs}, every)
    n1l, nml = metrics._pooled_noise({o.name: arrays[o.name] for o in objs}, lits)
    noise["all"] = {"seed": n1, "mean": nm, "seed_lit": n1l, "mean_lit": nml}
    meta["noise"] = noise
    return meta


def save(path, arrays, meta, compress=True, dtype=np.float32):
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    arrays = {k: v.astype(dtype) for k, v in arrays.items()}
    (np.savez_compressed if compress else np.savez)(path, meta=np.array(json.dumps(meta)), **arrays)


def load(path, objects=None):
    """(seeds {name: (S,L,3) float64}, weights {name: (L,)}, meta). With `objects` (bpy objects of the
    current scene) the stored hashes are checked (scene_hash: corner positions; setup_hash: lights,
    world, materials): a mismatch raises ValueError (stale reference)."""
    with np.load(path) as z:
        meta = json.loads(str(z["meta"]))
        seeds = {n: z[n].astype(np.float64) for n in meta["objects"]}
        weights = {n: z[n + "__weights"].astype(np.float64) for n in meta["objects"]}
    if objects is not None:
        for key, fn in (("scene_hash", scenes.scene_hash), ("setup_hash", scenes.setup_hash)):
            h = fn(objects)
            accepted = [meta.get(key)] + (meta.get("equivalent_setup_hashes", []) if key == "setup_hash" else [])
            if key in meta and h not in accepted:
                raise ValueError(f"{path}: stale reference ({key} {meta[key]}, current scene {h}); "
                                 f"rebuild it with bench/refs.py {meta['scene']}")
    return seeds, weights, meta


def print_noise(meta, out=print):
    out(f"reference noise of {meta['scene']} ({meta['samples']} samples x {len(meta['seeds'])} seeds; "
        f"per seed | mean of the seeds; all corners, lit corners):")
    for k, n in meta["noise"].items():
        c = meta["corners"].get(k, sum(meta["corners"].values()))
        out(f"  {k:<12} {c:>6d} corners  seed {100 * n['seed']:6.3f}%  mean {100 * n['mean']:6.3f}%   "
            f"lit: seed {100 * n['seed_lit']:6.3f}%  mean {100 * n['mean_lit']:6.3f}%")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", help="a key of bench/scenes.py SCENES (cornell, outdoor, interior, furnace, single_*)")
    ap.add_argument("--samples", type=int, default=None, help=f"per seed (default {DEFAULT_SAMPLES})")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--out", default=REFS, help="folder of <scene>.npz (default bench/refs)")
    ap.add_argument("--rebake", nargs="+", metavar="OBJECT", default=None,
                    help="re-bake only these objects into the existing reference (same samples and seeds)")
    ap.add_argument("--rehash", action="store_true",
                    help="add the hashes and noise of this version to an existing reference whose corner "
                         "positions match the current scene (no bake)")
    args = ap.parse_args(argv)
    samples = args.samples or DEFAULT_SAMPLES.get(args.scene, 4096)
    desc = scenes.build(args.scene)
    print(f"{args.scene}: {len(desc['objects'])} objects, {sum(desc['corners'].values())} corners "
          f"{desc['corners']}; Blender {bpy.app.version_string}", flush=True)
    t = time.perf_counter()
    path = os.path.join(args.out, f"{args.scene}.npz")
    log = lambda s: print(s, flush=True)          # noqa: E731
    if args.rehash:
        arrays, meta = rehash(path, desc)
    elif args.rebake:
        arrays, meta = rebake_objects(path, desc, args.rebake, log=log)
    else:
        arrays, meta = make_reference(desc, samples, args.seeds, log=log)
    save(path, arrays, meta)
    print(f"wrote {path} ({os.path.getsize(path) / 1e6:.2f} MB) in {time.perf_counter() - t:.0f} s")
    print_noise(meta)
    return 0


if __name__ == "__main__":
    sys.exit(main())
