"""Cycles' own speed-vs-error curve on a benchmark scene, measured in one process.

    .venv/bin/python bench/cycles_curve.py SCENE --samples 16 64 256 1024 [--threshold 0.01]

Builds SCENE (bench/scenes.py), loads its reference bench/refs/<scene>.npz (bench/refs.py; refused if
stale), then for every sample count bakes with adaptive sampling on (threshold 0.01, Blender's
default) and off (bench/cycles_bake.py; seeds 1000 + k, independent of the reference's), times each
bake call (wall clock) and computes the per-corner error against the reference (bench/metrics.py:
raw, reference-noise-corrected, over all corners and lit corners). Prints a table and writes
docs/bench/cycles_curve_<scene>.csv. For the furnace the reference is the exact 0.2 (no noise).

time_at_error(curve, error) interpolates Cycles' time to reach a per-corner error (log-log between
the two measured points around it), takes the faster of adaptive on / off and always says how the
number was obtained: "interpolated", "at most" (the error is above the whole curve: the cheapest
measured bake already reaches it), "extrapolated" (below the curve, from the slope of its last two
points, only while that slope is steeper than -0.25 against both time and samples) or "not reached"
(below the curve and the curve has flattened: adaptive sampling stopping early, or a bias floor).
"""
import argparse
import csv
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import cycles_bake  # noqa: E402
import metrics  # noqa: E402
import refs  # noqa: E402
import scenes  # noqa: E402

#: extrapolate below the curve only while its last segment still falls at least this steeply in log-log,
#: against time and against samples (pure Monte Carlo noise: -0.5)
MIN_SLOPE = 0.25
FURNACE_VALUE = 0.2                 # 0.1 / (1 - 0.5), every corner, every channel
CSV_FIELDS = ["scene", "adaptive", "threshold", "samples", "seed", "seconds", "error", "corrected", "error_lit",
              "corrected_lit", "ref_noise", "ref_noise_lit", "mean_error_area", "corners"]


def exact_furnace_reference(desc):
    """{name: (2,L,3)} two identical copies of the exact 0.2 (zero reference noise) and corner areas."""
    seeds = {n: np.full((2, c, 3), FURNACE_VALUE) for n, c in desc["corners"].items()}
    weights = {n: scenes.corner_areas(bpy.data.objects[n]) for n in desc["objects"]}
    return seeds, weights


def reference_for(desc, path=None):
    """(seeds, weights, meta) of the current scene: the exact answer for the furnace, else the stored
    reference bench/refs/<scene>.npz (hash-checked)."""
    if desc["scene"] == "furnace":
        s, w = exact_furnace_reference(desc)
        return s, w, {"scene": "furnace", "samples": None, "exact": FURNACE_VALUE}
    path = path or os.path.join(refs.REFS, f"{desc['scene']}.npz")
    return refs.load(path, [bpy.data.objects[n] for n in desc["objects"]])


def measure(desc, ref_seeds, weights, samples, threshold=0.01, modes=(True, False), log=print):
    """Bake the described scene for each sample count and mode; returns a list of row dicts (CSV_FIELDS)."""
    rows = []
    for adaptive in modes:
        for k, n in enumerate(samples):
            seed = 1000 + k
            vals, sec = cycles_bake.bake_corners(desc["objects"], n, seed=seed, adaptive=adaptive, threshold=threshold)
            r = metrics.compare(vals, ref_seeds, weights)["all"]
            row = {"scene": desc["scene"], "adaptive": adaptive, "threshold": threshold if adaptive else 0.0,
                   "samples": n, "seed": seed, "seconds": sec, "error": r["error"], "corrected": r["corrected"],
                   "error_lit": r["error_lit"], "corrected_lit": r["corrected_lit"], "ref_noise": r["noise"],
                   "ref_noise_lit": r["noise_lit"], "mean_error_area": r["mean_error_area"], "corners": r["corners"]}
            rows.append(row)
            log(format_row(row))
    return rows


def format_row(row):
    return (f"  adaptive {'on ' if row['adaptive'] else 'off'} {row['samples']:6d} samples {row['seconds']:8.2f} s   "
            f"per-corner error {100 * row['error']:6.2f}% (noise-corrected {100 * row['corrected']:6.2f}%, "
            f"lit {100 * row['corrected_lit']:6.2f}%)")


