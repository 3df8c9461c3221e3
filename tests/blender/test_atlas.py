"""Lightmap atlas (scene.radiosity.lightmap_atlas): every selected mesh baked into the one image
"Radiosity Atlas". New RadiosityLightmap UV maps are packed together without overlaps between the
objects; texels against the point-lamp closed form and against per-object bakes of the same UVs;
user UV maps that overlap between objects are reported; Texel Density sizes the atlas from the total
area; preview, Clear Preview, re-bake, OpenEXR, pack, undo and cancel as for per-object images."""
import math

import bpy
import numpy as np
import pytest

from radiosity_addon.blender.job import prepare
from radiosity_addon.blender.output.lightmap import ATLAS_NAME, UV_NAME
from radiosity_addon.core import Cancelled
from radiosity_addon.core.outputs.texels import rasterize
from tests.support.blender import (BLACK, box_object, corner_positions, diffuse_material, grid, image_pixels,
                                   point_lamp, select_only, uv_coordinates)


def _texels(obj, W, samples=1):
    """core Texels of obj's RadiosityLightmap UV in a W x W image, sub-samples at world positions."""
    me = obj.data
    me.calc_loop_triangles()
    tri = np.empty(3 * len(me.loop_triangles), dtype=np.int64)
    me.loop_triangles.foreach_get("loops", tri)
    L = len(me.loops)
    return rasterize(uv_coordinates(obj, UV_NAME), corner_positions(obj), np.tile((0.0, 0.0, 1.0), (L, 1)), np.zeros(L, int),
                     tri.reshape(-1, 3), W, W, samples=samples)


def _coverage(obj, W):
    """(W*W,) bool: texels obj's RadiosityLightmap islands overlap by a positive area."""
    tx = _texels(obj, W)
    cov = np.zeros(W * W, bool)
    cov[tx.texel] = True
    return cov


def _bake_job():
    """prepare -> run -> finish as the operator does; returns the job (its warnings)."""
    job = prepare(bpy.context)
    job.run()
    job.finish(bpy.context)
    return job


def _fituv_coordinates(obj, u0, u1):
    """RadiosityLightmap = a copy of the active UV map fitted to u0 <= u <= u1, 0 <= v <= 1."""
    layer = obj.data.uv_layers.new(name=UV_NAME)
    uv = uv_coordinates(obj, UV_NAME)
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    uv = (uv - lo) / (hi - lo) * (u1 - u0, 1.0) + (u0, 0.0)
    layer.data.foreach_set("uv", uv.ravel())


def test_new_uv_maps_are_packed_into_one_atlas_against_closed_form(addon):
    """A plane (one quad) under a point lamp and a black box beside it, neither with a lightmap UV:
    one image 'Radiosity Atlas' (no per-object image), Lightmap Pack lays both out together with
    no texel covered by both; every plane texel inside its island reads the closed form
    rho P cos / (4 pi d^2) / pi at its sub-samples (1%); the box's texels stay black (no plane light
    written over them). The preview shows the atlas on both; a re-bake replaces it in place and
    keeps the UVs; Clear Preview gives back the active UV maps and nodes; the user's UVs unchanged."""
    rho, P, h, W = 0.6, 150.0, 1.0, 64
    floor = grid("Floor", 2.0, 0, material=diffuse_material("floor", (rho, rho, rho)))
    box = box_object("Box", (1.3, -0.2, 0.0), (1.7, 0.2, 0.4), BLACK)
    lamp = point_lamp((0.3, -0.2, h), P)
    user = {o.name: uv_coordinates(o, "UVMap") for o in (floor, box)}
    addon.output = "TEXTURE"
    addon.lightmap_atlas = True
    addon.lightmap_size = W
    addon.patch_size = 0.5
    select_only(floor, box)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    assert [im.name for im in bpy.data.images] == [ATLAS_NAME]
    atlas = bpy.data.images[ATLAS_NAME]
    assert tuple(atlas.size) == (W, W) and atlas.is_float and atlas.packed_file is not None
    for o in (floor, box):
        assert [u.name for u in o.data.uv_layers] == ["UVMap", UV_NAME]
        np.testing.assert_array_equal(uv_coordinates(o, "UVMap"), user[o.name])
    cov_floor, cov_box = _coverage(floor, W), _coverage(box, W)
    assert cov_floor.sum() > 1000 and cov_box.sum() > 50
    assert not (cov_floor & cov_box).any()
    px = image_pixels(ATLAS_NAME).reshape(W * W, 4)
    assert np.isfinite(px).all()
    tx = _texels(floor, W, samples=2)
    inner = tx.inside.all(axis=1) & (tx.coverage > 1 - 1e-9)
    assert inner.sum() > 1000
    d = tx.points[inner] - np.array(lamp.location)
    r = np.linalg.norm(d, axis=-1)
    expected = (rho * P * h / (4 * math.pi * r ** 3) / math.pi).mean(axis=1)
    np.testing.assert_allclose(px[tx.texel[inner], 0], expected, rtol=0.01)
    assert np.abs(px[cov_box, :3]).max() < 1e-6 * expected.max()
    # the preview: both objects' materials show the atlas on the lightmap UV
    for o in (floor, box):
        node = o.data.materials[0].node_tree.nodes.active
        assert node.type == "TEX_IMAGE" and node.image == atlas
        assert o.data.uv_layers.active.name == UV_NAME
    lm = {o.name: uv_coordinates(o, UV_NAME) for o in (floor, box)}
    pointer = atlas.as_pointer()
    assert bpy.ops.radiosity.bake() == {"FINISHED"}               # re-bake: the same image, the same UVs
    assert [im.name for im in bpy.data.images] == [ATLAS_NAME]
    assert bpy.data.images[ATLAS_NAME].as_pointer() == pointer
    for o in (floor, box):
        np.testing.assert_array_equal(uv_coordinates(o, UV_NAME), lm[o.name])
    np.testing.assert_allclose(image_pixels(ATLAS_NAME).reshape(W * W, 4), px, rtol=1e-6, atol=1e-12)
    assert bpy.ops.radiosity.clear_preview() == {"FINISHED"}
    for o in (floor, box):
        tree = o.data.materials[0].node_tree
        assert o.data.uv_layers.active.name == "UVMap" and all(n.type != "TEX_IMAGE" for n in tree.nodes)


