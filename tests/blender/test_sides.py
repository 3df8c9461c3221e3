"""The side a two-sided bake does not show: an object's inside shows its patch values (no gather),
and they are right: a glowing closed sphere (both sides emit radiance 0.1 and reflect 0.5) under a
lamp, beside a floor, is a furnace inside, exactly 0.2 at every inside corner, while the top of its
outside reads more. (The floor's underside faces nothing: it shows its patches too.)"""
import os
import sys

import bpy
import numpy as np

from tests.support.blender import attribute, select_only


ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "bench"))
import scenes  # noqa: E402


def test_inside_of_a_closed_sphere_shows_its_patches_and_reads_the_furnace_value(monkeypatch):
    import radiosity_addon
    from radiosity_addon.core.outputs import sides
    scenes._start()
    glow = scenes.glowing_diffuse_material("glow", 0.5, 0.1)
    sphere = scenes._primitive(bpy.ops.mesh.primitive_uv_sphere_add, "sphere", glow, smooth=True,
                               segments=32, ring_count=16, radius=0.5, location=(0, 0, 1))
    floor = scenes.mesh_object("floor", [scenes.rect((-2, -2, 0), (4, 0, 0), (0, 4, 0), 0.25)],
                               scenes.diffuse_material("grey", (0.5, 0.5, 0.5)))
    scenes.lamp("lamp", "POINT", (0.5, 0.3, 3.0), 200.0)
    scenes.set_world()
    gathered = []
    real = sides.corner_radiosity

    def counting(result, mesh, flip=False, **kw):
        gathered.append(flip)
        return real(result, mesh, flip=flip, **kw)
    monkeypatch.setattr(sides, "corner_radiosity", counting)

    radiosity_addon.register()
    try:
        select_only(sphere, floor)
        assert bpy.context.scene.radiosity.two_sided
        assert bpy.ops.radiosity.bake() == {"FINISHED"}
        assert gathered == [False, False]          # the fronts; not the inside, not the floor's underside
        inside = attribute(sphere, "Radiosity_back")[:, :3]
        np.testing.assert_allclose(inside, 0.2, rtol=0.01)
        outside = attribute(sphere, "Radiosity")[:, :3]
        assert (outside >= 0.1).all() and outside.max() > 0.3       # its own glow, and the lamp on top
    finally:
        radiosity_addon.unregister()
