"""Lightmap textures (scene.radiosity.output TEXTURE / BOTH) through bpy.ops.radiosity.bake(): texels
against closed forms (a point lamp over a plane, its shadow under a blocker, no leak under a wall),
the UV layer rule, dilation, the OpenEXR round trip, both outputs, cancel, undo, bad input, preview."""
import math
import os
import re

import bpy
import numpy as np
import pytest

from radiosity_addon.blender.job import Worker, prepare
from radiosity_addon.blender.output.lightmap import MAX_SIZE, TEXTURE_SHADING, UV_NAME
from radiosity_addon.core import Cancelled
from radiosity_addon.core.outputs.texels import rasterize
from tests.support.blender import (attribute, box_object, diffuse_material, floor_with_own_uv, grid, image_pixels,
                                   point_lamp, select_only, uv_coordinates)

def _sub_sample_xy(W, size, samples=2):
    """(W,W,S,2) world x, y of the sub-samples of every texel of floor_with_own_uv (row j, column i)."""
    off = (np.arange(samples) + 0.5) / samples
    a, b = np.meshgrid(off, off, indexing="ij")
    u = (np.arange(W)[None, :, None] + a.ravel()[None, None, :]) / W
    v = (np.arange(W)[:, None, None] + b.ravel()[None, None, :]) / W
    u, v = np.broadcast_arrays(u, v)
    return np.stack([(u - 0.5) * size, (v - 0.5) * size], -1)


def test_point_lamp_texels_against_closed_form(addon):
    """Each texel of a plane under a point lamp of power P reads the mean over its sub-samples of
    rho P cos / (4 pi d^2) / pi, within 1% away from the plane's border; the user's own
    RadiosityLightmap layer is used as it is."""
    rho, P, h, W = 0.6, 150.0, 1.0, 32
    floor = floor_with_own_uv(rho=rho)
    own = uv_coordinates(floor, UV_NAME)
    lamp = point_lamp((0.3, -0.2, h), P)
    addon.output = "TEXTURE"
    addon.lightmap_size = W
    addon.patch_size = 0.5
    select_only(floor)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    np.testing.assert_array_equal(uv_coordinates(floor, UV_NAME), own)
    img = bpy.data.images["Floor Radiosity"]
    assert tuple(img.size) == (W, W) and img.is_float
    px = image_pixels("Floor Radiosity")
    assert np.isfinite(px).all()
    xy = _sub_sample_xy(W, 2.0)
    d = np.concatenate([xy, np.zeros(xy.shape[:-1] + (1,))], -1) - np.array(lamp.location)
    r = np.linalg.norm(d, axis=-1)
    expected = (rho * P * h / (4 * math.pi * r ** 3) / math.pi).mean(axis=-1)
    inner = np.zeros((W, W), bool)
    inner[1:-1, 1:-1] = True
    np.testing.assert_allclose(px[inner, 0], expected[inner], rtol=0.01)
    np.testing.assert_allclose(px[..., 3], 1.0)
    assert "Radiosity" not in floor.data.color_attributes          # TEXTURE only: no attribute


BLOCKER_RHO, BLOCKER_P, BLOCKER_LAMP = 0.5, 200.0, (-0.4, 0.0, 1.5)


def _blocker_scene():
    """A 2 m floor (rho 0.5, own UVs) under a 200 W point lamp, a black square 0.5 m above it and a
    black wall (a closed box) standing on it. Returns the floor."""
    floor = floor_with_own_uv(2.0, BLOCKER_RHO)
    point_lamp(BLOCKER_LAMP, BLOCKER_P)
    box_object("Blocker", (-0.65, -0.25, 0.5), (-0.15, 0.25, 0.52))
    box_object("Wall", (0.3, -1.2, 0.0), (0.4, 1.2, 0.8))
    return floor