def test_atlas_texels_equal_per_object_bakes_on_the_same_uvs(addon):
    """User UV maps laid out for an atlas: a plane on the left half, a grey box standing on its right
    edge (it shadows and lights the plane) on the right half, the two islands touching at u = 1/2,
    so that the plane's texels under the box (all their sub-samples inside it: dark) border the
    box's island. Over each object's islands the atlas holds, texel for texel, what the per-object
    bakes of the same UVs hold (1e-4): nothing of the box's light in the plane's texels, no warning."""
    W = 32
    floor = grid("Floor", 2.0, 1, material=diffuse_material("floor", (0.6, 0.6, 0.6)))
    box = box_object("Box", (0.6, -0.05, -0.2), (1.0, 0.55, 0.5), (0.8, 0.3, 0.2))
    point_lamp((0.0, -0.4, 1.5), 200.0)
    _fituv_coordinates(floor, 0.0, 0.5)
    _fituv_coordinates(box, 0.5, 1.0)
    addon.output = "TEXTURE"
    addon.lightmap_size = W
    addon.patch_size = 0.25
    addon.two_sided = False              # (points inside the box then see its backs: enclosed, dark)
    addon.show_in_viewport = False
    select_only(floor, box)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    own = {o.name: image_pixels(f"{o.name} Radiosity").reshape(W * W, 4) for o in (floor, box)}
    addon.lightmap_atlas = True
    job = _bake_job()
    assert job.warnings == []
    px = image_pixels(ATLAS_NAME).reshape(W * W, 4)
    cov = {o.name: _coverage(o, W) for o in (floor, box)}
    assert not (cov["Floor"] & cov["Box"]).any() and cov["Floor"].sum() > 300 and cov["Box"].sum() > 100
    # the plane's texels in column 15 (0.875 < x < 1) under the box (0 < y < 0.5: rows 16 to 23) lie
    # beside box texels
    np.testing.assert_array_equal(np.flatnonzero(cov["Box"].reshape(W, W)[:, 16]), np.arange(16, 24))
    for name, c in cov.items():
        assert own[name][c, :3].max() > 0.05
        np.testing.assert_allclose(px[c], own[name][c], rtol=1e-4, atol=1e-7)


