"""Every light type alone, per corner, against Cycles (tests/blender/data/single_<kind>.npz: two
seeds of 2,048 samples, bench/make_test_refs.py): a ground of 20 x 20 quads, a box standing on it
(its bottom touching the ground) and a floating plate casting a shadow; point and spot lamps with a
radius, a sun with a 5 degree disc, square and disc area lights, a uniform sky. Baked through the
operator with the default settings; Cycles bakes the side the normals point to (Radiosity_front).

Measured (this machine, 5.0): rms per-corner error over the lit corners 0.2% to 1.2% per object,
object means within 0.15%."""
import os
import sys

import bpy
import numpy as np
import pytest

from tests.support.blender import attribute, select_only


ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "bench"))
import metrics  # noqa: E402
import refs  # noqa: E402
import scenes  # noqa: E402

DATA = os.path.join(ROOT, "tests", "blender", "data")
OBJECTS = ("ground", "box", "plate")


@pytest.mark.parametrize("kind", scenes.SINGLE_KINDS)
def test_light_type_per_corner_against_cycles(kind):
    import radiosity_addon
    scenes.single_light(kind)                     # from factory settings
    radiosity_addon.register()
    try:
        objs = [bpy.data.objects[n] for n in OBJECTS]
        seeds, weights, meta = refs.load(os.path.join(DATA, f"single_{kind}.npz"), objs)
        select_only(*objs)
        assert bpy.ops.radiosity.bake() == {"FINISHED"}
        values = {o.name: attribute(o, "Radiosity_front")[:, :3] for o in objs}
        result = metrics.compare(values, seeds, weights)
        for name in OBJECTS:
            r = result[name]
            assert r["corrected_lit"] < 0.02, (kind, name, metrics.format_table(result))
            assert r["mean_error_area"] < 0.01, (kind, name, metrics.format_table(result))
    finally:
        radiosity_addon.unregister()
