"""Print every number quoted in docs/stability.md, measured now (about 1 minute).

    .venv/bin/python bench/stability_numbers.py [--json docs/bench/stability.json]

The scenes are the ones of tests/stability (tests/stability/cases.py); the tests assert the truth,
this script prints the measured errors the document quotes.
"""
import argparse
import json
import os
import sys
import warnings

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import ROOT  # noqa: E402  (puts the repository on sys.path, loads the core)

import numpy as np  # noqa: E402

from radiosity_addon.core import Scene, SolverDiverged  # noqa: E402
from tests.support.scenes import closed_box  # noqa: E402
from radiosity_addon.core.solvers import SOLVERS  # noqa: E402
from tests.stability.cases import (form_factor, parallel_rectangles, perpendicular_rectangles,  # noqa: E402
                                   point_to_parallel_rectangle, quiet_bake, receiver_emitter, spectral_radius,
                                   square, wall_on_floor)
from tests.stability.test_openings import brightness_ratio  # noqa: E402

OUT = {}


def record(key, value, fmt="{:.4g}"):
    OUT[key] = value
    shown = value if isinstance(value, str) else (fmt.format(value) if np.isscalar(value) else value)
    print(f"  {key:<58} {shown}")


def hemicube():
    print("1. hemicube aliasing")
    s = 0.02
    truth = parallel_rectangles(s, s, 1.0)
    pair = lambda dx=0.0: receiver_emitter(square(0, s, True, -s / 2, -s / 2), square(1, s, False, -s / 2 + dx, -s / 2))
    for res in (64, 128, 256, 512, 1024):
        v, _ = form_factor(pair(), "hemicube", 1.0, hemicube_resolution=res)
        record(f"0.02 m square at 1 m, hemicube {res}: error", v / truth - 1, "{:+.1%}")
    for m in ("analytic", "raycast"):
        v, _ = form_factor(pair(), m, 1.0)
        record(f"0.02 m square at 1 m, {m}: error", v / truth - 1, "{:+.2e}")
    for res in (128, 512):
        errs = []
        for f in np.arange(8) / 8:
            dx = f * 2 / res
            t = 0.5 * (point_to_parallel_rectangle(-s / 2 + dx, s / 2 + dx, -s / 2, s / 2, 1.0)
                       + point_to_parallel_rectangle(-s / 2 - dx, s / 2 - dx, -s / 2, s / 2, 1.0))
            errs.append(form_factor(pair(dx), "hemicube", 1.0, hemicube_resolution=res)[0] / t - 1)
        record(f"sub-pixel moves (8 x 1/8 px), hemicube {res}: error range",
               f"{min(errs):+.1%} .. {max(errs):+.1%}")
    off = receiver_emitter(square(0, 0.01, True, -0.005, -0.005), square(1, 0.01, False, 0.3, 0.2))
    truth = point_to_parallel_rectangle(0.3, 0.31, 0.2, 0.21, 1.0)
    for res in (128, 256, 512, 1024):
        v, _ = form_factor(off, "hemicube", 1.0, hemicube_resolution=res)
        record(f"0.01 m square 0.36 m off axis at 1 m, hemicube {res}", v / truth - 1, "{:+.1%}")


def coincident():
    print("2. near-coincident surfaces, leaks")
    for gap in (1e-2, 1e-3):
        truth = parallel_rectangles(1, 1, gap)
        scene = receiver_emitter(square(0, 1, True), square(gap, 1, False))
        for m in ("analytic", "raycast", "hemicube", "montecarlo"):
            v, r = form_factor(scene, m, 0.25)
            record(f"unit squares {gap:g} m apart (F={truth:.6f}), {m}: error", v / truth - 1, "{:+.3%}")
            if gap == 1e-3 and m == "analytic":
                record("  ... escape fraction 1-F: truth / measured", f"{1 - truth:.2e} / {1 - v:.2e}")
    record("ray_epsilon of that scene (m)", receiver_emitter(square(0, 1, True), square(1e-3, 1, False)).ray_epsilon)
    for method in ("analytic", "raycast", "hemicube", "montecarlo"):
        for thick in (0.0, 0.01):
            r = quiet_bake(wall_on_floor("emitter", thick), patch_size=0.25, form_factors=method, solver="direct")
            p = r.patches
            far = (p.face == 0) & (p.corners[:, :, 0].min(axis=1) >= 1 + thick - 1e-9)
            near = (p.face == 0) & (p.corners[:, :, 0].max(axis=1) <= 1 + 1e-9)
            H = r.irradiance[:, 0]
            record(f"wall on floor (thickness {thick}), {method}: far/near irradiance", H[far].max() / H[near].mean(),
                   "{:.3g}")


def shared_edges():
    print("3. shared edges")
    exact = perpendicular_rectangles(1, 1, 1)
    scene = receiver_emitter([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], [(0, 0, 0), (0, 0, 1), (1, 0, 1), (1, 0, 0)])
    for m in ("analytic", "raycast", "hemicube", "montecarlo"):
        for ps in (1.0, 0.25, 0.1):
            v, _ = form_factor(scene, m, ps)
            record(f"perpendicular squares, {m}, patch {ps}: error", v / exact - 1, "{:+.3%}")
    box, _ = closed_box(reflectance=0.5, emission=1.0)
    r = quiet_bake(box, patch_size=1.0, form_factors="analytic", solver="direct")
    F = r.transport.F
    n = r.patches.normal
    record("unit cube, one patch per face: adjacent F (mean)", float(F[np.abs(n @ n.T) < 0.5].mean()), "{:.6f}")
    record("unit cube: raw row sum max", r.stats["ff_row_sum_raw_max"], "{:.6f}")