def test_overlapping_user_uv_maps_and_linked_duplicates_are_reported(addon):
    """Two planes whose own RadiosityLightmap UVs both fill the square: the atlas bake finishes with
    a warning naming both (their texels show one of them, the first's), a linked duplicate is
    reported as sharing its mesh; a selection where only some meshes have the UV map is refused
    before baking (a new layout would overlap theirs)."""
    S = 2.0
    dark = grid("Dark", 1.0, 0, material=diffuse_material("dark", (0.2, 0.2, 0.2)))
    light = grid("Light", 1.0, 0, location=(2, 0, 0), material=diffuse_material("light", (0.8, 0.8, 0.8)))
    for o in (dark, light):
        o.data.uv_layers.new(name=UV_NAME)
    twin = bpy.data.objects.new("Twin", dark.data)
    twin.location = (-2, 0, 0)
    bpy.context.collection.objects.link(twin)
    bare = grid("Bare", 1.0, 0, location=(0, 2, 0))
    bpy.ops.object.light_add(type="SUN")
    bpy.context.object.data.energy = S
    addon.output = "TEXTURE"
    addon.lightmap_atlas = True
    addon.lightmap_size = 16
    addon.quality = "PREVIEW"
    select_only(dark, light, bare)
    assert bpy.ops.radiosity.bake() == {"CANCELLED"}
    assert addon.last_error.startswith("Atlas:") and "'Bare'" in addon.last_error
    assert UV_NAME not in bare.data.uv_layers and not bpy.data.images
    select_only(dark, light, twin)
    job = _bake_job()
    first = job.lightmaps[0].name
    clash = [w for w in job.warnings if "overlap" in w]
    assert len(clash) == 1 and "'Dark'" in clash[0] and "'Light'" in clash[0] and "256 texel(s)" in clash[0]
    assert any(w.startswith("'Twin' shares its mesh with 'Dark'") for w in job.warnings)
    rho = {"Dark": 0.2, "Light": 0.8}[first]
    np.testing.assert_allclose(image_pixels(ATLAS_NAME)[..., :3], rho * S / math.pi, rtol=1e-5)


def test_density_sizes_the_atlas_from_the_total_area(addon):
    """Texel Density: sqrt(1 m^2 + 4 m^2) x 16 = 35.8 -> 36 pixels, one image for both."""
    small = grid("Small", 1.0, 0)
    big = grid("Big", 2.0, 0, location=(3, 0, 0))
    bpy.ops.object.light_add(type="SUN")
    addon.output = "TEXTURE"
    addon.lightmap_atlas = True
    addon.lightmap_sizing = "DENSITY"
    addon.lightmap_density = 16.0
    addon.quality = "PREVIEW"
    select_only(small, big)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    assert [im.name for im in bpy.data.images] == [ATLAS_NAME]
    assert tuple(bpy.data.images[ATLAS_NAME].size) == (36, 36)
    assert not (_coverage(small, 36) & _coverage(big, 36)).any()


def test_atlas_exr_undo_and_cancel(addon, tmp_path):
    """The atlas saves as 'Radiosity_Atlas.exr' (reloads bit-exact at 32 bits); undo removes it and
    both new UV maps; a cancelled atlas bake leaves neither image nor UV map."""
    window = bpy.context.window_manager.windows[0]
    with bpy.context.temp_override(window=window, screen=window.screen):
        a = grid("A", 1.0, 1, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
        b = grid("B", 1.0, 1, location=(2, 0, 0), material=diffuse_material("grey", (0.5, 0.5, 0.5)))
        bpy.ops.object.light_add(type="SUN", rotation=(0.3, 0.1, 0))
        rs = bpy.context.scene.radiosity
        rs.output = "TEXTURE"
        rs.lightmap_atlas = True
        rs.lightmap_size = 16
        rs.quality = "PREVIEW"
        select_only(a, b)
        job = prepare(bpy.context)
        assert all(UV_NAME in o.data.uv_layers for o in (a, b))
        with pytest.raises(Cancelled):
            job.run(progress=lambda fraction, message: fraction < 0.6)
        job.discard()
        assert not bpy.data.images and all(UV_NAME not in o.data.uv_layers for o in (a, b))
        rs.lightmap_save = True
        rs.lightmap_directory = str(tmp_path)
        bpy.ops.ed.undo_push(message="before bake")
        assert bpy.ops.radiosity.bake() == {"FINISHED"}
        bpy.ops.ed.undo_push(message="Bake Radiosity")
        path = tmp_path / "Radiosity_Atlas.exr"
        assert path.exists()
        loaded = bpy.data.images.load(str(path), check_existing=False)
        np.testing.assert_array_equal(image_pixels(loaded.name), image_pixels(ATLAS_NAME))
        bpy.data.images.remove(loaded)
        assert bpy.data.images[ATLAS_NAME].packed_file is not None
        assert bpy.ops.ed.undo() == {"FINISHED"}
        assert ATLAS_NAME not in bpy.data.images
        assert all(UV_NAME not in bpy.data.objects[n].data.uv_layers for n in ("A", "B"))
