"""Speed against accuracy: one reproducible sweep, results in docs/bench/, charts in docs/figures/.

    .venv/bin/python bench/sweep.py [--long] [--only closed,cornell,solvers,cycles,elements] [--no-cycles]

Sections (each writes rows to docs/bench/sweep.json and docs/bench/<section>.csv):
  closed    form-factor error vs time per method on closed forms (parallel unit squares at distance 1:
            F = 0.199825; perpendicular unit squares sharing an edge: F = 0.200044)
  cornell   the same methods on the Cornell box: surface-mean error against a fine converged solve and
            against the Cycles reference means, and the patch-wise field error against the fine solve
  solvers   residual vs iterations and vs seconds for every solver, closed box with occluders, rho 0.5/0.9/0.99
  cycles    Cycles vertex bakes of the same box at increasing sample counts, same machine, same run
  elements  error vs number of patches (uniform subdivision; REFINEMENTS is the hook for adaptive ones)
The default run takes a few minutes on 2 cores; --long adds big sample counts and fine resolutions
(about 20 minutes) and writes docs/bench/*_long.{json,csv} (charts: --long --charts-only).
Timings are wall-clock seconds of bake() (or of Cycles' bake call) on this machine; the load average
at the start is recorded, because other processes share the CPUs.
"""
import argparse
import csv
import datetime
import json
import os
import platform
import sys
import time
import warnings

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402

from common import (CLOSED_FORM_CASES, CYCLES_REFERENCE, ROOT, Scene, cornell, means_error,  # noqa: E402
                    quiet_bake, surface_means)
from tests.support.scenes import closed_box  # noqa: E402
from radiosity_addon.core.solvers import SOLVERS  # noqa: E402

BENCH_DIR = os.path.join(ROOT, "docs", "bench")
FIG_DIR = os.path.join(ROOT, "docs", "figures")

# ------------------------------------------------------------------ configuration
#: Each entry: (label, bake keyword arguments). "method" groups points into one chart series.
def closed_form_configs(long):
    cfg = []
    for ps in (1.0, 0.5, 0.25, 0.1) + ((0.05,) if long else ()):
        cfg.append(("analytic", f"ps {ps}", dict(form_factors="analytic", patch_size=ps)))
        cfg.append(("raycast", f"ps {ps}", dict(form_factors="raycast", patch_size=ps)))
    for res in (32, 64, 128, 256) + ((512,) if long else ()):
        for ps in (0.25, 0.1):
            if ps == 0.1 and res > 128 and not long:
                continue
            cfg.append((f"hemicube ps {ps}", f"res {res}",
                        dict(form_factors="hemicube", patch_size=ps, hemicube_resolution=res)))
    for n in (64, 256, 1024, 4096, 16384) + ((65536,) if long else ()):
        cfg.append(("montecarlo", f"{n} rays", dict(form_factors="montecarlo", patch_size=0.25, rays_per_patch=n)))
    return cfg


CORNELL_PATCH_SIZE = 0.04       # 1,330 patches: every method runs in seconds
MC_SEEDS = (0, 1, 2)


def cornell_configs(long):
    ps = CORNELL_PATCH_SIZE
    cfg = [("analytic", "no occlusion", dict(form_factors="analytic")),
           ("raycast", "1 ray/pair", dict(form_factors="raycast")),
           ("raycast", "4 rays/pair", dict(form_factors="raycast", rays_per_pair=4))]
    cfg += [("hemicube", f"res {r}", dict(form_factors="hemicube", hemicube_resolution=r))
            for r in (32, 64, 128) + ((256,) if long else ())]
    cfg += [("montecarlo", f"{n} rays", dict(form_factors="montecarlo", rays_per_patch=n))
            for n in (256, 1024, 4096) + ((16384,) if long else ())]
    return [(m, lab, {**kw, "patch_size": ps}) for m, lab, kw in cfg]


FINE = dict(form_factors="raycast", patch_size=0.014)          # 10,112 patches, about 1 minute
FINE_LONG = dict(form_factors="raycast", patch_size=0.01)      # 19,557 patches, several minutes

SOLVER_RHOS = (0.5, 0.9, 0.99)
SOLVER_TOL = 1e-7            # below the float32 floor at rho 0.9 and 0.99: shows where each solver stalls
SOLVER_PATCH = 0.1            # closed box with two occluders: 758 patches

