"""The fast subset of the corpus (bench/corpus/): three user-style scenes baked with the add-on's defaults
and compared per corner with their committed two-seed Cycles references (bench/corpus/refs/<scene>.npz),
and every corpus generator built twice to the same hashes.

The per-object bounds are REGRESSION BOUNDS, not targets (issue 18's are rms <= 2%, |mean| <= 1%,
p99 <= 10%): they hold today with margin and fail when a change makes these scenes worse. The errors are
bench/corpus/measure.py's (relative error per corner, the reference clipped below at 5% of its object's
mean; rms noise-corrected, p99 raw; mean signed, area-weighted). Measured 2026-12-22 with Blender 5.0.1 at
the committed code of that day (rms / p99 / mean):

- cube_single_quads_on_grid_sun (the default cube, six single quads, on a grid; sun and sky):
  ground 0.23% / 1.28% / -0.01%, cube 1.53% / 4.95% / +0.08%.
- cabinet_gap_5cm_area (issue 18 #3: a cabinet 5 cm in front of a wall under an area light):
  floor 0.79% / 1.60% / -0.01%, wall 5.53% / 32.6% / +0.12%, cabinet 3.94% / 19.3% / -0.07%
  (the crevice work then in progress read wall 2.5% / 15.4%, cabinet 2.4% / 18.0%).
- colour_bleeding_corner_area (red and green walls meeting a white floor, a white cube; area light):
  floor 0.37% / 2.15% / -0.01%, red wall 1.02% / 4.56% / +0.12%, green wall 0.45% / 3.84% / +0.06%,
  cube 1.39% / 4.76% / -0.05%.

Bound = max(1.5 x today + 1%, today + 2%) for rms and p99, |today| + 1.5% for the mean. When a fix lowers
an error, lower its figure here (the same margin then applies) so the gain is kept. Scenes under
defects being fixed at the time (Suzanne with a live Subdivision Surface, open meshes) are left out
until their fixes land: their figures were moving.
"""
import os
import sys

import pytest

bpy = pytest.importorskip("bpy")

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BENCH = os.path.join(ROOT, "bench")
if BENCH not in sys.path:
    sys.path.insert(0, BENCH)

import bench_scenes  # noqa: E402  (bench/bench_scenes.py)
from corpus import measure  # noqa: E402
from corpus import refs as corpus_refs  # noqa: E402
from corpus import scenes as corpus_scenes  # noqa: E402

#: scene -> object -> today's (rms, p99, |mean error|); the bounds are _bound(rms), _bound(p99), |mean| + 1.5%
TODAY = {
    "cube_single_quads_on_grid_sun": {"ground": (0.0023, 0.0128, 0.0001), "cube": (0.0153, 0.0495, 0.0008)},
    "cabinet_gap_5cm_area": {"floor": (0.0079, 0.0160, 0.0001), "wall": (0.0553, 0.326, 0.0012),
                             "cabinet": (0.0394, 0.193, 0.0007)},
    "colour_bleeding_corner_area": {"floor": (0.0037, 0.0215, 0.0001), "red_wall": (0.0102, 0.0456, 0.0012),
                                    "green_wall": (0.0045, 0.0384, 0.0006), "cube": (0.0139, 0.0476, 0.0005)},
}


def _bound(today):
    return max(1.5 * today + 0.01, today + 0.02)


def _bake_defaults(desc):
    """The add-on's one-click bake of the scene's objects (bench_scenes.addon_bake): the corner values
    of the side a Cycles vertex bake evaluates ('_front' where two-sided), and the seconds it took."""
    import radiosity_addon
    try:
        values, seconds, settings, _, error = bench_scenes.addon_bake(desc)
        assert values and not error, error
        name = settings["attribute_name"]
        return values.get(name + "_front", values[name]), seconds
    finally:
        radiosity_addon.unregister()


def _reference_or_skip(desc):
    state, meta, reason = corpus_refs.status(desc)
    if state == "missing":
        pytest.fail(f"{desc['scene']}: no committed reference ({reason})")
    if state == "stale":
        if meta.get("blender", "").split()[0].rsplit(".", 1)[0] != bpy.app.version_string.split()[0].rsplit(".", 1)[0]:
            pytest.skip(f"{desc['scene']}: the scene built by Blender {bpy.app.version_string} differs from the one "
                        f"its reference was baked in ({meta.get('blender')}): {reason}")
        pytest.fail(f"{desc['scene']}: stale reference ({reason}); re-bake with bench/corpus/refs.py")
    return corpus_refs.load(desc)


@pytest.mark.parametrize("name", list(TODAY))
def test_corpus_scene_within_regression_bounds(name):
    desc = corpus_scenes.build(name)
    seeds, weights, meta = _reference_or_skip(desc)
    values, seconds = _bake_defaults(desc)
    report = []
    failures = []
    for obj, (rms, p99, mean) in TODAY[name].items():
        r = measure.summarize(measure.object_terms(values[obj], seeds[obj], weights[obj]))
        report.append(f"{obj}: rms {100 * r['rms']:.2f}% p99 {100 * r['p99']:.2f}% mean {100 * r['mean_error']:+.2f}%")
        if r["rms"] > _bound(rms):
            failures.append(f"{obj} rms {r['rms']:.4f} > {_bound(rms):.4f}")
        if r["p99"] > _bound(p99):
            failures.append(f"{obj} p99 {r['p99']:.4f} > {_bound(p99):.4f}")
        if abs(r["mean_error"]) > mean + 0.015:
            failures.append(f"{obj} mean {r['mean_error']:+.4f} beyond +-{mean + 0.015:.4f}")
    print(f"{name} ({seconds:.1f} s): " + "; ".join(report))
    assert not failures, f"{name}: " + "; ".join(failures) + " | " + "; ".join(report)


def test_every_generator_builds_deterministically():
    """Every corpus scene builds, stays small and gives the same three hashes (compared corners, lights
    and materials, evaluated geometry) when built twice; where a reference is committed, also the
    hashes it was baked with (so a generator change without a re-bake is caught)."""
    stale = []
    for name in corpus_scenes.names():
        a = corpus_scenes.build(name)
        ha = corpus_scenes.scene_hashes(a)
        b = corpus_scenes.build(name)
        hb = corpus_scenes.scene_hashes(b)
        assert ha == hb, (name, ha, hb)
        assert a["corners"] == b["corners"] and 0 < sum(a["corners"].values()) <= 12000, (name, a["corners"])
        assert set(a["classes"]) and a["samples"] in (1024, 2048, 4096), name
        state, meta, reason = corpus_refs.status(b, hashes=hb)
        if state == "stale" and meta.get("blender") == bpy.app.version_string:
            stale.append(f"{name}: {reason}")
    assert len(corpus_scenes.names()) >= 30
    assert not stale, "references stale against their own Blender version: " + "; ".join(stale)