def write_csv(rows, path):
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items() if k in CSV_FIELDS})


def read_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["adaptive"] = r["adaptive"] == "True"
        for k in CSV_FIELDS[2:]:
            r[k] = float(r[k])
    return rows


def _mode_time(points, error):
    """points: [(samples, seconds, err)] sorted by samples. (seconds, samples, flag)."""
    pts = [(s, t, e) for s, t, e in points if t > 0 and e == e]     # drop NaN errors
    if not pts:
        return None, None, "no data"
    if error >= pts[0][2]:
        return pts[0][1], pts[0][0], "at most"
    if error <= 0:
        return None, None, "not reached"
    for (s0, t0, e0), (s1, t1, e1) in zip(pts[:-1], pts[1:]):
        if e1 <= error:                           # first point reaching it; all before are above it
            if e1 <= 0:                           # below the reference's noise: reached, time unknown
                return t1, s1, "at most"
            f = (math.log(error) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return (math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0))),
                    math.exp(math.log(s0) + f * (math.log(s1) - math.log(s0))), "interpolated")
    if len(pts) < 2:
        return None, None, "not reached"
    (s0, t0, e0), (s1, t1, e1) = pts[-2], pts[-1]
    if e1 <= 0 or e0 <= 0 or t1 <= t0:
        return None, None, "not reached"
    slope_t = (math.log(e1) - math.log(e0)) / (math.log(t1) - math.log(t0))   # d log e / d log t
    slope_s = (math.log(e1) - math.log(e0)) / (math.log(s1) - math.log(s0))   # d log e / d log samples
    if slope_t > -MIN_SLOPE or slope_s > -MIN_SLOPE:     # flattened (adaptive sampling stops, or a bias floor)
        return None, None, "not reached"
    seconds = t1 * math.exp(math.log(error / e1) / slope_t)
    return seconds, s1 * math.exp(math.log(error / e1) / slope_s), "extrapolated"


def time_at_error(curve, error, key="corrected"):
    """Cycles' time to reach per-corner `error` (same measure as curve[key]). curve: rows of measure().
    Returns {"on": (seconds, samples, flag), "off": (...), "best": (seconds, samples, flag, mode)};
    seconds None when not reached. flag in {"interpolated", "at most", "extrapolated", "not reached"}."""
    out = {}
    for mode, adaptive in (("on", True), ("off", False)):
        pts = sorted((r["samples"], r["seconds"], r[key]) for r in curve if bool(r["adaptive"]) == adaptive)
        out[mode] = _mode_time(pts, error)
    cands = [(v[0], v[1], v[2], m) for m, v in out.items() if v[0] is not None]
    out["best"] = min(cands) if cands else (None, None, "not reached", None)
    return out


def describe_time(t):
    """Text of one time_at_error entry."""
    sec, samples, flag = t[:3]
    if sec is None:
        return "not reached" if flag == "not reached" else f"not reached ({flag})"
    return f"{sec:.1f} s (~{samples:.0f} samples, {flag})"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("--samples", type=int, nargs="+", default=[16, 64, 256, 1024])
    ap.add_argument("--threshold", type=float, default=0.01, help="adaptive threshold (Blender default 0.01)")
    ap.add_argument("--ref", default=None, help="reference npz (default bench/refs/<scene>.npz)")
    ap.add_argument("--csv", default=None, help="default docs/bench/cycles_curve_<scene>.csv")
    args = ap.parse_args(argv)
    desc = scenes.build(args.scene)
    seeds, weights, meta = reference_for(desc, args.ref)
    print(f"Cycles curve of {args.scene}: {sum(desc['corners'].values())} corners; reference "
          f"{meta.get('samples')} samples x {len(meta.get('seeds', [0, 0]))} seeds; Blender {bpy.app.version_string}")
    rows = measure(desc, seeds, weights, args.samples, args.threshold, log=lambda s: print(s, flush=True))
    path = args.csv or os.path.join(ROOT, "docs", "bench", f"cycles_curve_{args.scene}.csv")
    write_csv(rows, path)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