#: Element-count sweep. Only uniform subdivision exists in the core; an adaptive or hierarchical
#: scheme plugs in here as name -> function(patch_size) -> bake() keyword arguments, and its rows
#: appear in elements.csv and on the chart without other changes.
REFINEMENTS = {
    "uniform": lambda ps: dict(patch_size=ps),
    # "adaptive": lambda ps: dict(patch_size=ps, refine="adaptive"),       # not in the core yet
    # "hierarchical": lambda ps: dict(patch_size=ps, refine="hierarchical"),
}
ELEMENT_SIZES = (0.1, 0.07, 0.05, 0.04, 0.028, 0.02)      # 252 ... 5,080 patches
ELEMENT_SIZES_LONG = (0.014,)                               # 10,112
ELEMENT_METHODS = (("raycast", {}), ("montecarlo 1024", dict(form_factors="montecarlo", rays_per_patch=1024)))

CYCLES_SAMPLES = (16, 64, 256)
CYCLES_SAMPLES_LONG = (1024, 4096)
CYCLES_GRID = 0.024


# ------------------------------------------------------------------ helpers
def field_error(coarse, fine, skip_faces=()):
    """Area-weighted relative L2 difference of the piecewise-constant radiance fields of two results
    of the same scene: each fine patch compares with the coarse patch of the same face whose centroid
    is nearest. sqrt(sum A (Lc - Lf)^2 / sum A Lf^2) over all channels and faces not in skip_faces."""
    pc, pf = coarse.patches, fine.patches
    num = den = 0.0
    for f in range(fine.scene.n_faces):
        if f in skip_faces:
            continue
        cs, ce = pc.face_first[f], pc.face_first[f + 1]
        fs, fe = pf.face_first[f], pf.face_first[f + 1]
        d = ((pf.centroid[fs:fe, None, :] - pc.centroid[None, cs:ce, :]) ** 2).sum(axis=2)
        near = cs + d.argmin(axis=1)
        diff = coarse.radiosity[near] - fine.radiosity[fs:fe]
        a = pf.area[fs:fe, None]
        num += float((a * diff ** 2).sum())
        den += float((a * fine.radiosity[fs:fe] ** 2).sum())
    return float(np.sqrt(num / den))


def _git_head():
    """The commit the numbers were measured at (read-only), plus a flag if the core has local edits."""
    import subprocess
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "radiosity_addon/core"], cwd=ROOT,
                               capture_output=True, text=True).stdout.strip()
        return head + (" (core modified)" if dirty else "")
    except OSError:
        return None


def log(msg):
    print(msg, flush=True)


def write_csv(name, rows, keys):
    path = os.path.join(BENCH_DIR, f"{name}.csv")
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{r[k]:.6g}" if isinstance(r.get(k), float) else r.get(k)) for k in keys})
    return path


# ------------------------------------------------------------------ sections
def run_closed(long):
    rows = []
    for case, (build, exact) in CLOSED_FORM_CASES.items():
        scene = build()
        for method, label, kw in closed_form_configs(long):
            seeds = tuple(range(5)) if kw["form_factors"] == "montecarlo" else (0,)
            errs, times, cpu = [], [], []
            for seed in seeds:
                res, sec, _ = quiet_bake(scene, solver="direct", seed=seed, **kw)
                errs.append((res.face_irradiance[0, 0] - exact) / exact)
                times.append(sec)
                cpu.append(res.stats["cpu_seconds"])
            rows.append(dict(case=case, method=method, label=label, n_patches=res.stats["n_patches"],
                             seconds=float(np.mean(times)), cpu_seconds=float(np.mean(cpu)), rel_error=float(np.sqrt(np.mean(np.square(errs)))),
                             signed_error=float(errs[0]), seeds=len(seeds), exact=exact,
                             **{k: v for k, v in kw.items()}))
            log(f"  closed {case:<13} {method:<16} {label:<10} {rows[-1]['n_patches']:5d} patches "
                f"{rows[-1]['seconds']:7.3f} s  error {rows[-1]['rel_error'] * 100:8.4f}%")
    return rows


