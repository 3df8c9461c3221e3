"""Every value the add-on computes on a fixed set of scenes, to one .npz, and a bit-for-bit comparison
of two such files: the check that a refactoring changed no value.

    .venv/bin/python bench/snapshot.py --out before.npz [--parts core cornell outdoor interior furnace lightmap large]
    .venv/bin/python bench/snapshot.py --compare before.npz after.npz

Parts (each a fresh set of scenes, default settings unless named):
- core: a closed box with a block (pure core API: Scene, bake, Result.irradiance_at / radiosity_at,
  relight), every form-factor method x every solver, the hierarchical transport, each light type;
- cornell, outdoor, interior, furnace: bench/scenes.py's scenes, outdoor, interior and furnace through bpy.ops.radiosity.bake()
  (the per-corner bench's bakes), every corner attribute written;
- lightmap: the tessellated Cornell box's lightmaps at 64 x 64 (the lightmap bench's bake, smaller);
- large: the furnished room of bench_large.py (about 100k faces, 400k corners; about a minute).
Only public API is used, so the same script runs on the code before and after a change.
"""
import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path[:0] = [HERE, ROOT]

import numpy as np  # noqa: E402


def _box_scene(core, lights, two_sided=False, emit_block=False):
    """A 2 x 2 x 2 m closed box (inward faces, one quad each, grey, red and green walls) with a
    0.6 m block standing on its floor (outward faces), one quad per face."""
    V, Fc, rho, emit = [], [], [], []

    def quad(p0, p1, p2, p3, r, e=(0, 0, 0)):
        base = len(V)
        V.extend([p0, p1, p2, p3])
        Fc.append([base, base + 1, base + 2, base + 3])
        rho.append(r)
        emit.append(e)

    s = 1.0
    grey, red, green = (0.7, 0.7, 0.7), (0.63, 0.065, 0.05), (0.14, 0.45, 0.09)
    quad((-s, -s, -s), (s, -s, -s), (s, s, -s), (-s, s, -s), grey)              # floor, normal +z
    quad((-s, -s, s), (-s, s, s), (s, s, s), (s, -s, s), grey)                  # ceiling, normal -z
    quad((-s, -s, -s), (-s, s, -s), (-s, s, s), (-s, -s, s), red)               # x = -1, normal +x
    quad((s, -s, -s), (s, -s, s), (s, s, s), (s, s, -s), green)                 # x = +1, normal -x
    quad((-s, s, -s), (s, s, -s), (s, s, s), (-s, s, s), grey)                  # y = +1, normal -y
    quad((-s, -s, -s), (-s, -s, s), (s, -s, s), (s, -s, -s), grey)              # y = -1, normal +y
    a, b, h = -0.3, 0.3, -s + 0.6
    e = (5.0, 5.0, 5.0) if emit_block else (0, 0, 0)
    quad((a, a, h), (b, a, h), (b, b, h), (a, b, h), (0.5, 0.5, 0.5), e)         # top
    quad((a, a, -s), (b, a, -s), (b, a, h), (a, a, h), (0.5, 0.5, 0.5))         # -y side
    quad((b, a, -s), (b, b, -s), (b, b, h), (b, a, h), (0.5, 0.5, 0.5))
    quad((b, b, -s), (a, b, -s), (a, b, h), (b, b, h), (0.5, 0.5, 0.5))
    quad((a, b, -s), (a, a, -s), (a, a, h), (a, b, h), (0.5, 0.5, 0.5))
    F = np.array(Fc)
    two = np.zeros(len(F), dtype=bool)
    if two_sided:
        two[6:] = True
    return core.Scene(np.array(V, dtype=float), F, np.array(rho), np.array(emit), lights=lights, two_sided=two)


def part_core(out):
    import warnings
    from radiosity_addon import core
    warnings.simplefilter("ignore")
    lamp = core.PointLight(np.array((0.2, -0.4, 0.7)), power=np.array((80.0, 80.0, 80.0)), radius=0.05)
    lights = {
        "point": [lamp],
        "sun_sky": [core.SunLight(np.array((0.3, 0.2, -1.0)), irradiance=np.array((3.0, 3.0, 3.0)), angle=0.05), core.Sky(np.array((0.2, 0.3, 0.5)))],
        "area": [core.AreaLight(np.array(((-0.3, -0.3, 0.95), (-0.3, 0.3, 0.95), (0.3, 0.3, 0.95), (0.3, -0.3, 0.95))),
                                exitance=np.array((60.0, 60.0, 60.0)))],
    }
    pts = np.array([[0.0, 0.0, -0.999], [0.5, 0.5, -0.999], [-0.999, 0.2, 0.1], [0.0, 0.0, -0.399],
                    [0.35, 0.0, -0.95], [0.9, -0.9, -0.999]])
    nrm = np.array([[0, 0, 1], [0, 0, 1], [1, 0, 0], [0, 0, 1], [0, 0, 1], [0, 0, 1]], dtype=float)
    fcs = np.array([0, 0, 2, 6, 0, 0])

    def put(key, res, gather=True):
        out[f"core/{key}/radiosity"] = res.radiosity
        out[f"core/{key}/irradiance"] = res.irradiance
        out[f"core/{key}/face_radiosity"] = res.face_radiosity
        if gather:
            out[f"core/{key}/irradiance_at"] = res.irradiance_at(pts, nrm, fcs)
            out[f"core/{key}/radiosity_at"] = res.radiosity_at(pts, nrm, fcs)

    for lname, ls in lights.items():
        scene = _box_scene(core, ls, emit_block=lname == "point")
        for ff in ("auto", "analytic", "raycast", "hemicube"):
            solvers = ("direct", "jacobi", "gauss_seidel", "southwell", "conjugate_gradient") \
                if lname == "point" else ("gauss_seidel",)
            for solver in solvers:
                t = time.perf_counter()
                extra = {"hemicube_resolution": 32} if ff == "hemicube" else {}
                res = core.bake(scene, patch_size=0.25, form_factors=ff, solver=solver, seed=3,
                                gather_rays=64, gather_light_samples=16, **extra)
                put(f"{lname}/{ff}/{solver}", res, gather=ff == "auto" or solver == "gauss_seidel")
                print(f"core {lname} {ff} {solver}: {time.perf_counter() - t:.1f} s", flush=True)
        res = core.bake(scene, patch_size=0.1, transport="hierarchical", seed=1, gather_rays=64,
                        gather_light_samples=16)
        put(f"{lname}/hierarchical", res)
        relit = res.relight(emission=np.full((scene.n_faces, 3), 0.5))
        put(f"{lname}/hierarchical_relit", relit)
    two = _box_scene(core, lights["point"], two_sided=True)
    put("two_sided", core.bake(two, patch_size=0.2, gather_rays=64, gather_light_samples=16))


