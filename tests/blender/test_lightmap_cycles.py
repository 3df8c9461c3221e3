"""Lightmap texels against a Cycles texture bake of the same UV layout (COMBINED into a float image:
exitant radiance B/pi): a plane with a red box standing on it under a point lamp (direct light,
the box's shadow, colour bleeding). Compared away from the box's footprint (the texels it cuts are
tested against Cycles in test_lightmap_contact.py)."""
import bpy
import numpy as np

from tests.support.blender import box_object, cycles_texture_bake, floor_with_own_uv, image_pixels, point_lamp, select_only

W, BLOCK = 32, 4


def test_texels_against_a_cycles_texture_bake(addon):
    floor = floor_with_own_uv(2.0, 0.5)
    lo, hi = (0.15, 0.05, 0.0), (0.65, 0.55, 0.5)
    box_object("Red", lo, hi, (0.8, 0.1, 0.1))
    point_lamp((-0.3, -0.2, 1.2), 150.0)
    addon.output = "TEXTURE"
    addon.lightmap_size = W
    addon.show_in_viewport = False
    addon.quality = "PREVIEW"
    select_only(floor)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    ours = image_pixels("Floor Radiosity")[..., :3]
    cycles = cycles_texture_bake(floor, "Cycles", W, samples=256)
    # blocks of 4 x 4 texels that the box's footprint (grown by one texel) does not touch
    x = (np.arange(W) + 0.5) / W * 2 - 1
    t = 2.0 / W
    foot_x = (x > lo[0] - 1.5 * t) & (x < hi[0] + 1.5 * t)
    foot_y = (x > lo[1] - 1.5 * t) & (x < hi[1] + 1.5 * t)
    touched = (foot_y[:, None] & foot_x[None, :]).reshape(W // BLOCK, BLOCK, W // BLOCK, BLOCK).any(axis=(1, 3))
    def blocks(a):
        return a.reshape(W // BLOCK, BLOCK, W // BLOCK, BLOCK, 3).mean(axis=(1, 3))
    mine, ref = blocks(ours)[~touched], blocks(cycles)[~touched]
    peak = ref[:, 0].max()
    assert len(ref) >= 50
    # every block within 1% of the peak; lit blocks (direct light) within 1% of their value
    np.testing.assert_allclose(mine, ref, atol=0.01 * peak, rtol=0)
    lit = ref[:, 1] > 0.2 * peak
    assert lit.sum() >= 40
    np.testing.assert_allclose(mine[lit], ref[lit], rtol=0.01)
    # the red box bleeds onto the floor beside it: more red than green next to its lit faces, as in Cycles
    beside = (np.abs(x - 0.05)[None, :] < 0.06) & (np.abs(x - 0.3)[:, None] < 0.2)
    assert (ours[beside, 0] > 1.02 * ours[beside, 1]).all() and (cycles[beside, 0] > 1.02 * cycles[beside, 1]).all()