def cornell_reference(long):
    scene, groups = cornell()
    kw = FINE_LONG if long else FINE
    res, sec, warns = quiet_bake(scene, solver="gauss_seidel", tolerance=1e-6, **kw)
    means = surface_means(res.face_radiosity / np.pi, scene, groups)
    rms, mx = means_error(means)
    log(f"  fine reference: raycast {res.stats['n_patches']} patches, {sec:.1f} s, vs Cycles means rms "
        f"{rms * 100:.2f}% max {mx * 100:.2f}%")
    row = dict(n_patches=res.stats["n_patches"], seconds=sec, cpu_seconds=res.stats["cpu_seconds"], means={k: v.tolist() for k, v in means.items()},
               err_cycles_rms=rms, err_cycles_max=mx, **kw)
    return res, means, row


def run_cornell(long, fine, fine_means):
    """Each method at CORNELL_PATCH_SIZE. Monte Carlo is noisy (the light covers few patches), so its
    errors are the rms over MC_SEEDS seeds and its time the mean."""
    scene, groups = cornell()
    light = set(groups["light"].tolist())
    rows = []
    for method, label, kw in cornell_configs(long):
        seeds = MC_SEEDS if kw["form_factors"] == "montecarlo" else (0,)
        acc = []
        for seed in seeds:
            res, sec, warns = quiet_bake(scene, solver="gauss_seidel", seed=seed, **kw)
            means = surface_means(res.face_radiosity / np.pi, scene, groups)
            acc.append((sec, *means_error(means), *means_error(means, fine_means), field_error(res, fine, light),
                        res.stats["cpu_seconds"]))
        a = np.array(acc)
        rms = lambda col: float(np.sqrt((a[:, col] ** 2).mean()))
        rows.append(dict(method=method, label=label, n_patches=res.stats["n_patches"], seconds=float(a[:, 0].mean()),
                         cpu_seconds=float(a[:, 6].mean()),
                         ff_seconds=res.stats["timings"]["form_factors"], rays=res.stats["rays"], seeds=len(seeds),
                         err_cycles_rms=rms(1), err_cycles_max=float(a[:, 2].max()), err_fine_rms=rms(3),
                         err_fine_max=float(a[:, 4].max()), field_error=rms(5),
                         row_sum_raw_max=res.stats["ff_row_sum_raw_max"],
                         iterations=res.stats["iterations"], warnings=" | ".join(w[:80] for w in warns)))
        r = rows[-1]
        log(f"  cornell {method:<10} {label:<12} {r['seconds']:7.2f} s  vs Cycles {r['err_cycles_rms'] * 100:6.2f}%  "
            f"vs fine {r['err_fine_rms'] * 100:6.2f}%  field {r['field_error'] * 100:6.2f}%  ({len(seeds)} seeds)")
    return rows


def solver_scene(rho_v):
    """Closed box (1 m) with two box occluders, uniform reflectance rho_v, lit by its top wall only
    (exitance 1): the spectral radius of R F is rho_v, and the solution is not an eigenvector of R F
    (with uniform emission, the furnace, Krylov solvers finish in one or two steps)."""
    occ = [((0.2, 0.2, 0.2), (0.45, 0.6, 0.5)), ((0.55, 0.3, 0.1), (0.8, 0.5, 0.9))]
    box, _ = closed_box(reflectance=rho_v, emission=0.0, occluders=occ)
    emission = np.zeros((box.n_faces, 3))
    emission[1] = 1.0                        # the z = 1 wall
    return Scene(box.vertices, box.faces, box.reflectance, emission)


def run_solvers(long):
    rows, histories = [], {}
    for rho_v in SOLVER_RHOS:
        res, _, _ = quiet_bake(solver_scene(rho_v), patch_size=SOLVER_PATCH, form_factors="raycast",
                               solver="direct")
        F, area = res.transport.F, res.patches.area
        rho, e = res.reflectance, res.emission
        B_lu = res.radiosity                      # float64 LU of the same float32 F
        for name, fn in SOLVERS.items():
            kw = dict(tol=SOLVER_TOL)
            if name in ("jacobi", "gauss_seidel"):
                kw["maxiter"] = 5000
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                t = time.perf_counter()
                B, info = fn(F, rho, e, area, **kw)
                sec = time.perf_counter() - t
            hist = info.history
            per_sweep = len(e) if name == "southwell" else 1      # southwell counts shots
            it_at = {}
            for tol in (1e-2, 1e-4, 1e-6):
                hit = [(k, s) for k, r, s in hist if r <= tol]
                it_at[tol] = (hit[0][0] / per_sweep, hit[0][1]) if hit else (None, None)
            rows.append(dict(rho=rho_v, solver=name, n_patches=len(e), seconds=sec, iterations=info.iterations,
                             sweeps=info.iterations / per_sweep, residual=info.residual, converged=info.converged,
                             error_vs_lu=float(np.abs(B - B_lu).max() / np.abs(B_lu).max()),
                             it_1e2=it_at[1e-2][0], s_1e2=it_at[1e-2][1],
                             it_1e4=it_at[1e-4][0], s_1e4=it_at[1e-4][1], it_1e6=it_at[1e-6][0], s_1e6=it_at[1e-6][1],
                             warnings=" | ".join(str(w.message)[:90] for w in caught)))
            histories[f"{name}@{rho_v}"] = [(k / per_sweep, r, s) for k, r, s in hist]
            r = rows[-1]
            log(f"  solver rho {rho_v:<5} {name:<19} {r['sweeps']:8.1f} sweeps {sec:7.3f} s  residual "
                f"{info.residual:.2e}  to 1e-4: {r['it_1e4']} it  error vs LU {r['error_vs_lu']:.2e}")
    return rows, histories


