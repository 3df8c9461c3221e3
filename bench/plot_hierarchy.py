"""Charts of issue 9: error against patches and time (bench/bench_hierarchy.py) and time and memory
against scene size (bench/bench_large.py).

    .venv/bin/python bench/plot_hierarchy.py [--hierarchy bench/results/hierarchy.json]
                                             [--large bench/results/large.json]

Keeps the measured rows as docs/bench/hierarchy.csv and docs/bench/large.csv and draws
docs/figures/hierarchy_error.png (per scene: error against patches, error against seconds; one line
per configuration) and docs/figures/large_scaling.png (seconds and peak GB against mesh faces).
Either input may be missing. Needs matplotlib.
"""
import argparse
import csv
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
COLORS = {"uniform": "tab:gray", "adaptive": "tab:blue", "hierarchical": "tab:green"}


def _csv(path, rows):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def plot_hierarchy(rows, png, plt):
    import matplotlib.ticker
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(len(scenes), 2, figsize=(10, 3.6 * len(scenes)), squeeze=False)
    for k, scene in enumerate(scenes):
        for cfg, color in COLORS.items():
            pts = sorted((r for r in rows if r["scene"] == scene and r["config"] == cfg), key=lambda r: r["patches"])
            if not pts:
                continue
            err = [100 * r["error"] for r in pts]
            axes[k, 0].loglog([r["patches"] for r in pts], err, "o-", color=color, label=cfg)
            axes[k, 1].loglog([r["seconds"] for r in pts], err, "o-", color=color, label=cfg)
        axes[k, 0].set_xlabel("patches (elements of the solve)")
        axes[k, 1].set_xlabel("bake + gather at the points, seconds")
        for ax in axes[k]:
            fmt = matplotlib.ticker.FormatStrFormatter("%g")
            ax.xaxis.set_major_formatter(fmt)
            ax.yaxis.set_major_formatter(fmt)
            ax.yaxis.set_minor_formatter(fmt)
            ax.set_ylabel(f"{scene}: rms error at points (%)")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=100)


def plot_large(rows, png, plt):
    rows = sorted(rows, key=lambda r: r["faces"])
    fig, ax = plt.subplots(figsize=(6, 4))
    f = [r["faces"] for r in rows]
    ax.plot(f, [r["seconds"] for r in rows], "o-", color="tab:green", label="seconds (operator)")
    ax.set_xlabel("mesh faces (furnished room, furnace form)")
    ax.set_ylabel("seconds")
    ax2 = ax.twinx()
    ax2.plot(f, [r["maxrss_gb"] for r in rows], "s--", color="tab:purple", label="peak GB")
    ax2.set_ylabel("peak resident memory, GB")
    ax.set_xlim(0, max(f) * 1.05)
    ax.set_ylim(0, max(r["seconds"] for r in rows) * 1.15)
    ax2.set_ylim(0, max(r["maxrss_gb"] for r in rows) * 1.15)
    ax.grid(True, alpha=0.3)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(png, dpi=100)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hierarchy", default=os.path.join(HERE, "results", "hierarchy.json"))
    ap.add_argument("--large", default=os.path.join(HERE, "results", "large.json"))
    args = ap.parse_args()
    import matplotlib
    import matplotlib.ticker  # noqa: F401
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if os.path.exists(args.hierarchy):
        with open(args.hierarchy) as fh:
            rows = json.load(fh)["rows"]
        _csv(os.path.join(ROOT, "docs", "bench", "hierarchy.csv"), rows)
        plot_hierarchy(rows, os.path.join(ROOT, "docs", "figures", "hierarchy_error.png"), plt)
        print("wrote docs/bench/hierarchy.csv, docs/figures/hierarchy_error.png")
    if os.path.exists(args.large):
        with open(args.large) as fh:
            data = json.load(fh)
        rows = [{k: r[k] for k in ("size", "faces", "corners", "seconds", "maxrss_gb", "within_1pct", "max_rel")}
                for r in (data if isinstance(data, list) else [data])]
        _csv(os.path.join(ROOT, "docs", "bench", "large.csv"), rows)
        plot_large(rows, os.path.join(ROOT, "docs", "figures", "large_scaling.png"), plt)
        print("wrote docs/bench/large.csv, docs/figures/large_scaling.png")


if __name__ == "__main__":
    main()