def _blocker_truth(W):
    """For _blocker_scene's W x W lightmap: (shadow, lit, closed, far) (W,W): texels whose
    sub-samples all lie in the blocker's shadow, texels wholly lit (not on the image border), the
    closed form rho P cos / (4 pi d^2) / pi averaged over each texel's sub-samples, and texels
    wholly on or beyond the wall's lamp-side face (x >= 0.3)."""
    rho, P, size = BLOCKER_RHO, BLOCKER_P, 2.0
    xy = _sub_sample_xy(W, size)
    L = np.array(BLOCKER_LAMP)
    # shadow of the blocker's top (z = 0.52) on the floor: the lamp's rays through the square
    t = (L[2] - 0.52) / L[2]
    hit = L[:2] + t * (xy - L[:2])                 # where the ray from the lamp to each point crosses z = 0.52
    under = ((hit[..., 0] > -0.65) & (hit[..., 0] < -0.15) & (np.abs(hit[..., 1]) < 0.25))
    # (the bottom z = 0.5 casts a slightly larger shadow: count a point shadowed by either face)
    t2 = (L[2] - 0.5) / L[2]
    hit2 = L[:2] + t2 * (xy - L[:2])
    under |= (hit2[..., 0] > -0.65) & (hit2[..., 0] < -0.15) & (np.abs(hit2[..., 1]) < 0.25)
    lit_band = xy[..., 0] < 0.3 - 1e-9            # on the lamp's side of the wall
    d = np.concatenate([xy, np.zeros(xy.shape[:-1] + (1,))], -1) - L
    r = np.linalg.norm(d, axis=-1)
    closed = rho * P * L[2] / (4 * math.pi * r ** 3) / math.pi
    shadow = under.all(axis=-1) & lit_band.all(axis=-1)
    lit = ~under.any(axis=-1) & lit_band.all(axis=-1)
    lit[[0, -1], :] = lit[:, [0, -1]] = False
    x0 = (np.arange(W) / W - 0.5) * size          # each texel column's lower x edge
    far = np.broadcast_to(x0 >= 0.3 - 1e-9, (W, W)).copy()      # wholly under the wall or beyond it
    far[:, [0, -1]] = far[[0, -1], :] = False
    return shadow, lit, closed.mean(axis=-1), far


def test_shadow_of_a_blocker_and_no_leak_under_a_wall(addon):
    """A black square 0.5 m above a plane, below a point lamp: texels whose sub-samples all lie in
    its shadow are dark, lit ones read the closed form (2%). A black wall (a closed box) stands on
    the plane: every texel under it or beyond it stays dark (no light under it)."""
    W = 40
    floor = _blocker_scene()
    addon.output = "TEXTURE"
    addon.lightmap_size = W
    addon.patch_size = 0.25
    select_only(floor)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    px = image_pixels("Floor Radiosity")[..., 0]
    shadow, lit, closed, far = _blocker_truth(W)
    assert shadow.sum() > 20 and lit.sum() > 300
    peak = closed[lit].max()
    assert px[shadow].max() < 0.02 * peak
    np.testing.assert_allclose(px[lit], closed[lit], rtol=0.02)
    assert far.sum() > 200
    assert px[far].max() < 1e-3 * peak


def test_adaptive_texels_read_what_every_point_gathered_reads(addon):
    """Adaptive Texels on and off on a floor with a blocker's hard shadow and a wall standing on it
    (64 x 64): with it on, lit texels read the closed form (1%), shadowed ones and those beyond the
    wall stay dark, and per texel it is within 1.5% of the lit peak of the bake with every point
    gathered; on gathers at fewer than half the points, off at every one (the summary says how
    many)."""
    W = 64
    floor = _blocker_scene()
    addon.output, addon.lightmap_size, addon.patch_size = "TEXTURE", W, 0.25
    images, counts = {}, {}
    for adaptive in (True, False):
        addon.lightmap_adaptive = adaptive
        select_only(floor)
        assert bpy.ops.radiosity.bake() == {"FINISHED"}
        images[adaptive] = image_pixels("Floor Radiosity")[..., :3]
        gathered, shown = re.search(r"light gathered at ([\d,]+) of ([\d,]+) texel points", addon.last_summary).groups()
        counts[adaptive] = (int(gathered.replace(",", "")), int(shown.replace(",", "")))
    assert counts[False][0] == counts[False][1] == W * W * 4
    assert counts[True][1] == counts[False][1] and counts[True][0] < 0.5 * counts[True][1]
    shadow, lit, closed, far = _blocker_truth(W)
    assert shadow.sum() > 50 and lit.sum() > 800 and far.sum() > 500
    adaptive = images[True][..., 0]
    peak = closed[lit].max()
    np.testing.assert_allclose(adaptive[lit], closed[lit], rtol=0.01)
    assert adaptive[shadow].max() < 0.02 * peak and adaptive[far].max() < 1e-3 * peak
    assert np.abs(images[True] - images[False]).max() < 0.015 * images[False].max()