def overestimation():
    print("4. form factors too large (solvers called directly)")
    rho_v = 0.98
    box, _ = closed_box(reflectance=rho_v, emission=0.0, occluders=[((0.3, 0.3, 0.3), (0.6, 0.6, 0.6))])
    em = np.zeros((box.n_faces, 3))
    em[1] = 1.0
    r = quiet_bake(Scene(box.vertices, box.faces, box.reflectance, em), patch_size=0.2, solver="direct")
    F0, rho, e, A = r.transport.F, r.reflectance, r.emission, r.patches.area
    record("patches", len(A), "{}")
    for s in (1.02, 1.05, 1.15):
        F = (F0.astype(np.float64) * s).astype(np.float32)
        record(f"scale {s}: spectral radius of R F", spectral_radius(rho[:, :1] * F.astype(np.float64)), "{:.5f}")
        for name, fn in SOLVERS.items():
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    B, info = fn(F, rho, e, A, tol=1e-4)
                    out = (f"returned converged={info.converged} after {info.iterations}, residual {info.residual:.3g}, "
                           f"B in [{B.min():.3g}, {B.max():.3g}]")
                    if caught:
                        out += "; warns: " + str(caught[0].message)[:70]
                except SolverDiverged as exc:
                    out = "SolverDiverged: " + str(exc)[:80]
            record(f"scale {s}: {name}", out)
    for method in ("raycast", "hemicube", "montecarlo"):
        b2, _ = closed_box(reflectance=0.9, emission=1.0, occluders=[((0.45, 0.45, 0.45), (0.452, 0.452, 0.452))])
        rr = quiet_bake(b2, patch_size=0.25, form_factors=method, solver="direct")
        record(f"bake {method}, 2 mm cube in 1 m box: raw row sum max -> after balance",
               f"{rr.stats['ff_row_sum_raw_max']:.4f} -> {rr.transport.row_sums().max():.7f}")


def reflectance():
    print("5. reflectance near 1")
    box, _ = closed_box(reflectance=0.999, emission=1.0, occluders=[((0.3, 0.3, 0.3), (0.6, 0.6, 0.6))])
    for m in ("raycast", "hemicube", "montecarlo"):
        for sv in ("direct", "conjugate_gradient", "gauss_seidel", "jacobi"):
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                from radiosity_addon.core import bake
                r = bake(box, patch_size=0.2, form_factors=m, solver=sv)
            err = float(np.abs(r.radiosity / 1000 - 1).max())
            w = [str(c.message)[:50] for c in caught if "planar" not in str(c.message)]
            record(f"rho 0.999 furnace, {m} + {sv}: max error, iterations",
                   f"{err:.2e}, {r.stats['iterations']} it, converged {r.stats['converged']}" + (f"; {w[0]}" if w else ""))


def ratios():
    print("6. huge patch-size ratios")
    for tiny in (2e-3, 2e-4):
        occ = [((0.5 - tiny / 2,) * 3, (0.5 + tiny / 2,) * 3), ((0.1, 0.1, 0.2), (0.9, 0.9, 0.201))]
        box, _ = closed_box(reflectance=0.9, emission=1.0, occluders=occ)
        for m in ("raycast", "hemicube", "montecarlo"):
            r = quiet_bake(box, patch_size=0.25, form_factors=m, solver="direct")
            A = r.patches.area
            record(f"tiny cube {tiny} m, {m}: area ratio, raw row max, recip err, furnace err",
                   f"{A.max() / A.min():.3g}, {r.stats['ff_row_sum_raw_max']:.3f}, "
                   f"{r.transport.reciprocity_error():.2g}, {np.abs(r.radiosity / 10 - 1).max():.2g}")
    tiny = 0.01
    scene = receiver_emitter(square(0, tiny, True, -tiny / 2, -tiny / 2), square(0.1, 1.0, False, -0.5, -0.5))
    truth = point_to_parallel_rectangle(-0.5, 0.5, -0.5, 0.5, 0.1)
    record("1 cm receiver under 1 m emitter: truth F", truth, "{:.5f}")
    for m, kw in (("analytic", {}), ("raycast", {}), ("hemicube", {}), ("montecarlo", dict(rays_per_patch=1024)),
                  ("montecarlo", dict(rays_per_patch=16384))):
        for seed in ((0, 1, 2) if m == "montecarlo" else (0,)):
            v, r = form_factor(scene, m, 1.0, seed=seed, **kw)
            record(f"  {m} {kw or ''} seed {seed}: error (raw row sum)", f"{v / truth - 1:+.1%} ({r.stats['ff_row_sum_raw_max']:.3g})")


def openings():
    print("7. small openings (closure tolerance)")
    for rho_v, h in ((0.9, 0.02), (0.9, 0.1), (0.99, 0.05), (0.99, 0.1), (0.999, 0.05)):
        for m in ("raycast", "montecarlo", "hemicube"):
            record(f"hole {h} m in 1 m box, rho {rho_v}, {m}: brighter than black patch by",
                   brightness_ratio(h, rho_v, m), "{:+.2%}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=os.path.join(ROOT, "docs", "bench", "stability.json"))
    args = ap.parse_args(argv)
    for section in (hemicube, coincident, shared_edges, overestimation, reflectance, ratios, openings):
        section()
    with open(args.json, "w") as fh:
        json.dump(OUT, fh, indent=0, default=float)
    print(f"wrote {os.path.relpath(args.json, ROOT)}")


if __name__ == "__main__":
    main()