def run_cycles(long):
    import bpy  # noqa: F401
    from cycles_reference import CyclesCornell
    cc = CyclesCornell(CYCLES_GRID)
    _, warm, _ = cc.bake(1)
    log(f"  cycles: {cc.n_vertices} vertices; 1-sample warm-up bake {warm:.2f} s (not charted)")
    rows = []
    for s in CYCLES_SAMPLES + (CYCLES_SAMPLES_LONG if long else ()):
        means, sec, v0 = cc.bake(s)
        cpu = cc.last_cpu_seconds
        rms, mx = means_error(means)
        # per-vertex noise: two seeds differ by sqrt(2) x the noise of one (untimed second bake)
        _, _, v1 = cc.bake(s, seed=1)
        a, b = np.concatenate(list(v0.values())), np.concatenate(list(v1.values()))
        noise = float(np.sqrt(((a - b) ** 2).mean() / 2) / np.sqrt((a ** 2).mean()))
        rows.append(dict(samples=s, seconds=sec, cpu_seconds=cpu, n_vertices=cc.n_vertices,
                         err_cycles_rms=rms, err_cycles_max=mx, vertex_noise=noise,
                         means={k: v.tolist() for k, v in means.items()}))
        log(f"  cycles {s:6d} samples {sec:7.2f} s  vs reference means rms {rms * 100:.2f}% max {mx * 100:.2f}%  "
            f"per-vertex noise {noise * 100:.2f}%")
    return rows


def run_elements(long, fine, fine_means):
    scene, groups = cornell()
    light = set(groups["light"].tolist())
    rows = []
    sizes = ELEMENT_SIZES + (ELEMENT_SIZES_LONG if long else ())
    for refine, kwfn in REFINEMENTS.items():
        for mlabel, mkw in ELEMENT_METHODS:
            for ps in sizes:
                # one seed here (the Cornell section measures Monte Carlo's seed-to-seed spread)
                res, sec, _ = quiet_bake(scene, solver="gauss_seidel", **{**mkw, **kwfn(ps)})
                means = surface_means(res.face_radiosity / np.pi, scene, groups)
                c_rms, c_max = means_error(means)
                f_rms, _ = means_error(means, fine_means)
                rows.append(dict(refinement=refine, method=mlabel, patch_size=ps, n_patches=res.stats["n_patches"],
                                 seconds=sec, cpu_seconds=res.stats["cpu_seconds"], err_cycles_rms=c_rms,
                                 err_cycles_max=c_max, err_fine_rms=f_rms, field_error=field_error(res, fine, light),
                                 transport_mib=res.stats["transport_bytes"] / 2**20))
                r = rows[-1]
                log(f"  elements {refine} {mlabel:<16} {ps:6.3f} m {r['n_patches']:6d} patches {sec:7.2f} s  "
                    f"vs Cycles {c_rms * 100:5.2f}%  field {r['field_error'] * 100:5.2f}%")
    return rows


