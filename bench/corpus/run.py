"""`make corpus`: every corpus scene baked with the add-on's defaults, per corner against its cached
Cycles reference; writes bench/results/corpus.md and corpus.json.

    .venv/bin/python bench/corpus/run.py [--scenes A B ...] [--out bench/results] [--max-memory-gb 16]

For each scene of bench/corpus/scenes.py: build it, look up refs/<scene>.npz (bench/corpus/refs.py:
fresh, stale or missing; a scene without a fresh reference is baked and timed but listed as such,
never a failure), bake the compared objects with bench/bench_scenes.py addon_bake (bpy.ops.radiosity.bake
with scene.radiosity untouched), and compare the side the normals point to ("Radiosity_front" when the
bake is two-sided, else "Radiosity": the side a Cycles vertex bake evaluates) per corner with the
reference (bench/corpus/measure.py: relative error, the reference clipped below at 5% of its object's
mean, noise-corrected rms, p95, p99, share of corners over 10%, signed mean error); the side the
add-on shows ("Radiosity") is measured too, and Cycles' time at equal error is estimated from the
reference's own noise and time. Then the worst corners of the whole corpus with position, normal,
values and ratio. The commit and `git status --short` at the time of the run head the report.
"""
import argparse
import datetime
import json
import os
import subprocess
import sys
import time

if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import _path
    _path.setup()

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import bench_scenes  # noqa: E402  (bench/bench_scenes.py)
import metrics  # noqa: E402
import scenes as bench_scenes_mod  # noqa: E402  (bench/scenes.py)
from corpus import measure  # noqa: E402
from corpus import refs as corpus_refs  # noqa: E402
from corpus import scenes as corpus_scenes  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
RESULTS = os.path.join(ROOT, "bench", "results")
#: issue 18's targets per object
TARGET_RMS, TARGET_MEAN, TARGET_P99 = 0.02, 0.01, 0.10


def git_state():
    def run(*cmd):
        try:
            return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=30).stdout.strip()
        except (OSError, subprocess.SubprocessError) as exc:
            return f"({exc})"
    return {"commit": run("git", "log", "--oneline", "-1"), "status": run("git", "status", "--short")}


def _face_vertex_keys(obj):
    """(polygon index, vertex index) of each corner of obj's mesh."""
    me = obj.data
    lv = np.empty(len(me.loops), dtype=np.int64)
    me.loops.foreach_get("vertex_index", lv)
    total = np.empty(len(me.polygons), dtype=np.int64)
    me.polygons.foreach_get("loop_total", total)
    return list(zip(np.repeat(np.arange(len(total)), total).tolist(), lv.tolist()))


def inside_references(name):
    """For a scene whose desc has "inside_reference" (a room with outward normals): {object: (seeds, weights)}
    of the other scene's reference (the same room with inward normals), reordered to this scene's corners
    by (face, vertex); None when the other reference is not fresh."""
    fn, fixed = corpus_scenes.SCENES[name]
    probe = corpus_scenes.build(name)
    spec = probe.get("inside_reference")
    if not spec:
        return None, None
    mine = {n: _face_vertex_keys(bpy.data.objects[n]) for n in spec["objects"]}
    other = corpus_scenes.build(spec["scene"])
    state, _, reason = corpus_refs.status(other)
    if state != "fresh":
        return spec, f"{spec['scene']}: reference {state} {reason}"
    seeds, weights, _ = corpus_refs.load(other)
    out = {}
    for n in spec["objects"]:
        index = {k: i for i, k in enumerate(_face_vertex_keys(bpy.data.objects[n]))}
        order = np.array([index[k] for k in mine[n]])
        out[n] = (seeds[n][:, order], weights[n][order])
    return spec, out


