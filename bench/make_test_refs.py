"""Small per-corner Cycles references of the single-light scenes, for the Blender tests.

    .venv/bin/python bench/make_test_refs.py [--samples 2048] [--kinds point spot sun area disk world]

For each kind, builds bench/scenes.py single_light(kind) (ground 2 x 2 m in 20 x 20 quads, a 0.4 m box
standing on it, a floating 0.4 m plate; 1,712 corners) and bakes the three objects with Cycles
(bench/cycles_bake.py: COMBINED = exitant radiance B / pi per face corner, 128 bounces, no clamping, no
denoising, adaptive sampling OFF) with seeds 0 and 1, then writes tests/blender/data/single_<kind>.npz
(float32, compressed, 17-37 KB) in bench/refs.py's format, readable with refs.load(path, objects):

    ground, box, plate                      (2, L, 3) corner values of each seed
    ground__weights, box__weights, ...      (L,) corner areas in m^2
    meta                                    JSON: scene "single_<kind>", params {"kind": kind}, objects,
                                            corners, samples, seeds, seconds, blender, scene_hash, noise

A test rebuilds the scene with scenes.build(meta["scene"]) (or single_light(kind)), checks the hash
through refs.load(path, [bpy.data.objects[n] for n in meta["objects"]]) and compares its values with
the mean of the two seeds (bench/metrics.py). The reference's noise (mean of the seeds, over the lit
corners) is stored in meta["noise"] and printed.

Regenerate after any change to single_light() (the hash check then refuses the old files). Last run
(Blender 5.0.1, this 2-core machine, while a long reference bake ran alongside): 2,048 samples, 2.1 to
8.0 s per bake, 55 s for all six kinds; noise of the mean over the lit corners 0.10-0.13% pooled,
at most 0.25% on one object (the box under the spot).
"""
import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)

import bpy  # noqa: E402,F401

import refs  # noqa: E402
import scenes  # noqa: E402

DATA = os.path.join(ROOT, "tests", "blender", "data")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=2048)
    ap.add_argument("--kinds", nargs="+", default=list(scenes.SINGLE_KINDS))
    ap.add_argument("--out", default=DATA)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    for kind in args.kinds:
        desc = scenes.single_light(kind)
        arrays, meta = refs.make_reference(desc, args.samples, (0, 1), log=lambda s: print(s, flush=True))
        path = os.path.join(args.out, f"single_{kind}.npz")
        refs.save(path, arrays, meta)
        n = meta["noise"]["all"]
        print(f"single_{kind}: {sum(desc['corners'].values())} corners, {path} {os.path.getsize(path) / 1e3:.0f} KB, "
              f"noise of the mean {100 * n['mean']:.3f}% (lit {100 * n['mean_lit']:.3f}%); worst object lit "
              f"{100 * max(v['mean_lit'] for k, v in meta['noise'].items() if k != 'all'):.3f}%", flush=True)
    print(f"all done in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
