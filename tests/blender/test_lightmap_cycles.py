"""Lightmap texels against a Cycles texture bake of the same UV layout (COMBINED into a float image:
exitant radiance B/pi): a plane with a red box standing on it under a point lamp (direct light,
the box's shadow, colour bleeding), compared away from the box's footprint (the texels it cuts are
tested against Cycles in test_lightmap_contact.py); and a smooth low-poly sphere under a sky, whose
texels take no light from behind their faces."""
import bpy
import numpy as np

from radiosity_addon.blender.compat import ensure_node_tree

from tests.support.blender import (box_object, cycles_texture_bake, diffuse_material, floor_with_own_uv, image_pixels,
                                   point_lamp, select_only)

W, BLOCK = 32, 4
#: the smooth sphere's lightmap: its 32 faces get islands of about 15 x 15 texels
SMOOTH_W = 96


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


def test_smooth_low_poly_texels_against_a_cycles_texture_bake(addon):
    """A UV sphere of 8 segments and 4 rings shaded smooth, alone under a uniform sky: Cycles' diffuse
    surface takes no light from behind a texel's face, where the interpolated normal is tilted from
    it by up to 40 degrees (a share (1 - cos theta) / 2 of the hemisphere, 12%). Texels whose 3 x 3
    neighbourhood lies inside one island (border texels are filtered differently; 4,897 of them) agree
    with the Cycles bake (256 samples) within 3% each, 1% rms and 0.5% on the mean: measured 1.9%,
    0.36% and -0.01%. Taking the light from behind their faces they read 5.2%, 1.8% and +1.4%."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=8, ring_count=4, radius=0.5, location=(0, 0, 1))
    ball = bpy.context.object
    ball.data.shade_smooth()
    ball.data.materials.append(diffuse_material("ball", (0.8, 0.8, 0.8)))
    world = bpy.data.worlds.new("Sky")
    ensure_node_tree(world)
    world.node_tree.nodes["Background"].inputs[0].default_value = (0.5, 0.5, 0.5, 1.0)
    bpy.context.scene.world = world
    addon.output = "TEXTURE"
    addon.lightmap_size = SMOOTH_W
    addon.show_in_viewport = False
    select_only(ball)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    ours = image_pixels(f"{ball.name} Radiosity")[..., :3]
    cycles = cycles_texture_bake(ball, "Cycles", SMOOTH_W, samples=256)
    covered = cycles[..., 0] > 0
    inner = covered.copy()
    for dj in (-1, 0, 1):
        for di in (-1, 0, 1):
            inner &= np.roll(np.roll(covered, dj, axis=0), di, axis=1)
    inner[[0, -1], :] = inner[:, [0, -1]] = False
    assert inner.sum() >= 4000
    mine, ref = ours[inner, 1], cycles[inner, 1]
    print(f"inner texels {inner.sum()}: rms {np.sqrt(np.mean((mine / ref - 1) ** 2)):.4f}, "
          f"max {np.abs(mine / ref - 1).max():.4f}, mean {mine.mean() / ref.mean() - 1:+.4f}")
    np.testing.assert_allclose(mine, ref, rtol=0.03)
    assert np.sqrt(np.mean((mine / ref - 1) ** 2)) < 0.01 and abs(mine.mean() / ref.mean() - 1) < 0.005