def _bake_corners(desc, overrides=None):
    import bpy
    import bench_scenes
    values, seconds, settings, summary, error = bench_scenes.addon_bake(desc, overrides)
    if error:
        raise SystemExit(f"bake failed: {error}")
    objs = [bpy.data.objects[n] for n in desc["objects"]]
    vals = {}
    for o in objs:
        for attr in o.data.color_attributes:
            data = np.empty(len(attr.data) * 4, dtype=np.float32)
            attr.data.foreach_get("color", data)
            vals[f"{o.name}/{attr.name}"] = data.reshape(-1, 4)
    return vals, seconds, summary


def _part_corners(name):
    def part(out):
        import scenes
        vals, seconds, summary = _bake_corners(scenes.build(name))
        for k, v in vals.items():
            out[f"corners/{name}/{k}"] = v
        print(f"corners {name}: {seconds:.1f} s  {summary}", flush=True)
    return part


def part_lightmap(out):
    import bpy
    import bench_lightmap
    import scenes
    desc = scenes.cornell_tessellated()
    objs = [bpy.data.objects[n] for n in desc["objects"]]
    import radiosity_addon
    radiosity_addon.register()
    rs = bpy.context.scene.radiosity
    size = 64
    bench_lightmap.smart_uv(objs, rs.lightmap_margin, size)
    rs.output = "TEXTURE"
    rs.lightmap_size = size
    bench_lightmap._select(objs)
    t = time.perf_counter()
    if bpy.ops.radiosity.bake() != {"FINISHED"}:
        raise SystemExit(f"lightmap bake failed: {rs.last_error}")
    for o in objs:
        out[f"lightmap/{o.name}"] = bench_lightmap.pixels(bpy.data.images[f"{o.name} Radiosity"])
    print(f"lightmap: {time.perf_counter() - t:.1f} s  {rs.last_summary}", flush=True)


def part_large(out):
    import bench_large
    import scenes
    desc = scenes.furnished(glow=True, **bench_large.params_for(1.0))
    vals, seconds, summary = _bake_corners(desc)
    for k, v in vals.items():
        out[f"large/{k}"] = v
    print(f"large: {seconds:.1f} s  {summary}", flush=True)


PARTS = {"core": part_core, **{name: _part_corners(name) for name in ("cornell", "outdoor", "interior", "furnace")},
         "lightmap": part_lightmap, "large": part_large}


def compare(a_path, b_path):
    a, b = np.load(a_path), np.load(b_path)
    ka, kb = set(a.files), set(b.files)
    bad = 0
    for k in sorted(ka - kb):
        print(f"only in {a_path}: {k}")
        bad += 1
    for k in sorted(kb - ka):
        print(f"only in {b_path}: {k}")
        bad += 1
    same = 0
    for k in sorted(ka & kb):
        x, y = a[k], b[k]
        if x.shape != y.shape or x.dtype != y.dtype or x.tobytes() != y.tobytes():
            d = np.abs(x.astype(float) - y.astype(float)).max() if x.shape == y.shape else float("nan")
            print(f"DIFFERENT {k}: shapes {x.shape} {y.shape}, max |diff| {d:.3g}")
            bad += 1
        else:
            same += 1
    print(f"{same} arrays identical to the bit, {bad} different or missing")
    return 1 if bad else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out")
    ap.add_argument("--parts", nargs="+", default=list(PARTS), choices=list(PARTS))
    ap.add_argument("--compare", nargs=2, metavar=("A", "B"))
    args = ap.parse_args()
    if args.compare:
        return compare(*args.compare)
    if not args.out:
        ap.error("--out or --compare")
    out = {}
    for part in args.parts:        # each part in a fresh process: Blender's data and the add-on start clean
        if len(args.parts) > 1:
            import subprocess
            tmp = f"{args.out}.{part}.npz"
            subprocess.run([sys.executable, __file__, "--out", tmp, "--parts", part], check=True)
            with np.load(tmp) as z:
                out.update({k: z[k] for k in z.files})
            os.remove(tmp)
        else:
            PARTS[part](out)
    np.savez_compressed(args.out, **out)
    print(f"{len(out)} arrays -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
