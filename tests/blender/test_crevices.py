"""Crevices against Cycles: a cabinet (Blender's cube, scaled 0.8 x 0.45 x 1.6 m, scale applied,
subdivided with 3 cuts) standing on a 3 m floor (Grid, 12 x 12) 5 cm in front of a wall (Grid 3 m,
12 x 12, facing the room), under a 1 m square area light (200 W); black world. The light reaches the
gap only through its mouths (its top and sides), and falls off across the gap's depth within a few
gap widths, while the wall's quads are 25 cm wide: the elements and patches there must be cut to the
gap's width (discretize.signature.refine_crevices), or each patch carries the light of the gap's
mouth deep into it.

Reference: tests/blender/data/crevice_gap.npz, two seeds of 16,384 samples (bench/cycles_bake.py:
COMBINED, 128 bounces, no adaptive sampling); noise of their mean 0.06% over all corners, 4.4% rms
(per corner, relative) at the wall's corners in the gap and 3.3% at the cabinet's back (the gap is
dark). Regenerate with `.venv/bin/python tests/blender/test_crevices.py` (about 5 minutes).

Measured (2026-12-22, 5.0): in the gap, the wall's 78 corners read 1.35x Cycles on average before the
crevice cut (rms 45% per corner, 2.5x at worst), 1.11x after (rms 30%, 2.4x at worst: the corners in
the gap's bottom crease, whose floor strip is still coarse); the cabinet's back 1.21x (rms 23%) before,
1.05x (rms 8%) after; the whole scene 0.60% -> 0.36% per corner."""
import math
import os
import sys

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "bench"))
import metrics  # noqa: E402
import refs  # noqa: E402
import scenes  # noqa: E402

DATA = os.path.join(ROOT, "tests", "blender", "data")
REFERENCE = os.path.join(DATA, "crevice_gap.npz")
OBJECTS = ("floor", "wall", "cabinet")
GAP = 0.05


def _grid(name, size, quads, location, rotation, material):
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=quads, y_subdivisions=quads, size=size, location=location,
                                    rotation=rotation)
    obj = bpy.context.object
    obj.name = obj.data.name = name
    obj.data.materials.append(material)
    return obj


def _cabinet(name, lo, hi, cuts, material):
    import bmesh
    lo, hi = np.array(lo, float), np.array(hi, float)
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=tuple((lo + hi) / 2), scale=tuple(hi - lo))
    obj = bpy.context.object
    obj.name = obj.data.name = name
    bpy.ops.object.transform_apply(location=False, rotation=False, scale=True)
    bm = bmesh.new()
    bm.from_mesh(obj.data)
    bmesh.ops.subdivide_edges(bm, edges=bm.edges[:], cuts=cuts, use_grid_fill=True)
    bm.normal_update()
    bm.to_mesh(obj.data)
    bm.free()
    obj.data.update()
    obj.data.materials.append(material)
    return obj


def cabinet_gap(gap=GAP):
    """The scene of the module docstring (from empty factory settings); returns bench/scenes.py's
    description of it."""
    scenes._start()
    floor = _grid("floor", 3.0, 12, (0, 0, 0), (0, 0, 0), scenes.diffuse_material("floor", (0.55, 0.5, 0.45)))
    wall = _grid("wall", 3.0, 12, (0, 1.0, 1.5), (math.pi / 2, 0, 0), scenes.diffuse_material("wall", (0.8, 0.8, 0.78)))
    cab = _cabinet("cabinet", (-0.4, 1.0 - gap - 0.45, 0.0), (0.4, 1.0 - gap, 1.6), 3,
                   scenes.diffuse_material("cabinet", (0.45, 0.3, 0.2)))
    scenes.lamp("area", "AREA", (0.2, -0.3, 2.4), 200.0, direction=(0, 0.35, -1.0), shape="SQUARE", size=1.0)
    scenes.set_world((0, 0, 0), 1.0)
    return scenes._describe("crevice_cab", {"gap": gap}, [floor, wall, cab], ["cabinet gap"])


def gap_corners(name, pos):
    """(L,) bool: the corners in the gap (the wall behind the cabinet, the cabinet's back), not on
    the cabinet's outline."""
    inside = (np.abs(pos[:, 0]) < 0.399) & (pos[:, 2] < 1.599)
    if name == "wall":
        return inside
    if name == "cabinet":
        return inside & (np.abs(pos[:, 1] - (1.0 - GAP)) < 1e-4) & (pos[:, 2] > 1e-3)
    return np.zeros(len(pos), dtype=bool)


def test_gap_behind_a_cabinet_against_cycles():
    import radiosity_addon
    from tests.support.blender import attribute, select_only
    cabinet_gap()
    radiosity_addon.register()
    try:
        objs = [bpy.data.objects[n] for n in OBJECTS]
        seeds, weights, _ = refs.load(REFERENCE, objs)
        select_only(*objs)
        assert bpy.ops.radiosity.bake() == {"FINISHED"}
        values = {o.name: attribute(o, "Radiosity_front")[:, :3] for o in objs}
        table = metrics.format_table(metrics.compare(values, seeds, weights))
        result = metrics.compare(values, seeds, weights)
        assert result["all"]["corrected"] < 0.01, table
        for o in objs:
            assert result[o.name]["mean_error_area"] < 0.01, (o.name, table)
        # before the crevice cut: wall 1.35x (rms 45%), cabinet's back 1.21x (rms 23%)
        for name, mean_ratio, rms in (("wall", 1.2, 0.38), ("cabinet", 1.1, 0.15)):
            m = gap_corners(name, scenes.corner_positions(bpy.data.objects[name]))
            ref = seeds[name].mean(axis=0)[m]
            v = values[name][m]
            ratio = np.linalg.norm(v, axis=1) / np.linalg.norm(ref, axis=1)
            rel = np.linalg.norm(v - ref, axis=1) / np.linalg.norm(ref, axis=1)
            assert m.sum() > 30
            assert abs(ratio.mean() - 1) < mean_ratio - 1, (name, "gap corners' mean ratio", ratio.mean())
            assert np.sqrt(np.mean(rel ** 2)) < rms, (name, "gap corners' rms", np.sqrt(np.mean(rel ** 2)))
    finally:
        radiosity_addon.unregister()


if __name__ == "__main__":          # regenerate the reference (two seeds of 16,384 samples)
    desc = cabinet_gap()
    arrays, meta = refs.make_reference(desc, 16384, (0, 1), log=lambda s: print(s, flush=True))
    refs.save(REFERENCE, arrays, meta)
    refs.print_noise(meta)