def run_scene(name, log=print, worst_per_object=10):
    inside_spec, inside = inside_references(name)
    desc = corpus_scenes.build(name)
    hashes = corpus_scenes.scene_hashes(desc)
    state, meta, reason = corpus_refs.status(desc, hashes=hashes)
    out = {"scene": name, "classes": desc["classes"], "objects": desc["objects"], "corners": desc["corners"],
           "notes": desc["notes"], "reference": state, "reference_reason": reason, "hashes": hashes}
    if meta:
        out["reference_meta"] = {k: meta.get(k) for k in ("samples", "seeds", "seconds", "blender", "date", "loadavg")}
    import radiosity_addon
    try:
        values, seconds, settings, summary, error = bench_scenes.addon_bake(desc)
    finally:
        try:
            radiosity_addon.unregister()
        except Exception as exc:                     # noqa: BLE001  (report, keep going)
            log(f"  unregister failed: {exc}")
    out.update(addon_seconds=seconds, addon_summary=summary, addon_error=error,
               addon_settings={k: (v if isinstance(v, (int, float, str, bool)) else str(v)) for k, v in settings.items()})
    attr = settings.get("attribute_name", "Radiosity")
    front = attr + "_front" if attr + "_front" in values else attr
    out["attribute"] = front
    if not values:
        out["failure"] = f"no attribute written ({error})"
        return out
    if state != "fresh":
        return out
    seeds, weights, _ = corpus_refs.load(desc)
    terms, rows, worst = {}, {}, []
    for n in desc["objects"]:
        obj = bpy.data.objects[n]
        t = measure.object_terms(values[front][n], seeds[n], weights[n])
        terms[n] = t
        rows[n] = measure.summarize(t)
        if front != attr:
            rows[n]["shown_rms"] = measure.summarize(measure.object_terms(values[attr][n], seeds[n], weights[n]))["rms"]
        pos, nrm = bench_scenes_mod.corner_positions(obj), bench_scenes_mod.corner_normals(obj)
        seen = {}
        for i in measure.worst(t, values[front][n], 8 * worst_per_object):
            # corners of one vertex with one normal (a smooth vertex's faces) are one place: listed once
            key = (tuple(pos[i].round(4)), tuple(nrm[i].round(3)))
            if key in seen:
                seen[key]["same_place"].append(int(i))
                continue
            if len(seen) >= worst_per_object:
                continue
            v, r = values[front][n][i], t["ref"][i]
            seen[key] = {"scene": name, "object": n, "corner": int(i), "same_place": [], "error": float(t["e"][i]),
                          "noise": float(t["n"][i]), "position": pos[i].round(3).tolist(),
                          "normal": nrm[i].round(2).tolist(), "addon": v.round(5).tolist(), "cycles": r.round(5).tolist(),
                          "ratio": float(v.sum() / r.sum()) if r.sum() > 0 else float("inf")}
        worst.extend(seen.values())
    pooled = measure.summarize(list(terms.values()))
    pooled["mean_error"] = float(metrics.rms([rows[n]["mean_error"] for n in rows]))     # rms over objects
    t_eq, s_eq = measure.cycles_equal_error(pooled, meta)
    pooled["cycles_equal_seconds"], pooled["cycles_equal_samples"] = t_eq, s_eq
    out.update(rows=rows, all=pooled, worst=worst)
    if inside_spec:
        if isinstance(inside, str):
            out["inside_reference"] = inside
        else:
            for n, (s_in, w_in) in inside.items():
                r = measure.summarize(measure.object_terms(values[attr][n], s_in, w_in))
                r["shown_rms"] = r["rms"]
                rows[f"{n} (inside: '{attr}' vs {inside_spec['scene']})"] = r
    out["metrics_compare"] = {k: {kk: v[kk] for kk in ("corrected", "corrected_lit", "mean_error_area")}
                              for k, v in metrics.compare(values[front], seeds, weights).items()}
    return out


def _pct(x, d=1):
    return "—" if x is None or x != x else f"{100 * x:.{d}f}%"


def _signed(x):
    return "—" if x is None or x != x else f"{100 * x:+.1f}%"


def _vec(v, d=4):
    return "(" + ", ".join(f"{x:.{d}g}" for x in v) + ")"


