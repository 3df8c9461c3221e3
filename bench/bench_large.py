"""Large scenes through the add-on: the furnished room (bench/scenes.py `furnished`, about 100k mesh
faces) baked with the DEFAULT settings (one click), wall-clock time, peak memory and, in its furnace
form (every surface emits 0.1 and reflects 0.5: the exact answer is 0.2 at every corner), the error at
every corner.

    .venv/bin/python bench/bench_large.py [--size 1.0 0.5 0.25] [--lit] [--json out.json]

--size scales the scene's face count (rug_step grows as 1/sqrt(size), heads drop a subdivision level
below 0.5): memory and time against scene size. Each size runs in its own process, so peak RSS is that
bake's. The issue's target: about 100k faces within 2 minutes and 3 GB, every corner within 1% of 0.2.
"""
import argparse
import json
import os
import resource
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def params_for(size):
    """scenes.furnished() parameters for a scene of about `size` x 100k faces."""
    return {"rug_step": 0.014 / max(size, 1e-3) ** 0.5, "head_levels": 2 if size >= 0.5 else 1}


def child(size, lit):
    sys.path[:0] = [HERE, ROOT]
    import bpy
    import numpy as np

    import bench_scenes
    import scenes

    desc = scenes.furnished(glow=not lit, **params_for(size))
    faces = sum(len(bpy.data.objects[n].data.polygons) for n in desc["objects"])
    corners = sum(desc["corners"].values())
    values, seconds, settings, summary, error = bench_scenes.addon_bake(desc)
    out = {"size": size, "faces": faces, "corners": corners, "seconds": seconds, "summary": summary,
           "error": error, "maxrss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20}
    attr = settings.get("attribute_name", "Radiosity")
    if not lit and attr in values:
        rows, worst = bench_scenes.furnace_report(values[attr])
        d = np.concatenate([np.abs(v - 0.2).max(axis=1) / 0.2 for v in values[attr].values()])
        out.update(rows=rows, worst=worst, within_1pct=float((d <= 0.01).mean()), max_rel=float(d.max()),
                   off_1pct={n: int((np.abs(v - 0.2).max(axis=1) > 0.002).sum()) for n, v in values[attr].items()})
    print("RESULT " + json.dumps(out), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=float, nargs="+", default=[1.0])
    ap.add_argument("--lit", action="store_true", help="lamps instead of the furnace (time and memory only)")
    ap.add_argument("--json", default=os.path.join(HERE, "results", "large.json"))
    ap.add_argument("--child", type=float, default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child is not None:
        return child(a.child, a.lit)
    results = []
    for size in a.size:
        t = time.perf_counter()
        cmd = [sys.executable, os.path.abspath(__file__), "--child", str(size)] + (["--lit"] if a.lit else [])
        p = subprocess.run(cmd, capture_output=True, text=True)
        line = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")]
        if p.returncode or not line:
            print(f"size {size}: failed (exit {p.returncode})\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}")
            continue
        r = json.loads(line[-1][7:])
        r["process_seconds"] = time.perf_counter() - t
        results.append(r)
        print(f"\n=== furnished x{size}: {r['faces']} faces, {r['corners']} corners: bake {r['seconds']:.1f} s, "
              f"peak RSS {r['maxrss_gb']:.2f} GB  {r['summary']}" + (f"  PROBLEM: {r['error']}" if r["error"] else ""))
        if "rows" in r:
            print(f"  corners within 1% of 0.2: {100 * r['within_1pct']:.2f}%  (worst {100 * r['max_rel']:.1f}%)")
            for n, row in r["rows"].items():
                off = r["off_1pct"].get(n, sum(r["off_1pct"].values()))
                print(f"    {n:<10} {row['corners']:>7d} corners  rms {100 * row['rms']:6.2f}%  min {row['min']:.4f}  "
                      f"max {row['max']:.4f}  beyond 1%: {off}")
            for d, n, i, p_, v in r["worst"]:
                print(f"    worst: {n} corner {i} at {p_}: {v} (off by {d:.4f})")
    os.makedirs(os.path.dirname(a.json), exist_ok=True)
    with open(a.json, "w") as f:
        json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
