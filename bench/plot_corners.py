"""Per-corner error against time: the add-on's bakes beside Cycles (issue 7's chart).

    .venv/bin/python bench/plot_corners.py                      # draw docs/figures/corner_error_vs_time.png
    .venv/bin/python bench/plot_corners.py --measure SCENE --label NAME [--set KEY=VALUE ...]

Drawing needs only matplotlib and the CSVs in docs/bench/: cycles_curve_<scene>.csv (bench/cycles_curve.py,
Cycles with adaptive sampling on and off, 16-4096 samples), corners_<scene>.csv (the add-on's points,
written by --measure) and, where present, cycles_samerun_<scene>.csv (the Cycles curve that
bench/bench_scenes.py measured in the same run as an add-on bake: both under the same load). One panel per scene, log-log, noise-corrected per-corner rms error ('corrected')
against wall-clock seconds; the furnace panel is drawn when its CSVs exist.

--measure runs bench/bench_scenes.py's run_scene (the add-on bake through bpy.ops.radiosity.bake,
compared per corner with bench/refs/<scene>.npz; no Cycles curve) with scene.radiosity set as given:
`--set quality=PREVIEW`, `--set gather_error=0.02` (applied in order after registration, so a quality
preset first, then single settings). It appends one row to docs/bench/corners_<scene>.csv, with
Cycles' time at the same corrected error read from the stored curve (cycles_curve.time_at_error) and
the git commit that was measured and the load average around the bake (the machine's cores are
shared: times depend on what else runs). Run scenes one at a time: every bake uses all cores.
"""
import argparse
import csv
import datetime
import json
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DOCS_BENCH = os.path.join(ROOT, "docs", "bench")
FIGURE = os.path.join(ROOT, "docs", "figures", "corner_error_vs_time.png")
SCENES = ("cornell", "outdoor", "interior", "furnace")
TITLES = {"cornell": "Tessellated Cornell box", "outdoor": "Outdoor (sun, lamp, sky)",
          "interior": "Interior through a window", "furnace": "Furnace (exact 0.2)"}
FIELDS = ["scene", "label", "settings", "seconds", "error", "corrected", "error_lit", "corrected_lit",
          "ref_noise", "ref_samples", "attribute", "patches", "cycles_best_s", "cycles_best_mode",
          "cycles_best_flag", "cycles_on_s", "cycles_on_flag", "cycles_off_s", "cycles_off_flag",
          "summary", "load", "commit", "date"]


def corners_csv(scene):
    return os.path.join(DOCS_BENCH, f"corners_{scene}.csv")


def read_rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def _commit():
    try:
        out = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
        dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "radiosity_addon"],
                               capture_output=True, text=True).stdout.strip()
        return out.stdout.strip() + ("+dirty" if dirty else "")
    except OSError:
        return "unknown"


def measure(scene, label, settings):
    """Bake `scene` once with the add-on (scene.radiosity set from `settings`, a list of (key, value)),
    compare per corner, append a row to docs/bench/corners_<scene>.csv. Returns the row."""
    sys.path.insert(0, HERE)
    sys.path.insert(0, ROOT)
    import bench_scenes
    import cycles_curve
    import radiosity_addon
    import bpy

    register = radiosity_addon.register

    def register_and_set():
        register()
        rs = bpy.context.scene.radiosity
        for k, v in settings:
            setattr(rs, k, v)

    radiosity_addon.register = register_and_set
    load0 = os.getloadavg()[0]
    try:
        out = bench_scenes.run_scene(scene, [], curve=False, log=lambda s: print(s, flush=True))
    finally:
        radiosity_addon.register = register
    # the attribute a Cycles vertex bake evaluates: <name>_front on two-sided bakes (bench_scenes' rule)
    attrs = list(out["compare"])
    attr = next((a for a in attrs if a.endswith("_front")), attrs[0] if attrs else None)
    row = {"scene": scene, "label": label, "settings": json.dumps(dict(settings)), "seconds": out["addon_seconds"],
           "summary": out["addon_summary"], "commit": _commit(),
           "date": datetime.datetime.now().isoformat(timespec="seconds"),
           "ref_samples": out["reference"].get("samples") or "exact",
           # 1-minute load average before and after: the cores are shared, times depend on it
           "load": f"{load0:.1f}/{os.getloadavg()[0]:.1f}"}
    m = re.search(r"(\d+) patches", out["addon_summary"] or "")
    row["patches"] = int(m.group(1)) if m else ""
    if attr is not None:
        r = out["compare"][attr]["all"]
        row.update(attribute=attr, error=r["error"], corrected=r["corrected"], error_lit=r["error_lit"],
                   corrected_lit=r["corrected_lit"], ref_noise=r["noise"])
        curve_path = os.path.join(DOCS_BENCH, f"cycles_curve_{scene}.csv")
        if os.path.exists(curve_path):
            t = cycles_curve.time_at_error(cycles_curve.read_csv(curve_path), r["corrected"])
            row.update(cycles_best_s=t["best"][0], cycles_best_flag=t["best"][2],
                       cycles_best_mode=("adaptive on" if t["best"][3] == "on" else "adaptive off")
                       if t["best"][3] else "", cycles_on_s=t["on"][0], cycles_on_flag=t["on"][2],
                       cycles_off_s=t["off"][0], cycles_off_flag=t["off"][2])
            print(f"Cycles (stored curve) needs {cycles_curve.describe_time(t['best'])} [{row['cycles_best_mode']}] "
                  f"for {100 * r['corrected']:.2f}%; on: {cycles_curve.describe_time(t['on'])}, "
                  f"off: {cycles_curve.describe_time(t['off'])}", flush=True)
    path = corners_csv(scene)
    new = not os.path.exists(path)
    with open(path, "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        if new:
            w.writeheader()
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else ("" if v is None else v))
                    for k, v in row.items() if k in FIELDS})
    print(f"appended to {path}: {label} {row['seconds']:.1f} s, corrected {row.get('corrected')}")
    return row


