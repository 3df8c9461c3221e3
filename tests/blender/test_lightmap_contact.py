"""Lightmap texels under and along objects on the floor, against a Cycles texture bake of the same UV
layout (COMBINED: exitant radiance B/pi): a one-quad floor with its own RadiosityLightmap UV, a
32-sided cylinder (bpy.ops.mesh.primitive_cylinder_add) standing on it (its bottom cap a contact)
and a box sunk 0.1 m into it, under a sun and a sky. Both ways of baking: one-sided (the floor
inside the box is inside a closed object) and two-sided (the default).

The reference is each texel's mean: Cycles baked at UP times the resolution, averaged over the UP x
UP of each texel. A Cycles texture bake at the lightmap's own size averages its samples over the
texel in Blender 5.2, as the add-on does, but over the middle half of the texel in Blender 5.0 (its
jitter spans half the UV derivatives): 5.0 bakes blur an edge over half a texel, not a whole one."""
import math

import bpy
import numpy as np

from tests.support.blender import (box_object, cycles_texture_bake, diffuse_material, floor_with_own_uv, image_pixels,
                                   select_only, sun_and_sky)

W, SIZE, UP = 32, 2.0, 4
GREY = (0.6, 0.6, 0.6)


def _inside_convex(xy, corners):
    """(N,) True where the points xy (N,2) lie inside the convex polygon corners (k,2) (either way round)."""
    a, b = corners, np.roll(corners, -1, axis=0)
    cross = (b[:, 0] - a[:, 0]) * (xy[:, None, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (xy[:, None, 0] - a[:, 0])
    return (cross > 0).all(axis=1) | (cross < 0).all(axis=1)


def _covered(footprints, g):
    """(W,W,len(g)^2) bool: the floor points (i + g, j + g) of every texel (row j, column i) that a
    footprint (convex polygon (k,2)) covers."""
    u, v = np.meshgrid(g, g, indexing="ij")
    x = ((np.arange(W)[None, :, None] + u.ravel()) / W - 0.5) * SIZE
    y = ((np.arange(W)[:, None, None] + v.ravel()) / W - 0.5) * SIZE
    x, y = np.broadcast_arrays(x, y)
    xy = np.stack([x.ravel(), y.ravel()], axis=1)
    return np.any([_inside_convex(xy, f) for f in footprints], axis=0).reshape(x.shape)


def test_texels_under_and_along_a_standing_cylinder_and_a_sunk_box_read_what_cycles_reads(addon):
    """(a) Every texel wholly inside the cylinder's or the box's footprint reads dark, as in Cycles
    (0 there: its rays start in the pocket under the cap or inside the box): 0 one-sided, below 4%
    of the lit floor two-sided (the floor inside the box reads 2.8%: light the box's inner sides get
    from the patches of the floor's underside that reach out of the box); before, one-sided, the
    texels inside the sunk box were dilated from the lit ones around it (up to 105% of the lit
    floor). (b) The texels of the contact lines (the footprints cross them) against the texels' mean
    in Cycles, texel by texel: within 20% of the lit floor each (10-11% measured, where the sun's
    shadow edge also crosses the texel), 5% rms (2-2.7%), 3% on average (0.9-1.7%); before, they
    showed their visible part only (up to 75-80% of the lit floor too bright, 24-35% rms, 16-24% on
    average). The floor away from the objects within 3% of the lit value rms (0.8%, as before)."""
    floor = floor_with_own_uv(SIZE, 0.5)
    bpy.ops.mesh.primitive_cylinder_add(vertices=32, radius=0.3, depth=0.6, location=(-0.37, 0.29, 0.3))
    cylinder = bpy.context.object
    cylinder.data.materials.append(diffuse_material("cylinder", GREY))
    lo, hi = (0.23, -0.61, -0.1), (0.71, -0.17, 0.35)
    box_object("Box", lo, hi, GREY)
    sun_and_sky((0.5, -0.3, 0.0), 3.0, math.radians(2.0), (0.3, 0.3, 0.3))
    m = np.array(cylinder.matrix_world)
    cap = np.array([m[:3, :3] @ v.co + m[:3, 3] for v in cylinder.data.vertices])
    cap = cap[np.abs(cap[:, 2]) < 1e-6, :2]
    cap = cap[np.argsort(np.arctan2(cap[:, 1] - cap[:, 1].mean(), cap[:, 0] - cap[:, 0].mean()))]
    assert len(cap) == 32
    box = np.array([(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])])
    addon.output = "TEXTURE"
    addon.lightmap_size = W
    addon.show_in_viewport = False
    addon.quality = "PREVIEW"
    ours = {}
    for two_sided in (False, True):
        addon.two_sided = two_sided
        select_only(floor)
        assert bpy.ops.radiosity.bake() == {"FINISHED"}
        ours[two_sided] = image_pixels("Floor Radiosity")[..., 0]
    fine = cycles_texture_bake(floor, "Cycles", UP * W, samples=64)[..., 0]
    cycles = fine.reshape(W, UP, W, UP).mean(axis=(1, 3))
    lit = np.percentile(cycles, 90)
    assert lit > 0.4
    whole = _covered([cap, box], np.linspace(0, 1, 13))               # over the whole texel
    wholly = whole.all(axis=-1)
    line = whole.any(axis=-1) & ~wholly
    assert wholly.sum() >= 80 and line.sum() >= 50
    assert cycles[wholly].max() < 0.005 * lit, cycles[wholly].max() / lit
    inner = np.zeros((W, W), bool)
    inner[1:-1, 1:-1] = True
    away = inner.copy()
    for dj in (-1, 0, 1):                    # texels more than one texel from every footprint
        for di in (-1, 0, 1):
            away &= ~np.roll(np.roll(whole.any(axis=-1), dj, axis=0), di, axis=1)
    assert away.sum() > 500
    for two_sided, img in ours.items():
        assert img[wholly].max() < (0.04 if two_sided else 1e-6) * lit, (two_sided, img[wholly].max() / lit)
        err = (img[line] - cycles[line]) / lit
        assert np.abs(err).max() < 0.2 and np.sqrt((err ** 2).mean()) < 0.05 and np.abs(err).mean() < 0.03, \
            (two_sided, np.abs(err).max(), np.sqrt((err ** 2).mean()), np.abs(err).mean())
        rest = (img[away] - cycles[away]) / lit
        assert np.sqrt((rest ** 2).mean()) < 0.03, (two_sided, np.sqrt((rest ** 2).mean()))
