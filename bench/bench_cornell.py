"""Headline benchmark (`make bench`): the Cornell box at about 5,000 patches, raycast + Gauss-Seidel.

    .venv/bin/python bench/bench_cornell.py [--patch-size 0.02] [--mathutils] [--json PATH]

Prints each stage's time, the total, rays cast, peak memory, the solver's iterations, and the error
of the per-surface mean radiance (B / pi) against the Cycles reference means (bench/common.py).
--mathutils also bakes a smaller box with both ray backends (embree and mathutils.bvhtree) in this
run and prints the speed ratios.
"""
import argparse
import json
import os
import platform
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402

from common import (CYCLES_REFERENCE, HEADLINE_PATCH_SIZE, SURFACES, cornell, means_error,  # noqa: E402
                    quiet_bake, surface_means)


def headline(patch_size, form_factors, solver, tolerance):
    scene, groups = cornell()
    result, seconds, warns = quiet_bake(scene, patch_size=patch_size, form_factors=form_factors,
                                        solver=solver, tolerance=tolerance)
    st = result.stats
    means = surface_means(result.face_radiosity / np.pi, scene, groups)
    rms, mx = means_error(means)
    print(f"Cornell box: {st['n_patches']} patches (patch_size {patch_size} m), form factors {form_factors}, "
          f"solver {solver} to {tolerance:g}; {os.cpu_count()} CPUs, {platform.processor() or platform.machine()}")
    for stage, t in st["timings"].items():
        print(f"  {stage:<14} {t:8.3f} s")
    print(f"  cpu time       {st['cpu_seconds']:8.3f} s (all threads; load average {os.getloadavg()[0]:.2f})")
    print(f"  rays           {st['rays']:,}")
    print(f"  peak memory    {st['peak_rss_bytes'] / 2**20:.0f} MiB (F matrix {st['transport_bytes'] / 2**20:.0f} MiB)")
    print(f"  solver         {st['iterations']} iterations, residual {st['residual']:.2e}, "
          f"converged {st['converged']}")
    print("  mean radiance B/pi per surface (W m^-2 sr^-1) vs Cycles reference:")
    per_surface = {}
    for name in SURFACES:
        m, r = means[name], np.array(CYCLES_REFERENCE[name])
        err = float(np.linalg.norm(m - r) / np.linalg.norm(r))
        per_surface[name] = err
        print(f"    {name:<8} {m[0]:.4f} {m[1]:.4f} {m[2]:.4f}   ref {r[0]:.3f} {r[1]:.3f} {r[2]:.3f}   "
              f"error {err * 100:5.2f}%")
    print(f"  surface-mean error: rms {rms * 100:.2f}%, max {mx * 100:.2f}%")
    for w in warns:
        print(f"  warning: {w}")
    return {"patch_size": patch_size, "form_factors": form_factors, "solver": solver, "tolerance": tolerance,
            "n_patches": st["n_patches"], "timings": st["timings"], "cpu_seconds": st["cpu_seconds"],
            "load_average": os.getloadavg()[0], "rays": st["rays"],
            "peak_rss_bytes": st["peak_rss_bytes"], "iterations": st["iterations"], "residual": st["residual"],
            "means": {k: v.tolist() for k, v in means.items()}, "error_rms": rms, "error_max": mx,
            "error_per_surface": per_surface, "warnings": warns}


def mathutils_ratio(patch_size):
    """Bake the same box with embree and with mathutils.bvhtree; ratios of stage times."""
    import bpy  # noqa: F401  (makes `mathutils` importable)
    scene, _ = cornell()
    rows = {}
    for backend in ("embree", "mathutils"):
        result, seconds, _ = quiet_bake(scene, patch_size=patch_size, ray_backend=backend)
        st = result.stats
        rows[backend] = {"total": st["timings"]["total"], "form_factors": st["timings"]["form_factors"],
                         "probe": st["timings"]["probe"], "rays": st["rays"], "n_patches": st["n_patches"],
                         "face_radiosity": result.face_radiosity}
    e, m = rows["embree"], rows["mathutils"]
    diff = float(np.abs(e.pop("face_radiosity") - m.pop("face_radiosity")).max())
    ratio = {k: m[k] / e[k] for k in ("total", "form_factors", "probe")}
    print(f"ray backends on {e['n_patches']} patches (patch_size {patch_size} m), {e['rays']:,} rays each:")
    for k in ("probe", "form_factors", "total"):
        print(f"  {k:<13} embree {e[k]:7.3f} s   mathutils {m[k]:8.3f} s   ratio x{ratio[k]:.1f}")
    print(f"  rays/s: embree {e['rays'] / e['total']:,.0f}, mathutils {m['rays'] / m['total']:,.0f}; "
          f"max |B difference| {diff:.3g} W/m^2 (same seed, same sample points)")
    return {"patch_size": patch_size, "embree": e, "mathutils": m, "ratio": ratio, "max_abs_difference": diff}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--patch-size", type=float, default=HEADLINE_PATCH_SIZE)
    ap.add_argument("--form-factors", default="raycast")
    ap.add_argument("--solver", default="gauss_seidel")
    ap.add_argument("--tolerance", type=float, default=1e-4)
    ap.add_argument("--mathutils", action="store_true", help="also measure the mathutils.bvhtree fallback")
    ap.add_argument("--mathutils-patch-size", type=float, default=0.1,
                    help="patch size of the backend comparison (default 0.1 m: a few hundred patches)")
    ap.add_argument("--json", help="write the numbers to this JSON file")
    args = ap.parse_args(argv)
    out = {"headline": headline(args.patch_size, args.form_factors, args.solver, args.tolerance)}
    if args.mathutils:
        out["mathutils"] = mathutils_ratio(args.mathutils_patch_size)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=float)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
