"""Two-seed Cycles per-corner references of the corpus scenes, cached under bench/corpus/refs/.

    .venv/bin/python bench/corpus/refs.py                    # bake every missing or stale reference
    .venv/bin/python bench/corpus/refs.py --scenes A B ...   # only these (missing or stale)
    .venv/bin/python bench/corpus/refs.py --force ...        # re-bake even when fresh
    .venv/bin/python bench/corpus/refs.py --status           # list fresh / stale / missing, bake nothing

Each scene (bench/corpus/scenes.py) is built and baked by bench/refs.py's make_reference: Cycles
COMBINED into a corner attribute, WITHOUT adaptive sampling, seeds 0 and 1, `desc["samples"]` per
seed (1024 open scenes, 2048 half open, 4096 closed rooms; --samples overrides), 128 bounces, no
clamping, no denoiser (bench/cycles_bake.py). It is written to refs/<scene>.npz in bench/refs.py's
format (readable with its load()), the corner values in float16 (the weights float32), compressed,
and its meta carries, besides bench/refs.py's scene_hash / setup_hash / noise / seconds per seed,
the corpus' geometry_hash (the evaluated scene: modifiers, instances, corner normals, image pixels) and
shading_hash (node links and settings), the scene's classes and the load average while it baked. A
reference is fresh when all four hashes match the scene built now; load() below refuses a stale one.
--rehash adds the hashes missing from a reference (a hash added to the corpus after it was baked) when
every hash it has matches the scene built now; it bakes nothing.
"""
import argparse
import datetime
import json
import os
import sys
import time

if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import _path
    _path.setup()

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import refs as bench_refs  # noqa: E402  (bench/refs.py)
from corpus import scenes as corpus_scenes  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
REFS = os.path.join(HERE, "refs")
HASH_KEYS = ("scene_hash", "setup_hash", "geometry_hash", "shading_hash")


def path_of(name, folder=REFS):
    return os.path.join(folder, f"{name}.npz")


def read_meta(path):
    with np.load(path) as z:
        return json.loads(str(z["meta"]))


def status(desc, folder=REFS, hashes=None):
    """("fresh" | "stale" | "missing", meta or None, reason) of the built scene's reference."""
    path = path_of(desc["scene"], folder)
    if not os.path.exists(path):
        return "missing", None, f"no {os.path.relpath(path)}"
    meta = read_meta(path)
    hashes = hashes or corpus_scenes.scene_hashes(desc)
    bad = [k for k in HASH_KEYS if meta.get(k) != hashes[k] and hashes[k] not in meta.get(f"equivalent_{k}es", [])]
    if bad:
        return "stale", meta, ", ".join(f"{k} {meta.get(k)} -> {hashes[k]}" for k in bad)
    return "fresh", meta, ""


def load(desc, folder=REFS):
    """(seeds {name: (2,L,3)}, weights {name: (L,)}, meta) of the built scene; ValueError if missing or stale."""
    state, meta, reason = status(desc, folder)
    if state != "fresh":
        raise ValueError(f"{desc['scene']}: reference {state}: {reason}; bake it with "
                         f".venv/bin/python bench/corpus/refs.py --scenes {desc['scene']}")
    return bench_refs.load(path_of(desc["scene"], folder))       # hashes checked by status()


def save(path, arrays, meta):
    """bench/refs.py's npz layout; corner values float16, weights float32, compressed."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    out = {k: v.astype(np.float32 if k.endswith("__weights") else np.float16) for k, v in arrays.items()}
    np.savez_compressed(path, meta=np.array(json.dumps(meta)), **out)


def bake(desc, samples=None, seeds=(0, 1), folder=REFS, log=print):
    """Bake the built scene's reference and write it. Returns its meta."""
    samples = int(samples or desc["samples"])
    load_before = os.getloadavg()
    arrays, meta = bench_refs.make_reference(desc, samples, seeds, log=log)
    meta.update(corpus_scenes.scene_hashes(desc))
    meta["classes"] = desc["classes"]
    meta["loadavg"] = [round(x, 2) for x in load_before] + [round(x, 2) for x in os.getloadavg()]
    # the noise of what is stored (float16): recomputed from the rounded values
    stored = {k: v.astype(np.float16).astype(np.float64) for k, v in arrays.items()}
    meta = bench_refs._finish_meta(stored, meta)
    save(path_of(desc["scene"], folder), arrays, meta)
    return meta


def rehash(desc, folder=REFS):
    """Add the hashes a reference lacks, if all those it has match the built scene. Returns what it did."""
    path = path_of(desc["scene"], folder)
    if not os.path.exists(path):
        return "missing"
    hashes = corpus_scenes.scene_hashes(desc)
    with np.load(path) as z:
        meta = json.loads(str(z["meta"]))
        arrays = {k: z[k] for k in z.files if k != "meta"}
    lacking = [k for k in HASH_KEYS if k not in meta]
    bad = [k for k in HASH_KEYS if k in meta and meta[k] != hashes[k]]
    if bad:
        return f"stale ({', '.join(bad)}): not rehashed, bake it"
    if not lacking:
        return "fresh"
    meta.update({k: hashes[k] for k in lacking})
    meta.setdefault("rehashed", []).append({"added": lacking, "date": datetime.datetime.now().isoformat(timespec="seconds")})
    np.savez_compressed(path, meta=np.array(json.dumps(meta)), **arrays)
    return f"added {', '.join(lacking)}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", default=None, help="corpus scene names (default: all)")
    ap.add_argument("--samples", type=int, default=None, help="per seed (default: the scene's own)")
    ap.add_argument("--force", action="store_true", help="re-bake fresh references too")
    ap.add_argument("--status", action="store_true", help="only list each reference's state")
    ap.add_argument("--rehash", action="store_true",
                    help="add missing hashes to references whose present hashes all match (no bake)")
    ap.add_argument("--out", default=REFS)
    args = ap.parse_args(argv)
    names = args.scenes or corpus_scenes.names()
    unknown = [n for n in names if n not in corpus_scenes.SCENES]
    if unknown:
        ap.error(f"unknown scenes {unknown}; known: {corpus_scenes.names()}")
    t0 = time.perf_counter()
    log = lambda s: print(s, flush=True)       # noqa: E731
    done = []
    for name in names:
        desc = corpus_scenes.build(name)
        state, meta, reason = status(desc, args.out)
        corners = sum(desc["corners"].values())
        if args.rehash:
            log(f"{name:<46} {rehash(desc, args.out)}")
            continue
        if args.status or (state == "fresh" and not args.force):
            extra = (f"{meta['samples']} x {len(meta['seeds'])} samples, {sum(meta['seconds']):.0f} s, noise "
                     f"{100 * meta['noise']['all']['mean']:.2f}%") if meta else ""
            log(f"{name:<46} {corners:>5} corners  {state:<7} {reason or extra}")
            continue
        log(f"{name}: {corners} corners, {state} ({reason}): baking {args.samples or desc['samples']} samples x 2 seeds")
        t = time.perf_counter()
        meta = bake(desc, args.samples, folder=args.out, log=log)
        n = meta["noise"]["all"]
        size = os.path.getsize(path_of(name, args.out)) / 1e3
        log(f"{name}: wrote {size:.0f} KB in {time.perf_counter() - t:.0f} s; noise of the mean "
            f"{100 * n['mean']:.3f}% (lit {100 * n['mean_lit']:.3f}%), load {meta['loadavg']}")
        done.append(name)
    log(f"{len(done)} baked in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
