"""The fast subset of the corpus (bench/corpus/): seven user-style scenes baked with the add-on's defaults
and compared per corner with their committed two-seed Cycles references (bench/corpus/refs/<scene>.npz),
and every corpus generator built twice to the same hashes.

The per-object bounds are REGRESSION BOUNDS, not targets (issue 18's are rms <= 2%, |mean| <= 1%,
p99 <= 10%): they hold today with margin and fail when a change makes these scenes worse. The errors are
bench/corpus/measure.py's (relative error per corner, the reference clipped below at 5% of its object's
mean; rms noise-corrected, p99 raw; mean signed, area-weighted). Measured 2026-12-22 with Blender 5.0.1
(rms / p99 / mean):

- cube_single_quads_on_grid_sun (the default cube, six single quads, on a grid; sun and sky):
  ground 0.20% / 1.32% / -0.01%, cube 1.25% / 4.72% / -0.16%.
- cabinet_gap_5cm_area (issue 18 #3: a cabinet 5 cm in front of a wall under an area light):
  floor 0.83% / 2.84% / +0.02%, wall 2.17% / 13.5% / +0.06%, cabinet 1.89% / 14.1% / -0.06%
  (before the crevice work: wall 5.53% / 32.6%, cabinet 3.94% / 19.3%).
- colour_bleeding_corner_area (red and green walls meeting a white floor, a white cube; area light):
  floor 0.31% / 1.94% / +0.02%, red wall 0.57% / 4.62% / +0.04%, green wall 0.40% / 3.30% / +0.05%,
  cube 0.85% / 3.67% / -0.04%.
- room_inward_normals_point_radius (a closed room lit by a point lamp with a radius, a box and a ball
  on the floor): room 1.15% / 4.84% / +0.22%, box 0.73% / 3.93% / +0.05% (2.9% rms when the near
  field read the other surfaces' light at the patches' means), ball 16.7% / 116% / +0.33% (its
  contact corners; the mean was +3.0% when smooth corners took light from behind their triangles).
- room_ceiling_area_ellipse_furnished (a table, a ball resting on it, an elliptic ceiling light):
  room 0.97% / 5.04% / +0.14%, table 1.18% / 5.12% / -0.07%. The ball (16.7% rms) is left out.
- linked_duplicates_icospheres_sun (three icospheres sharing one smooth mesh on a ground; sun):
  ground 2.85% / 2.68% / +0.02%, ball 3.98% / 21.9% / -0.23% (7.2% rms and +1.7% on the mean when
  smooth corners took light from behind their triangles).
- world_only_sky_objects (sky only: a smooth Suzanne sunk 2 cm into the ground, a cube): ground
  0.30% / 1.55% / +0.07%, suzanne 96.7% / 237% / +0.21% (the rms is the corners where her eyes meet
  her head, which Cycles reads black; the mean was +7.6% when smooth corners took light from behind
  their triangles), cube 0.22% / 1.32% / +0.06%.

The figures are those of commit 3cf6f73 (the near field reads the other surfaces' light where it
looks); before it the cube read 1.53% / 4.95%, the colour bleeding cube 1.39% / 4.76%.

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
    "cube_single_quads_on_grid_sun": {"ground": (0.0020, 0.0132, 0.0001), "cube": (0.0125, 0.0472, 0.0016)},
    "cabinet_gap_5cm_area": {"floor": (0.0083, 0.0284, 0.0002), "wall": (0.0217, 0.135, 0.0006),
                             "cabinet": (0.0189, 0.141, 0.0006)},
    "colour_bleeding_corner_area": {"floor": (0.0031, 0.0194, 0.0002), "red_wall": (0.0057, 0.0462, 0.0004),
                                    "green_wall": (0.0040, 0.0330, 0.0005), "cube": (0.0085, 0.0367, 0.0004)},
    "room_inward_normals_point_radius": {"room": (0.0115, 0.0484, 0.0022), "box": (0.0073, 0.0393, 0.0005),
                                         "ball": (0.1671, 1.1585, 0.0033)},
    "room_ceiling_area_ellipse_furnished": {"room": (0.0097, 0.0504, 0.0014), "table": (0.0118, 0.0512, 0.0007)},
    "linked_duplicates_icospheres_sun": {"ground": (0.0285, 0.0268, 0.0002), "ball": (0.0398, 0.2194, 0.0023)},
    "world_only_sky_objects": {"ground": (0.0030, 0.0155, 0.0007), "suzanne": (0.9673, 2.3717, 0.0021),
                               "cube": (0.0022, 0.0132, 0.0006)},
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
