"""Texel error against time: the add-on's lightmap bake beside Cycles texture bakes (issue 8's chart).

    .venv/bin/python bench/plot_lightmap.py [--json bench/results/lightmap.json]

Reads what bench/bench_lightmap.py measured in one run (the add-on's one-click TEXTURE bake and the
Cycles COMBINED bakes at each sample count, per texel against the two-seed Cycles reference,
noise-corrected), keeps it as docs/bench/lightmap.csv and draws docs/figures/lightmap_error_vs_time.png
(log-log, with the 1/sqrt(samples) line through Cycles' last point). Needs matplotlib.
"""
import argparse
import csv
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", default=os.path.join(HERE, "results", "lightmap.json"))
    ap.add_argument("--csv", default=os.path.join(ROOT, "docs", "bench", "lightmap.csv"))
    ap.add_argument("--png", default=os.path.join(ROOT, "docs", "figures", "lightmap_error_vs_time.png"))
    args = ap.parse_args()
    with open(args.json) as fh:
        d = json.load(fh)
    rows = [{"who": "add-on", "samples": "", "seconds": d["addon_seconds"],
             "corrected": d["table"]["all"]["corrected"], "error": d["table"]["all"]["error"]}]
    rows += [{"who": "cycles", "samples": c["samples"], "seconds": c["seconds"], "corrected": c["corrected"],
              "error": c["error"]} for c in d["curve"]]
    with open(args.csv, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    import matplotlib
    import matplotlib.ticker
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cyc = [r for r in rows if r["who"] == "cycles"]
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.loglog([r["seconds"] for r in cyc], [100 * r["corrected"] for r in cyc], "o-", color="tab:orange",
              label="Cycles texture bake (adaptive off)")
    for r in cyc:
        ax.annotate(f"{r['samples']}", (r["seconds"], 100 * r["corrected"]), textcoords="offset points",
                    xytext=(4, 4), fontsize=8)
    last = cyc[-1]
    t = [last["seconds"], last["seconds"] * (100 * last["corrected"] / (100 * rows[0]["corrected"])) ** 2]
    ax.loglog(t, [100 * last["corrected"], 100 * rows[0]["corrected"]], ":", color="tab:orange",
              label="Cycles extrapolated (1/sqrt(samples))")
    ax.loglog([rows[0]["seconds"]], [100 * rows[0]["corrected"]], "s", color="tab:blue", markersize=9,
              label="add-on, default settings, output TEXTURE")
    ax.set_xlabel("wall-clock seconds (2-core machine)")
    ax.set_ylabel("per-texel rms error, noise-corrected (%)")
    a = d["args"]
    ax.set_title(f"Cornell box lightmaps {a['size']}x{a['size']} per object vs Cycles {a['ref_samples']} x 2 seeds",
                 fontsize=9)
    fmt = matplotlib.ticker.FormatStrFormatter("%g")
    ax.xaxis.set_major_formatter(fmt)
    ax.yaxis.set_major_formatter(fmt)
    ax.yaxis.set_minor_formatter(fmt)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.png, dpi=110)
    print(f"wrote {args.csv} and {args.png}")


if __name__ == "__main__":
    main()