# ------------------------------------------------------------------ charts
def charts(data, suffix=""):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"font.size": 8, "axes.grid": True, "grid.alpha": 0.3, "savefig.dpi": 110})
    paths = []
    markers = dict(analytic="s", raycast="o", montecarlo="^", hemicube="D")

    def series_marker(m):
        return markers.get(m.split()[0], "x")

    if "closed" in data or "cornell" in data:
        panels = [p for p in ("closed:parallel", "closed:perpendicular", "cornell:fine", "cornell:cycles")
                  if p.split(":")[0] in data]
        fig, axes = plt.subplots(1, len(panels), figsize=(3.3 * len(panels), 3.2), squeeze=False)
        for ax, panel in zip(axes[0], panels):
            sec, which = panel.split(":")
            rows = data[sec]
            if sec == "closed":
                rows = [r for r in rows if r["case"] == which]
                ykey = "rel_error"
                title = {"parallel": "parallel unit squares, gap 1, F = 0.199825",
                         "perpendicular": "perpendicular squares, shared edge, F = 0.200044"}[which]
                title += "\n(labels: patch size m, hemicube res, MC rays)"
            else:
                ykey = "field_error" if which == "fine" else "err_cycles_rms"
                title = (f"Cornell box, {rows[0]['n_patches']} patches\n"
                         + ("patch-wise error vs fine raycast solve" if which == "fine"
                            else "surface means vs Cycles reference"))
            for m in dict.fromkeys(r["method"] for r in rows):
                # in sweep order (patch size, resolution, rays), so timing noise shows as a step back
                pts = [(r["seconds"], max(r[ykey], 1e-7), r["label"]) for r in rows if r["method"] == m]
                ax.plot([p[0] for p in pts], [p[1] for p in pts], marker=series_marker(m), ms=4, lw=1, label=m)
                for x, y, lab in pts:
                    ax.annotate(lab.replace(" rays", "").replace("res ", "").replace("/pair", "").replace("ps ", ""),
                                (x, y), fontsize=5.5, xytext=(2, 2), textcoords="offset points")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("bake time (s)")
            ax.set_ylabel("relative error" + (" (exact: plotted at 1e-7)" if sec == "closed" else ""))
            ax.set_title(title, fontsize=8)
            ax.legend(fontsize=6)
        fig.tight_layout()
        paths.append(_save(fig, "ff_error_vs_time.png", suffix))
        plt.close(fig)

    if "solvers" in data:
        hist = data["solver_histories"]
        fig, axes = plt.subplots(2, len(SOLVER_RHOS), figsize=(10, 5.5), squeeze=False)
        for c, rho_v in enumerate(SOLVER_RHOS):
            for name in SOLVERS:
                h = hist.get(f"{name}@{rho_v}")
                if not h:
                    continue
                k = [p[0] for p in h]
                r = [max(p[1], 1e-16) for p in h]
                s = [max(p[2], 1e-5) for p in h]
                axes[0, c].plot(k, r, lw=1, marker="." if len(h) < 30 else None, label=name)
                axes[1, c].plot(s, r, lw=1, marker="." if len(h) < 30 else None, label=name)
            n = data["solvers"][0]["n_patches"]
            axes[0, c].set_title(f"closed box + 2 occluders, top lit, {n} patches, rho = {rho_v}", fontsize=8)
            axes[0, c].set_xlabel("iterations (southwell: shots / patches)")
            axes[1, c].set_xlabel("seconds")
            axes[1, c].set_xscale("log")
            for ax in axes[:, c]:
                ax.set_yscale("log")
                ax.set_ylabel("relative residual")
                ax.axhline(1e-4, color="k", lw=0.5, ls=":")
            axes[0, c].legend(fontsize=6)
        fig.tight_layout()
        paths.append(_save(fig, "solver_convergence.png", suffix))
        plt.close(fig)

    if "cornell" in data or "cycles" in data or "elements" in data:
        fig, axes = plt.subplots(1, 2, figsize=(10, 4.0))
        fine_means = data.get("fine", {}).get("means")
        for ax, ref in zip(axes, ("cycles", "fine")):
            key = f"err_{ref}_rms"
            if "elements" in data:
                for m in dict.fromkeys(r["method"] for r in data["elements"]):
                    pts = [(r["seconds"], r[key], r["n_patches"]) for r in
                           sorted(data["elements"], key=lambda r: r["n_patches"])
                           if r["method"] == m and r["refinement"] == "uniform" and key in r]
                    ax.plot([p[0] for p in pts], [p[1] for p in pts], marker=series_marker(m), ms=4, lw=1,
                            label=f"radiosity {m} + Gauss-Seidel (labels: patches)")
                    for x, y, n in pts:
                        ax.annotate(f"{n}", (x, y), fontsize=5.5, xytext=(2, 2), textcoords="offset points")
            if "cornell" in data:
                pts = [(r["seconds"], r[key], r["label"]) for r in data["cornell"] if r["method"] == "hemicube"]
                ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="D", ms=4, lw=1,
                        label=f"radiosity hemicube, {data['cornell'][0]['n_patches']} patches (labels: res)")
                for x, y, lab in pts:
                    ax.annotate(lab.replace("res ", ""), (x, y), fontsize=5.5, xytext=(2, 2), textcoords="offset points")
            if "cycles" in data:
                if ref == "cycles":
                    errs = [r["err_cycles_rms"] for r in data["cycles"]]
                elif fine_means:
                    errs = [_means_err(r["means"], fine_means) for r in data["cycles"]]
                else:
                    errs = None
                if errs:
                    pts = [(r["seconds"], e, r["samples"]) for r, e in zip(data["cycles"], errs)]
                    ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="*", ms=7, lw=1.2, color="k",
                            label=f"Cycles vertex bake, {data['cycles'][0]['n_vertices']} vertices (labels: samples)")
                    for x, y, smp in pts:
                        ax.annotate(f"{smp}", (x, y), fontsize=6, xytext=(3, -8), textcoords="offset points")
            if ref == "cycles":
                ax.axhline(0.003, color="grey", lw=0.6, ls="--")
                ax.set_title("vs the Cycles reference means (docs/references.md)\n"
                             "dashed: 0.3%, about the precision of those 3-digit means", fontsize=8)
                ax.set_ylabel("surface-mean error (rms over 5 walls)")
            else:
                n = data.get("fine", {}).get("n_patches")
                ax.set_title(f"vs a fine converged radiosity solve (raycast, {n} patches)", fontsize=8)
                ax.set_ylabel("surface-mean error (rms over 5 walls)")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("bake time on this machine, same run (s)")
            ax.legend(fontsize=6)
        fig.suptitle("Cornell box: error of the wall means against bake time, radiosity and Cycles", fontsize=9)
        fig.tight_layout()
        paths.append(_save(fig, "radiosity_vs_cycles.png", suffix))
        plt.close(fig)

    if "elements" in data:
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
        for m in dict.fromkeys(r["method"] for r in data["elements"]):
            for refine in REFINEMENTS:
                pts = sorted((r["n_patches"], r["err_cycles_rms"], r["field_error"], r["seconds"])
                             for r in data["elements"] if r["method"] == m and r["refinement"] == refine)
                if not pts:
                    continue
                lab = f"{m}, {refine}"
                axes[0].plot([p[0] for p in pts], [p[1] for p in pts], marker=series_marker(m), ms=4, lw=1, label=lab)
                axes[1].plot([p[0] for p in pts], [p[2] for p in pts], marker=series_marker(m), ms=4, lw=1, label=lab)
        axes[0].set_ylabel("surface-mean error vs Cycles reference")
        axes[1].set_ylabel(f"patch-wise error vs fine solve ({data['fine']['n_patches']} patches)")
        for ax in axes:
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("patches (uniform subdivision)")
            ax.legend(fontsize=6.5)
        fig.suptitle("Cornell box: error vs number of elements", fontsize=9)
        fig.tight_layout()
        paths.append(_save(fig, "error_vs_elements.png", suffix))
        plt.close(fig)
    return paths