def write_markdown(report, path):
    res = report["scenes"]
    L = ["# Corpus: the add-on's defaults against Cycles, per corner", "",
         f"Run {report['date']} by `make corpus` (bench/corpus/run.py), Blender {report['blender']}, "
         f"{report['cpus']} CPUs, load average {report['loadavg_start']} at the start, {report['loadavg_end']} at the end; "
         f"{len(res)} scenes in {report['seconds']:.0f} s.", "",
         f"Code: `{report['git']['commit']}`; `git status --short`:", "", "```",
         report["git"]["status"] or "(clean)", "```", "",
         "How to read (docs/bench/corpus.md): per corner e = |add-on - Cycles| / max(|Cycles|, 5% of the object's "
         "mean); **rms** noise-corrected for the reference's own noise (`~` where the error is not resolved against "
         "it), p95 / p99 / >10% of e raw; **mean** the object's area-weighted mean against Cycles', signed; **shown** "
         "the rms of what the add-on shows ('Radiosity': the side it chose, for two-sided bakes); **ref** the "
         "reference's noise (rms of the mean of its 2 seeds); **Cycles =** Cycles' time (and samples) for the same "
         "rms, estimated from the reference's own per-seed noise and time (adaptive off, 1/sqrt(samples)). "
         f"Targets (issue 18): rms <= {TARGET_RMS:.0%}, |mean| <= {TARGET_MEAN:.0%}, p99 <= {TARGET_P99:.0%}; "
         "**bold** where missed.", ""]
    # per class summary
    classes = {}
    for s in res:
        for c in s["classes"]:
            classes.setdefault(c, []).append(s)
    L += ["## Per class", "", "| class | scenes | objects over target | worst object (rms, mean, p99) | median scene rms |",
          "|---|---|---|---|---|"]
    for c, ss in sorted(classes.items()):
        objs = [(s["scene"], n, r) for s in ss if "rows" in s for n, r in s["rows"].items() if not r.get("dark_reference")]
        bad = [o for o in objs if _missed(o[2])]
        w = max(objs, key=lambda o: o[2]["rms"], default=None)
        med = np.median([s["all"]["rms"] for s in ss if "all" in s]) if any("all" in s for s in ss) else None
        L.append(f"| {c} | {len(ss)} | {len(bad)} of {len(objs)} | "
                 + (f"{w[0]} / {w[1]}: {_pct(w[2]['rms'])}, {_signed(w[2]['mean_error'])}, {_pct(w[2]['p99'])}" if w else "—")
                 + f" | {_pct(med)} |")
    L += ["", "## Per scene and object", "",
          "| scene / object | corners | rms | p95 | p99 | >10% | mean | shown | ref | add-on s | Cycles = |",
          "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    missing = []
    for s in res:
        if "all" not in s:
            why = s.get("failure") or f"reference {s['reference']}: {s['reference_reason']}"
            missing.append((s["scene"], why))
            L.append(f"| **{s['scene']}** | {sum(s['corners'].values())} | — | — | — | — | — | — | — | "
                     f"{s['addon_seconds']:.1f} | {why} |")
            continue
        a = s["all"]
        ceq = ("—" if a["cycles_equal_seconds"] is None else "< 16 samples" if a["cycles_equal_samples"] < 16 else
               f"{a['cycles_equal_seconds']:.1f} s ({a['cycles_equal_samples']:.0f})")
        L.append(f"| **{s['scene']}** | {a['corners']} | {_b(_pct(a['rms']) + ('' if a['resolved'] else '~'), a['rms'] > TARGET_RMS)} "
                 f"| {_pct(a['p95'])} | {_b(_pct(a['p99']), a['p99'] > TARGET_P99)} | {_pct(a['over_10'])} | | | "
                 f"{_pct(a['noise'], 2)} | {s['addon_seconds']:.1f} | {ceq} |")
        for n, r in s["rows"].items():
            if r.get("dark_reference"):
                L.append(f"| &nbsp; {n} | {r['corners']} | Cycles reads 0 on this side | | | | | {_pct(r.get('shown_rms'))} | | | |")
                continue
            L.append(f"| &nbsp; {n} | {r['corners']} | {_b(_pct(r['rms']) + ('' if r['resolved'] else '~'), r['rms'] > TARGET_RMS)} "
                     f"| {_pct(r['p95'])} | {_b(_pct(r['p99']), r['p99'] > TARGET_P99)} | {_pct(r['over_10'])} "
                     f"| {_b(_signed(r['mean_error']), abs(r['mean_error']) > TARGET_MEAN)} | {_pct(r.get('shown_rms'))} "
                     f"| {_pct(r['noise'], 2)} | | |")
    if missing:
        L += ["", "## Scenes without a fresh reference", ""] + [f"- {n}: {why}" for n, why in missing]
        L += ["", "Bake them with `.venv/bin/python bench/corpus/refs.py --scenes " + " ".join(n for n, _ in missing) + "`."]
    L += ["", "## Worst corners of the corpus", "",
          "At most 3 per object, worst first (10 per object in corpus.json); corners of one vertex with the same "
          "normal count once ('+k': k more corners there). e: the corner's error; noise: the reference's at that "
          "corner; ratio: sum of the add-on's RGB over Cycles'.", "",
          "| e | scene | object | corner (+ same place) | position | normal | add-on | Cycles | ratio | noise |",
          "|---:|---|---|---:|---|---|---|---|---:|---:|"]
    allw = sorted((w for s in res for w in s.get("worst", [])), key=lambda w: -w["error"])
    seen, shown = {}, 0
    for w in allw:
        key = (w["scene"], w["object"])
        if seen.get(key, 0) >= 3:
            continue
        seen[key] = seen.get(key, 0) + 1
        more = f" (+{len(w['same_place'])})" if w.get("same_place") else ""
        L.append(f"| {_pct(w['error'], 0)} | {w['scene']} | {w['object']} | {w['corner']}{more} | {_vec(w['position'], 3)} | "
                 f"{_vec(w['normal'], 2)} | {_vec(w['addon'])} | {_vec(w['cycles'])} | {w['ratio']:.2f} | {_pct(w['noise'])} |")
        shown += 1
        if shown >= 40:
            break
    with open(path, "w") as f:
        f.write("\n".join(L) + "\n")


def _b(text, bad):
    return f"**{text}**" if bad else text


def _missed(r):
    return r["rms"] > TARGET_RMS or abs(r["mean_error"]) > TARGET_MEAN or r["p99"] > TARGET_P99


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", default=None)
    ap.add_argument("--out", default=RESULTS)
    ap.add_argument("--max-memory-gb", type=float, default=16.0)
    args = ap.parse_args(argv)
    names = args.scenes or corpus_scenes.names()
    if args.max_memory_gb > 0:
        import resource
        lim = int(args.max_memory_gb * 2 ** 30)
        resource.setrlimit(resource.RLIMIT_AS, (lim, lim))
    os.makedirs(args.out, exist_ok=True)
    report = {"date": datetime.datetime.now().isoformat(timespec="seconds"), "blender": bpy.app.version_string,
              "cpus": os.cpu_count(), "loadavg_start": [round(x, 2) for x in os.getloadavg()], "git": git_state(),
              "scenes": []}
    t0 = time.perf_counter()
    for name in names:
        t = time.perf_counter()
        try:
            s = run_scene(name)
        except Exception as exc:                     # noqa: BLE001  (one scene's failure is a finding)
            import traceback
            traceback.print_exc()
            s = {"scene": name, "classes": [], "corners": {},
                 "reference": "?", "reference_reason": "", "addon_seconds": float("nan"),
                 "failure": f"{type(exc).__name__}: {exc}"}
        report["scenes"].append(s)
        a = s.get("all")
        print(f"{name:<46} " + (f"rms {_pct(a['rms'])} p99 {_pct(a['p99'])} " +
                                " ".join(f"{n}:{_pct(r['rms'])}/{_signed(r['mean_error'])}" for n, r in s['rows'].items())
                                if a else f"({s.get('failure') or 'reference ' + s['reference']})")
              + f"  add-on {s.get('addon_seconds', float('nan')):.1f} s  [{time.perf_counter() - t:.0f} s]", flush=True)
    report["seconds"] = time.perf_counter() - t0
    report["loadavg_end"] = [round(x, 2) for x in os.getloadavg()]
    report["git_end"] = git_state()
    jpath, mpath = os.path.join(args.out, "corpus.json"), os.path.join(args.out, "corpus.md")
    with open(jpath, "w") as f:
        json.dump(report, f, indent=1, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o))
    write_markdown(report, mpath)
    print(f"wrote {mpath} and {jpath}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