def _pixel_coverage(obj, W):
    """(W,W) bool: texels the RadiosityLightmap UV triangles of obj overlap."""
    me = obj.data
    me.calc_loop_triangles()
    tri = np.empty(3 * len(me.loop_triangles), dtype=np.int64)
    me.loop_triangles.foreach_get("loops", tri)
    L = len(me.loops)
    tx = rasterize(uv_coordinates(obj, UV_NAME), np.zeros((L, 3)), np.tile((0.0, 0.0, 1.0), (L, 1)), np.zeros(L, int),
                   tri.reshape(-1, 3), W, W, samples=1)
    cov = np.zeros(W * W, bool)
    cov[tx.texel] = True
    return cov.reshape(W, W), tx.overlaps


def test_new_uv_layer_leaves_the_users_uv_alone_and_dilates(addon):
    """A mesh with two UV layers of its own (one active, the other the render UV) gets a new
    RadiosityLightmap layer by Lightmap Pack: no overlapping islands, the user's layers, the active
    and the render one unchanged. Every pixel within the margin of an island is filled (not zero),
    no pixel is NaN."""
    plane = grid("Plane", 2.0, 3, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    me = plane.data
    mine = me.uv_layers.new(name="Mine")
    rng = np.random.default_rng(1)
    mine.data.foreach_set("uv", rng.random(2 * len(me.loops)))
    me.uv_layers["UVMap"].active_render = False
    mine.active_render = True
    me.uv_layers.active = me.uv_layers["UVMap"]
    before = {n: uv_coordinates(plane, n) for n in ("UVMap", "Mine")}
    bpy.ops.object.light_add(type="SUN", rotation=(0.4, 0.2, 0))
    W, margin = 64, 2
    addon.output = "TEXTURE"
    addon.lightmap_size, addon.lightmap_margin = W, margin
    addon.show_in_viewport = False
    addon.quality = "PREVIEW"
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    assert [u.name for u in me.uv_layers] == ["UVMap", "Mine", UV_NAME]
    for n, uv in before.items():
        np.testing.assert_array_equal(uv_coordinates(plane, n), uv)
    assert me.uv_layers.active.name == "UVMap"
    assert [u.name for u in me.uv_layers if u.active_render] == ["Mine"]
    lm = uv_coordinates(plane, UV_NAME)
    assert (lm >= 0).all() and (lm <= 1).all() and np.ptp(lm, axis=0).min() > 0.5
    cov, overlaps = _pixel_coverage(plane, W)
    assert overlaps == 0
    # pixels within `margin` of an island (Chebyshev distance), the gap between islands
    near = cov.copy()
    for _ in range(margin):
        p = np.pad(near, 1)
        near = np.zeros_like(near)
        for dj in (0, 1, 2):
            for di in (0, 1, 2):
                near |= p[dj:dj + W, di:di + W]
    px = image_pixels("Plane Radiosity")
    assert np.isfinite(px).all()
    ring = near & ~cov
    assert ring.sum() > 100
    assert (px[ring, :3] > 0.5 * px[cov, :3].min(axis=0)).all()
    assert (px[~near, :3] > 0).all()


def test_exr_round_trip_is_linear_and_restores_render_settings(addon, tmp_path):
    """Save as OpenEXR (32 and 16 bit): the file reloads with the baked values (exact for float,
    half precision for half), in a linear colour space; the scene's render image settings are given
    back; packing keeps the values in the .blend."""
    floor = floor_with_own_uv()
    point_lamp((0.0, 0.0, 1.0), 100.0)
    settings = bpy.context.scene.render.image_settings
    settings.file_format, settings.color_depth, settings.color_mode = "PNG", "16", "RGB"
    addon.output = "TEXTURE"
    addon.lightmap_size = 16
    addon.patch_size = 0.5
    addon.lightmap_save = True
    addon.lightmap_directory = str(tmp_path)
    select_only(floor)
    baked = None
    for depth, rtol in (("32", 0.0), ("16", 1e-3)):           # (half: 11 significant bits)
        addon.lightmap_depth = depth
        assert bpy.ops.radiosity.bake() == {"FINISHED"}
        assert (settings.file_format, settings.color_depth, settings.color_mode) == ("PNG", "16", "RGB")
        path = tmp_path / "Floor_Radiosity.exr"              # (the image name, spaces as '_')
        assert path.exists()
        if baked is None:                # the float bake; the re-bake gives the same values
            baked = image_pixels("Floor Radiosity")
            assert baked[..., 0].min() > 0.1
        loaded = bpy.data.images.load(str(path), check_existing=False)
        assert loaded.is_float and loaded.file_format == "OPEN_EXR"
        assert "linear" in loaded.colorspace_settings.name.lower()
        np.testing.assert_allclose(image_pixels(loaded.name), baked, rtol=rtol, atol=0)
        bpy.data.images.remove(loaded)
    # the image refers to the file now, and is packed
    img = bpy.data.images["Floor Radiosity"]
    assert img.packed_file is not None and "linear" in img.colorspace_settings.name.lower()
    blend = str(tmp_path / "lightmap.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    os.remove(path)
    bpy.ops.wm.open_mainfile(filepath=blend)
    np.testing.assert_allclose(image_pixels("Floor Radiosity"), baked, rtol=2e-3)


def test_both_writes_attribute_and_image(addon):
    floor = floor_with_own_uv()
    point_lamp((0.0, 0.0, 1.0), 100.0)
    addon.output = "BOTH"
    addon.lightmap_size = 16
    addon.patch_size = 0.5
    select_only(floor)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    assert "Floor Radiosity" in bpy.data.images
    corners = attribute(floor)[:, 0]
    px = image_pixels("Floor Radiosity")[..., 0]
    # the corners of the 2 m quad are 1.41 m from the lamp, the centre 1 m: the image spans both
    assert corners.min() > 0 and px.max() > 2 * corners.max()


def test_density_sizes_each_image(addon):
    small = grid("Small", 1.0, 0)
    big = grid("Big", 4.0, 0, location=(3, 0, 0))
    bpy.ops.object.light_add(type="SUN")
    addon.output = "TEXTURE"
    addon.lightmap_sizing = "DENSITY"
    addon.lightmap_density = 16.0
    addon.quality = "PREVIEW"
    select_only(small, big)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    assert tuple(bpy.data.images["Small Radiosity"].size) == (16, 16)
    assert tuple(bpy.data.images["Big Radiosity"].size) == (64, 64)


def _state(obj):
    me = obj.data
    return ([u.name for u in me.uv_layers], me.uv_layers.active.name, sorted(i.name for i in bpy.data.images))


def test_cancel_leaves_no_image_and_no_uv_layer(addon):
    plane = grid("Plane", 1.0, 2, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    bpy.ops.object.light_add(type="SUN")
    addon.output = "BOTH"
    addon.lightmap_size = 16
    select_only(plane)
    before = _state(plane)
    job = prepare(bpy.context)
    assert UV_NAME in plane.data.uv_layers            # made on the main thread, before the worker
    with pytest.raises(Cancelled):
        job.run(progress=lambda fraction, message: fraction < 0.8)      # during the texels
    job.discard()
    assert _state(plane) == before and "Radiosity" not in plane.data.color_attributes
    worker = Worker(prepare(bpy.context))
    worker.cancel()
    worker.start().join(60)
    assert isinstance(worker.error, Cancelled)
    worker.job.discard()
    assert _state(plane) == before


def test_bad_input_is_reported(addon):
    me = bpy.data.meshes.new("Points")
    me.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [])
    points = bpy.data.objects.new("Points", me)
    bpy.context.collection.objects.link(points)
    plane = grid("Plane", 1.0, 1)
    bpy.ops.object.light_add(type="SUN")
    addon.output = "TEXTURE"
    select_only(points, plane)
    assert bpy.ops.radiosity.bake() == {"CANCELLED"}
    assert "'Points' has no faces" in addon.last_error
    assert UV_NAME not in plane.data.uv_layers
    select_only(plane)
    for size in (4, MAX_SIZE + 1):
        addon.lightmap_size = size
        assert bpy.ops.radiosity.bake() == {"CANCELLED"}
        assert "out of range" in addon.last_error and not bpy.data.images
    addon.lightmap_size = 4096
    addon.lightmap_samples = 4
    bpy.ops.object.duplicate()
    select_only(*[o for o in bpy.data.objects if o.type == "MESH" and o.data.polygons])
    assert bpy.ops.radiosity.bake() == {"CANCELLED"}
    assert "too large" in addon.last_error and UV_NAME not in plane.data.uv_layers


def test_undo_removes_image_and_uv_layer(addon):
    window = bpy.context.window_manager.windows[0]
    with bpy.context.temp_override(window=window, screen=window.screen):
        plane = grid("Plane", 1.0, 2, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
        bpy.ops.object.light_add(type="SUN")
        bpy.context.scene.radiosity.output = "TEXTURE"
        bpy.context.scene.radiosity.lightmap_size = 16
        bpy.context.scene.radiosity.quality = "PREVIEW"
        select_only(plane)
        bpy.ops.ed.undo_push(message="before bake")
        assert bpy.ops.radiosity.bake() == {"FINISHED"}
        bpy.ops.ed.undo_push(message="Bake Radiosity")
        assert "Plane Radiosity" in bpy.data.images
        assert UV_NAME in bpy.data.objects["Plane"].data.uv_layers
        assert bpy.ops.ed.undo() == {"FINISHED"}
        assert "Plane Radiosity" not in bpy.data.images
        assert UV_NAME not in bpy.data.objects["Plane"].data.uv_layers
        assert bpy.ops.ed.redo() == {"FINISHED"}
        assert "Plane Radiosity" in bpy.data.images


def _shadings():
    return [space.shading for area in bpy.context.screen.areas for space in area.spaces if space.type == "VIEW_3D"]


def test_viewport_shows_the_lightmap_and_clear_preview_restores(addon):
    """Solid viewports in Texture colour mode show the image: an unlinked Image Texture node of it is
    the active node of the object's material, the lightmap UV the active one. Renders are unchanged
    (the node is linked to nothing); Clear Preview gives back nodes, active node, active UV, shading."""
    plane = grid("Plane", 1.0, 2, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    bpy.ops.object.light_add(type="SUN")
    mat = plane.data.materials[0]
    tree = mat.node_tree
    tree.nodes.active = tree.nodes[0]
    for s in _shadings():
        s.type, s.color_type, s.light = "MATERIAL", "OBJECT", "MATCAP"
    nodes_before = sorted(n.name for n in tree.nodes)
    active_before = tree.nodes.active.name
    links_before = len(tree.links)
    addon.output = "TEXTURE"
    addon.lightmap_size = 16
    addon.quality = "PREVIEW"
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    assert all((s.type, s.color_type, s.light) == TEXTURE_SHADING for s in _shadings())
    node = tree.nodes.active
    assert node.type == "TEX_IMAGE" and node.image.name == "Plane Radiosity" and not node.outputs[0].is_linked
    assert plane.data.uv_layers.active.name == UV_NAME and len(tree.links) == links_before
    assert bpy.ops.radiosity.bake() == {"FINISHED"}               # a re-bake keeps what to restore
    assert bpy.ops.radiosity.clear_preview() == {"FINISHED"}
    assert sorted(n.name for n in tree.nodes) == nodes_before and tree.nodes.active.name == active_before
    assert plane.data.uv_layers.active.name == "UVMap" and not mat.keys() == ["radiosity_active_node"]
    assert all((s.type, s.color_type, s.light) == ("MATERIAL", "OBJECT", "MATCAP") for s in _shadings())


@pytest.mark.parametrize("form_factors", ["auto", "raycast"])
def test_texels_show_the_side_the_attribute_shows(addon, form_factors):
    """Two-sided, native (auto) or as duplicated faces (raycast): a plane lit from behind by a sun
    shows its front (dark) by default and its back (rho S / pi) with Object.radiosity_side BACK, in
    the image as in the attribute."""
    rho, S = 0.6, 2.0
    plane = grid("Plane", 1.0, 1, material=diffuse_material("grey", (rho, rho, rho)))
    bpy.ops.object.light_add(type="SUN", rotation=(math.pi, 0, 0))     # light travels +Z
    bpy.context.object.data.energy = S
    addon.output = "BOTH"
    addon.lightmap_size = 16
    addon.form_factors = form_factors
    addon.patch_size = 0.5
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    np.testing.assert_allclose(image_pixels("Plane Radiosity")[..., :3], 0.0, atol=1e-9)
    plane.radiosity_side = "BACK"
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    np.testing.assert_allclose(image_pixels("Plane Radiosity")[..., :3], rho * S / math.pi, rtol=1e-5)
    np.testing.assert_allclose(attribute(plane)[:, :3], rho * S / math.pi, rtol=1e-5)