def _means_err(means, ref):
    e = [np.linalg.norm(np.subtract(means[k], ref[k])) / np.linalg.norm(ref[k]) for k in ref]
    return float(np.sqrt(np.mean(np.square(e))))


def _save(fig, name, suffix=""):
    path = os.path.join(FIG_DIR, name.replace(".png", f"{suffix}.png"))
    fig.savefig(path)
    return path


# ------------------------------------------------------------------ main
SECTIONS = ("closed", "cornell", "solvers", "cycles", "elements")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--long", action="store_true", help="add big Cycles sample counts and fine resolutions")
    ap.add_argument("--only", default=",".join(SECTIONS), help="comma-separated sections: " + ",".join(SECTIONS))
    ap.add_argument("--no-cycles", action="store_true", help="skip the Cycles section (no bpy needed)")
    ap.add_argument("--charts-only", action="store_true", help="redraw the charts from docs/bench/sweep.json")
    args = ap.parse_args(argv)
    os.makedirs(BENCH_DIR, exist_ok=True)
    os.makedirs(FIG_DIR, exist_ok=True)
    suffix = "_long" if args.long else ""
    json_path = os.path.join(BENCH_DIR, f"sweep{suffix}.json")
    if args.charts_only:
        with open(json_path) as fh:
            data = json.load(fh)
        for p in charts(data, suffix):
            log(f"wrote {os.path.relpath(p, ROOT)} ({os.path.getsize(p) // 1024} KB)")
        return
    only = [s for s in args.only.split(",") if s]
    if args.no_cycles and "cycles" in only:
        only.remove("cycles")
    t0 = time.perf_counter()
    data = {"meta": dict(date=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
                         long=args.long, sections=only, cpus=os.cpu_count(), machine=platform.machine(),
                         python=platform.python_version(), numpy=np.__version__,
                         load_average_at_start=list(os.getloadavg()), core_commit=_git_head(),
                         cycles_reference_means=CYCLES_REFERENCE)}
    if "cycles" in only:     # first, on an idle-as-possible machine, and before bpy meets our threads
        log("cycles: Cornell box vertex bakes")
        data["cycles"] = run_cycles(args.long)
    if "closed" in only:
        log("closed: form factors against closed forms")
        data["closed"] = run_closed(args.long)
    if {"cornell", "elements"} & set(only):
        log("fine reference solve")
        fine, fine_means, data["fine"] = cornell_reference(args.long)
        if "cornell" in only:
            log("cornell: form-factor methods")
            data["cornell"] = run_cornell(args.long, fine, fine_means)
        if "elements" in only:
            log("elements: error vs number of patches")
            data["elements"] = run_elements(args.long, fine, fine_means)
        del fine
    if "solvers" in only:
        log("solvers: convergence")
        data["solvers"], data["solver_histories"] = run_solvers(args.long)
    data["meta"]["seconds"] = time.perf_counter() - t0
    data["meta"]["load_average_at_end"] = list(os.getloadavg())

    keys = {
        "closed": ["case", "method", "label", "n_patches", "seconds", "cpu_seconds", "rel_error", "signed_error", "seeds"],
        "cornell": ["method", "label", "n_patches", "seconds", "cpu_seconds", "seeds", "ff_seconds", "rays", "err_cycles_rms",
                    "err_cycles_max", "err_fine_rms", "err_fine_max", "field_error", "row_sum_raw_max",
                    "iterations", "warnings"],
        "solvers": ["rho", "solver", "n_patches", "seconds", "iterations", "sweeps", "residual", "converged",
                    "error_vs_lu", "it_1e2", "s_1e2", "it_1e4", "s_1e4", "it_1e6", "s_1e6", "warnings"],
        "cycles": ["samples", "seconds", "cpu_seconds", "n_vertices", "err_cycles_rms", "err_cycles_max", "vertex_noise"],
        "elements": ["refinement", "method", "patch_size", "n_patches", "seconds", "cpu_seconds", "err_cycles_rms",
                     "err_cycles_max", "err_fine_rms", "field_error", "transport_mib"],
    }
    for sec, k in keys.items():
        if sec in data:
            log(f"wrote {os.path.relpath(write_csv(sec + suffix, data[sec], k), ROOT)}")
    # thin the solver histories so the JSON stays small (every point up to 50, then log-spaced)
    if "solver_histories" in data:
        for name, h in data["solver_histories"].items():
            if len(h) > 60:
                keep = sorted(set(np.unique(np.geomspace(1, len(h), 60).astype(int) - 1).tolist()) | {len(h) - 1})
                data["solver_histories"][name] = [h[i] for i in keep]
    if os.path.exists(json_path) and set(only) != set(SECTIONS) and not args.no_cycles:
        with open(json_path) as fh:         # partial run: keep the other sections
            old = json.load(fh)
        old.update({k: v for k, v in data.items() if k != "meta"})
        old.setdefault("meta_partial", []).append(data["meta"])
        data = old
    with open(json_path, "w") as fh:
        json.dump(data, fh, indent=0, default=float)
    log(f"wrote {os.path.relpath(json_path, ROOT)}")
    if args.long:       # keep the committed figures few: draw the long ones only on request
        log("charts of the long run: bench/sweep.py --long --charts-only (writes docs/figures/*_long.png)")
    else:
        for p in charts(data, suffix):
            log(f"wrote {os.path.relpath(p, ROOT)} ({os.path.getsize(p) // 1024} KB)")
    log(f"sweep done in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
