"""Error against elements and time: uniform, adaptive and hierarchical transport, in the core.

    .venv/bin/python bench/bench_hierarchy.py [--scenes cornell spot] [--sizes S ...] [--ref-size S]
                                              [--json bench/results/hierarchy.json]

Scenes (radiosity_addon/core, no Blender):
- cornell: the Cornell box of core/scenes.py (its area light under the ceiling, two blocks);
- spot: a closed 4 x 3 x 2.5 m room lit only by a small bright emitting square (0.1 m, close to the
  ceiling) with a table and a box under it: small light, hard shadows, contacts.
Configurations, each at every patch size (defaults per scene in SCENES; --sizes / --ref-size
override them for every scene):
- uniform: form_factors="raycast" (one patch per element of a uniform subdivision, dense);
- adaptive: form_factors="auto", transport="dense" (element sides clustered where the light is alike);
- hierarchical: form_factors="auto", transport="hierarchical" (links to clusters, refined).
Every configuration then computes radiosity_at (the final gather, default settings) at the same
surface points: 16 x 16 stratified points per face (emitting faces left out). Error: rms over the
points of |B - B_ref| summed over RGB, relative to the rms of B_ref, where B_ref comes from the
adaptive configuration at --ref-size with 4096 rays per patch and gather_error 0.01 (a fine
reference of this engine, not Cycles). Time: bake plus the gather at the points, wall clock.
"""
import argparse
import json
import os
import resource
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import numpy as np  # noqa: E402

from radiosity_addon.core import Scene, bake  # noqa: E402
from tests.support.scenes import cornell_box  # noqa: E402

#: default patch sizes (metres) and the reference's, per scene
SCENES = {"cornell": ((0.06, 0.04, 0.03, 0.02), 0.014),
          "spot": ((0.4, 0.25, 0.15, 0.1), 0.07)}
CONFIGS = {
    "uniform": dict(form_factors="raycast"),
    "adaptive": dict(form_factors="auto", transport="dense"),
    "hierarchical": dict(form_factors="auto", transport="hierarchical"),
}


def _box(lo, hi, outward=True, skip=()):
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    faces = {"bottom": [(x0, y0, z0), (x0, y1, z0), (x1, y1, z0), (x1, y0, z0)],
             "top": [(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)],
             "front": [(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)],
             "back": [(x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0)],
             "left": [(x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0)],
             "right": [(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)]}
    return [p if outward else p[::-1] for k, p in faces.items() if k not in skip]


def spot_room():
    polys, rho, em = [], [], []

    def add(ps, r, e=0.0):
        for p in ps:
            polys.append(p)
            rho.append(np.broadcast_to(r, 3))
            em.append(np.broadcast_to(e, 3))
    add(_box((0, 0, 0), (4, 3, 2.5), outward=False), (0.7, 0.7, 0.6))
    add(_box((1.2, 0.8, 0.7), (2.4, 1.8, 0.75)), (0.6, 0.4, 0.3))                     # table top
    for x, y in ((1.25, 0.85), (2.3, 0.85), (1.25, 1.7), (2.3, 1.7)):                 # legs
        add(_box((x, y, 0.0), (x + 0.05, y + 0.05, 0.7), skip=("bottom", "top")), (0.6, 0.4, 0.3))
    add(_box((2.8, 1.6, 0.0), (3.4, 2.3, 0.6), skip=("bottom",)), (0.2, 0.5, 0.8))     # box on the floor
    add([[(1.75, 1.25, 2.45), (1.75, 1.35, 2.45), (1.85, 1.35, 2.45), (1.85, 1.25, 2.45)]], 0.0, 2000.0)
    V = np.array([v for p in polys for v in p], dtype=float)
    F, k = [], 0
    for p in polys:
        F.append(list(range(k, k + len(p))))
        k += len(p)
    return Scene(V, F, np.array(rho), np.array(em))


def surface_points(scene, per_side=16, seed=0):
    """Stratified points on every face (quads: bilinear, triangles folded), face normals."""
    rng = np.random.default_rng(seed)
    u = (np.arange(per_side)[:, None] + rng.random((per_side, per_side))) / per_side
    w = (np.arange(per_side)[None, :] + rng.random((per_side, per_side))) / per_side
    u, w = u.ravel(), w.ravel()
    xs, fs = [], []
    for f, face in enumerate(scene.faces):
        v = scene.vertices[face]
        if len(v) != 4:
            continue
        x = ((1 - u) * (1 - w))[:, None] * v[0] + (u * (1 - w))[:, None] * v[1] + (u * w)[:, None] * v[2] \
            + ((1 - u) * w)[:, None] * v[3]
        xs.append(x)
        fs.append(np.full(len(x), f))
    f = np.concatenate(fs)
    return np.concatenate(xs), scene.face_normal[f], f


def evaluate(scene, x, n, f, **kw):
    t = time.perf_counter()
    r = bake(scene, **kw)
    B, valid = r.radiosity_at(x, n, f, return_valid=True)
    return r, B, valid, time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenes", nargs="+", default=["cornell", "spot"])
    ap.add_argument("--sizes", type=float, nargs="+", default=None)
    ap.add_argument("--ref-size", type=float, default=None)
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS))
    ap.add_argument("--json", default=os.path.join(HERE, "results", "hierarchy.json"))
    args = ap.parse_args()
    rows = []
    for name in args.scenes:
        scene = cornell_box()[0] if name == "cornell" else spot_room()
        sizes, ref_size = SCENES[name]
        sizes, ref_size = args.sizes or sizes, args.ref_size or ref_size
        x, n, f = surface_points(scene)
        ref, Bref, vref, tref = evaluate(scene, x, n, f, patch_size=ref_size, transport="dense",
                                         rays_per_patch=4096, gather_error=0.01)
        print(f"{name}: {len(x)} points; reference {ref.stats['n_patches']} patches in {tref:.1f} s", flush=True)
        print(f"  {'config':<13} {'size m':>7} {'patches':>8} {'links':>9} {'MB':>7} {'bake+gather s':>14} "
              f"{'rms error':>10}")
        for size in sizes:
            for cfg in args.configs:
                r, B, valid, seconds = evaluate(scene, x, n, f, patch_size=size, **CONFIGS[cfg])
                ok = valid & vref & ~scene.emission[f].any(axis=1)          # emitters read their emission
                d = (B - Bref)[ok].sum(axis=1)
                err = float(np.sqrt((d ** 2).mean()) / np.sqrt((Bref[ok].sum(axis=1) ** 2).mean()))
                st = r.stats
                row = dict(scene=name, config=cfg, patch_size=size, patches=st["n_patches"],
                           links=st.get("links"), transport_mb=st["transport_bytes"] / 2**20, seconds=seconds,
                           bake_seconds=st["timings"]["total"], error=err)
                rows.append(row)
                print(f"  {cfg:<13} {size:7.4f} {st['n_patches']:8d} {str(st.get('links') or '-'):>9} "
                      f"{row['transport_mb']:7.1f} {seconds:14.1f} {100 * err:9.2f}%", flush=True)
    os.makedirs(os.path.dirname(args.json), exist_ok=True)
    with open(args.json, "w") as fh:
        json.dump({"rows": rows, "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}, fh,
                  indent=1)
    print(f"results: {args.json}")


if __name__ == "__main__":
    main()