#: marker of the add-on's points by label (others: "P")
MARKERS = {"FINAL (default)": "D", "PREVIEW": "v", "gather 0.02": "^", "FINAL (same run as Cycles)": "d"}


def plot(path=FIGURE):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    panels = [s for s in SCENES if os.path.exists(corners_csv(s)) or (s != "furnace" and os.path.exists(
        os.path.join(DOCS_BENCH, f"cycles_curve_{s}.csv")))]
    fig, axes = plt.subplots(1, len(panels), figsize=(4.4 * len(panels), 4.2), squeeze=False)
    pct = FuncFormatter(lambda v, _: f"{v:g}%")
    for ax, scene in zip(axes[0], panels):
        curve_path = os.path.join(DOCS_BENCH, f"cycles_curve_{scene}.csv")
        if os.path.exists(curve_path):
            rows = read_rows(curve_path)
            for adaptive, style, colour, name in (("True", "o-", "0.35", "Cycles, adaptive on (default)"),
                                                  ("False", "s--", "0.65", "Cycles, adaptive off")):
                pts = sorted((float(r["seconds"]), float(r["corrected"]), int(r["samples"]))
                             for r in rows if r["adaptive"] == adaptive and float(r["corrected"]) > 0)
                if pts:
                    ax.plot([p[0] for p in pts], [100 * p[1] for p in pts], style, color=colour, label=name, ms=4)
                    if adaptive == "False":       # sample counts once, along the curve without adaptivity
                        for t, e, n in pts:
                            ax.annotate(f"{n}", (t, 100 * e), textcoords="offset points", xytext=(4, 2),
                                        fontsize=7, color="0.45")
        same = os.path.join(DOCS_BENCH, f"cycles_samerun_{scene}.csv")
        if os.path.exists(same):        # Cycles measured in the same run as an add-on bake (bench_scenes.py)
            pts = sorted((float(r["seconds"]), float(r["corrected"])) for r in read_rows(same)
                         if r["adaptive"] == "False" and float(r["corrected"]) > 0)
            ax.plot([p[0] for p in pts], [100 * p[1] for p in pts], "x:", color="tab:blue", ms=5,
                    label="Cycles, adaptive off, same run")
        if os.path.exists(corners_csv(scene)):
            for r in read_rows(corners_csv(scene)):
                if r["corrected"]:
                    ax.plot(float(r["seconds"]), 100 * float(r["corrected"]), MARKERS.get(r["label"], "P"),
                            color="tab:red", ms=8, ls="none", label=f"add-on, {r['label']}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(pct)
        ax.yaxis.set_minor_formatter(FuncFormatter(lambda v, _: ""))
        ax.set_xlabel("wall-clock seconds (2 shared cores)")
        ax.set_title(TITLES.get(scene, scene), fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[0][0].set_ylabel("per-corner rms error (noise-corrected)")
    fig.tight_layout()
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--measure", choices=SCENES, help="bake this scene with the add-on and append its point")
    ap.add_argument("--label", default="FINAL (default)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="scene.radiosity setting, in order (JSON values; bare words as strings)")
    ap.add_argument("--out", default=FIGURE)
    args = ap.parse_args(argv)
    if args.measure:
        settings = []
        for kv in args.set:
            k, v = kv.split("=", 1)
            try:
                settings.append((k, json.loads(v)))
            except ValueError:
                settings.append((k, v))
        measure(args.measure, args.label, settings)
    else:
        plot(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
