"""Operator behaviour: reports for bad scenes, cancel, re-bake, save/reload, modifiers, materials."""
import math
import threading

import bpy
import numpy as np
import pytest

from radiosity_addon.blender.extract.materials import principled_diffuse
from radiosity_addon.blender.job import BakeError, Worker, prepare
from radiosity_addon.blender.output.preview import ProgressPreview
from radiosity_addon.core import Cancelled
from tests.support.blender import attribute, corner_positions, diffuse_material, grid, new_material, select_only


def _sun(strength=2.0):
    bpy.ops.object.light_add(type="SUN")
    bpy.context.object.data.energy = strength
    return bpy.context.object


def _lit_plane(rho=0.5):
    plane = grid("Plane", 1.0, 2, material=diffuse_material("grey", (rho, rho, rho)))
    _sun(2.0)
    select_only(plane)
    return plane


def _attr_names(obj):
    return sorted(a.name for a in obj.data.attributes)


def test_nothing_selected_reports(addon):
    plane = _lit_plane()
    select_only()
    assert bpy.ops.radiosity.bake() == {"CANCELLED"}
    with pytest.raises(BakeError, match="Nothing selected"):
        prepare(bpy.context)
    assert "Radiosity" not in plane.data.color_attributes


def test_non_mesh_selection_reports(addon):
    _lit_plane()
    bpy.ops.object.empty_add()
    select_only(bpy.context.object)
    assert bpy.ops.radiosity.bake() == {"CANCELLED"}
    with pytest.raises(BakeError, match="No mesh in the selection"):
        prepare(bpy.context)


def test_no_light_reports(addon):
    plane = grid("Plane", 1.0, 1, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"CANCELLED"}
    with pytest.raises(BakeError, match="No light"):
        prepare(bpy.context)
    assert "Radiosity" not in plane.data.color_attributes


def test_scene_too_large_reports(addon):
    plane = _lit_plane()
    addon.patch_size = 1e-4                   # 10^8 patches: refused before allocating
    assert bpy.ops.radiosity.bake() == {"CANCELLED"}
    with pytest.raises(BakeError, match="too large"):
        prepare(bpy.context).run()
    assert "Radiosity" not in plane.data.color_attributes


def test_degenerate_faces_are_skipped(addon):
    rho, S = 0.5, 2.0
    me = bpy.data.meshes.new("bad")
    verts = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (2.5, 0, 0), (3, 0, 0)]
    me.from_pydata(verts, [], [(0, 1, 2, 3), (4, 5, 6)])     # the triangle is collinear: zero area
    me.materials.append(diffuse_material("grey", (rho, rho, rho)))
    obj = bpy.data.objects.new("Bad", me)
    bpy.context.collection.objects.link(obj)
    _sun(S)
    select_only(obj)
    job = prepare(bpy.context)
    assert any("degenerate" in r for r in job.extracted.reports)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    np.testing.assert_allclose(attribute(obj)[:4, :3], rho * S / math.pi, rtol=1e-6)


def test_cancel_leaves_mesh_unchanged(addon):
    plane = _lit_plane()
    before = _attr_names(plane)
    job = prepare(bpy.context)
    with pytest.raises(Cancelled):
        job.run(progress=lambda fraction, message: fraction < 0.5)
    assert _attr_names(plane) == before
    assert bpy.context.view_layer.material_override is None


def test_worker_thread_cancel_and_finish(addon):
    """The interactive path: the bake runs in a worker thread; cancel() stops it with Cancelled and
    nothing is written; an uncancelled worker's job then writes the same values as the operator."""
    plane = _lit_plane()
    before = _attr_names(plane)
    worker = Worker(prepare(bpy.context))
    worker.cancel()
    worker.start().join(60)
    assert not worker.alive and isinstance(worker.error, Cancelled)
    assert _attr_names(plane) == before
    worker = Worker(prepare(bpy.context)).start()
    worker.join(60)
    assert worker.error is None and worker.fraction == 1.0
    worker.job.finish(bpy.context)
    threaded = attribute(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    np.testing.assert_array_equal(attribute(plane), threaded)


def test_progressive_preview_with_the_shooting_solver(addon):
    """Interactive southwell bakes show partial radiosity in a temporary attribute while the worker
    runs (as the modal operator's timer does); it grows towards the result and is removed at the end,
    with the previously active attribute restored. A wall beside the plane, lit only by the plane,
    sends light back, so the frames differ; the worker waits until each one is drawn (on its own the
    job keeps at most four a second, and this small bake can end before a second one), so the growth
    is checked over many frames, and every partial solution's power against the result's."""
    plane = _lit_plane()
    grid("Wall", 1.0, 2, location=(0.5, 0.0, 0.5), rotation=(0.0, -math.pi / 2, 0.0),
         material=diffuse_material("white", (0.8, 0.8, 0.8)))                    # faces -x, the plane
    select_only(plane)
    plane.data.color_attributes.new("Mine", "FLOAT_COLOR", "CORNER")
    plane.data.color_attributes.active_color_name = "Mine"
    addon.solver = "southwell"
    addon.tolerance = 1e-7
    job = prepare(bpy.context)
    preview = ProgressPreview(bpy.context, job)
    drawn, keep, partials = threading.Event(), job._capture, []

    def capture(radiosity, patches):         # worker thread: every partial solution, each once drawn
        job._partial_time = -math.inf
        keep(radiosity, patches)
        partials.append(job.partial[0])
        drawn.wait(30)
        drawn.clear()
    job._capture = capture
    worker = Worker(job).start()
    frames = []
    while True:
        alive = worker.alive
        if preview.update(bpy.context):
            frames.append(attribute(plane, "Radiosity_progress")[:, :3].sum())
            assert plane.data.color_attributes.active_color_name == "Radiosity_progress"
            drawn.set()
        if not alive:
            break
        worker.join(0.02)
    assert worker.error is None and len(frames) >= 3 and len(frames) == len(partials)
    assert frames[-1] > frames[0] * 1.01                              # the wall's light comes back
    assert all(b >= a for a, b in zip(frames, frames[1:]))          # shooting only adds light
    preview.discard()
    assert "Radiosity_progress" not in plane.data.color_attributes
    assert plane.data.color_attributes.active_color_name == "Mine"
    job.finish(bpy.context)
    # towards the result, from below (in the solve's patches: the attribute's corners are gathered)
    area = job.result.patch_area
    power = [float(B.sum(axis=1) @ area) for B in partials]
    final = float(job.result.radiosity.sum(axis=1) @ area)
    assert all(p <= final * (1 + 1e-6) for p in power) and power[-1] == pytest.approx(final, rel=1e-6)
    assert power[0] < 0.99 * final


def test_rebake_is_idempotent_and_non_destructive(addon):
    plane = _lit_plane()
    co = [tuple(v.co) for v in plane.data.vertices]
    mats = [m.name for m in plane.data.materials]
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    first, names = attribute(plane), _attr_names(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    np.testing.assert_array_equal(attribute(plane), first)
    assert _attr_names(plane) == names
    assert [tuple(v.co) for v in plane.data.vertices] == co
    assert [m.name for m in plane.data.materials] == mats


def test_save_and_reload_keeps_attribute(addon, tmp_path):
    plane = _lit_plane()
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    values = attribute(plane)
    path = str(tmp_path / "baked.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    np.testing.assert_array_equal(attribute(bpy.data.objects["Plane"]), values)
    assert bpy.context.scene.radiosity.last_patches > 0


def test_only_selected_meshes_are_written_but_all_cast_shadows(addon):
    """A blocker square between the sun and the plane shadows it without being written."""
    plane = grid("Plane", 2.0, 9, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    blocker = grid("Blocker", 0.5, 0, location=(0, 0, 0.5), material=diffuse_material("black", (0, 0, 0)))
    _sun(2.0)
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    assert "Radiosity" not in blocker.data.color_attributes
    L = attribute(plane)[:, 0]
    x = corner_positions(plane)
    assert L[(np.abs(x[:, :2]) < 0.1).all(axis=1)].max() < 1e-6          # in the shadow
    np.testing.assert_allclose(L[(np.abs(x[:, :2]) > 0.6).any(axis=1)], 0.5 * 2 / math.pi, rtol=1e-6)


def test_modifier_and_material_conversions(addon):
    """Evaluated mesh (array modifier), Principled Base Color, image texture at the corners, Emission."""
    plane = grid("Plane", 1.0, 1)
    mat = new_material("principled")
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    img = bpy.data.images.new("tex", 4, 4, float_buffer=True)
    px = np.zeros((16, 4), dtype=np.float32)
    px[:, 3] = 1
    rows = np.arange(16) // 4
    px[rows % 2 == 0, :3] = (0.2, 0.4, 0.6)     # texel rows alternate, so each of the 2 x 2 faces
    px[rows % 2 == 1, :3] = (0.4, 0.6, 0.8)     # covers both colours: its mean is (0.3, 0.5, 0.7)
    img.pixels.foreach_set(px.ravel())
    tex = mat.node_tree.nodes.new("ShaderNodeTexImage")
    tex.image = img
    mat.node_tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    plane.data.materials.append(mat)
    mod = plane.modifiers.new("array", "ARRAY")
    mod.count = 2                              # changes topology: mapped back by nearest patch
    _sun(2.0)
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    # every corner reads the texture at its UV (a texel border: Linear blends the two rows to their
    # mean), times the share of the Principled BSDF's specular coat leaves (defaults: 0.963)
    share = principled_diffuse(bsdf.inputs["Roughness"].default_value, bsdf.inputs["IOR"].default_value,
                               bsdf.inputs["Specular IOR Level"].default_value)
    np.testing.assert_allclose(attribute(plane)[:, :3].mean(axis=0),
                               np.array([0.3, 0.5, 0.7]) * share * 2 / math.pi, rtol=1e-5)


def test_undo_restores_the_mesh(addon):
    """Undo after a bake brings back the mesh without attributes and without the preview. Headless
    bpy has no event loop, so the undo step Blender pushes after an UNDO operator is pushed here."""
    window = bpy.context.window_manager.windows[0]
    with bpy.context.temp_override(window=window, screen=window.screen):
        plane = _lit_plane()
        before = _attr_names(plane)
        bpy.ops.ed.undo_push(message="before bake")
        assert bpy.ops.radiosity.bake() == {"FINISHED"}
        bpy.ops.ed.undo_push(message="Bake Radiosity")
        assert "Radiosity" in bpy.data.objects["Plane"].data.color_attributes
        assert bpy.ops.ed.undo() == {"FINISHED"}
        assert _attr_names(bpy.data.objects["Plane"]) == before
        assert bpy.context.view_layer.material_override is None
        assert bpy.ops.ed.redo() == {"FINISHED"}
        assert "Radiosity" in bpy.data.objects["Plane"].data.color_attributes


def test_huge_scene_refused_before_converting(addon):
    """With pairwise form factors every face is a patch: 1M faces cannot have a dense matrix, and
    that is said before the scene is converted. (Clustered patches follow the extent instead.)"""
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=1000, y_subdivisions=1000, size=10)   # ~1M faces
    _sun(1.0)
    select_only(bpy.data.objects["Grid"])
    addon.form_factors = "raycast"
    with pytest.raises(BakeError, match="too large"):
        prepare(bpy.context)
    assert bpy.ops.radiosity.bake() == {"CANCELLED"}


def test_collection_instance_casts_shadow(addon):
    """A collection instance of a blocker square shadows the plane like the real object would."""
    plane = grid("Plane", 2.0, 9, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    coll = bpy.data.collections.new("Props")
    blocker = grid("Blocker", 0.5, 0, material=diffuse_material("black", (0, 0, 0)))
    for c in blocker.users_collection:
        c.objects.unlink(blocker)
    coll.objects.link(blocker)                # not in the scene itself: only through the instance
    inst = bpy.data.objects.new("PropsInstance", None)
    inst.instance_type = "COLLECTION"
    inst.instance_collection = coll
    inst.location = (0, 0, 0.5)
    bpy.context.collection.objects.link(inst)
    _sun(2.0)
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    x = corner_positions(plane)
    L = attribute(plane)[:, 0]
    assert L[(np.abs(x[:, :2]) < 0.1).all(axis=1)].max() < 1e-6
    np.testing.assert_allclose(L[(np.abs(x[:, :2]) > 0.6).any(axis=1)], 0.5 * 2 / math.pi, rtol=1e-6)


def test_material_without_nodes_uses_viewport_colour(addon):
    """Blender 5 materials always have a node tree (use_nodes is a no-op); one without an output node
    falls back to the viewport colour material.diffuse_color."""
    mat = bpy.data.materials.new("flat")
    if mat.node_tree is not None:          # Blender 4.2 materials start without nodes
        mat.node_tree.nodes.clear()
    mat.diffuse_color = (0.25, 0.5, 0.75, 1.0)
    plane = grid("Plane", 1.0, 1, material=mat)
    _sun(2.0)
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    L = attribute(plane)[:, :3]
    np.testing.assert_allclose(L, np.broadcast_to(np.array([0.25, 0.5, 0.75]) * 2 / math.pi, L.shape), rtol=1e-6)


def test_edit_mode_reports(addon):
    plane = _lit_plane()
    bpy.ops.object.mode_set(mode="EDIT")
    assert bpy.ops.radiosity.bake() == {"CANCELLED"}
    assert "Object Mode" in addon.last_error
    bpy.ops.object.mode_set(mode="OBJECT")
    assert bpy.ops.radiosity.bake() == {"FINISHED"} and addon.last_error == ""
    assert "Radiosity" in plane.data.color_attributes


def test_coarse_faces_are_reported(addon):
    plane = grid("Plane", 1.0, 0, material=diffuse_material("grey", (0.5, 0.5, 0.5)))    # one quad
    _sun(2.0)
    select_only(plane)
    addon.patch_size = 0.1                    # 100 patches on that one face
    job = prepare(bpy.context)
    job.run()
    job.finish(bpy.context)
    assert job.detail_report and job.detail_report.startswith("Large faces on 'Plane' (1)")
    assert "subdivide" in job.detail_report
    addon.patch_size = 2.0
    job = prepare(bpy.context)
    job.run()
    job.finish(bpy.context)
    assert job.detail_report is None


def test_attribute_name_taken_by_other_data_reports(addon):
    plane = _lit_plane()
    addon.attribute_name = "position"
    assert bpy.ops.radiosity.bake() == {"CANCELLED"}
    assert "position" in addon.last_error and "non-colour" in addon.last_error
    addon.attribute_name = "GI"
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    assert plane.data.color_attributes.active_color_name == "GI"
    assert {"GI", "GI_front", "GI_back"} <= set(plane.data.color_attributes.keys())


def test_subdivision_surface_modifier(addon):
    """Subsurf changes the topology: the evaluated (subdivided) surface is baked and each original
    corner takes its nearest patch; a flat sunlit grid stays uniform."""
    rho, S = 0.5, 2.0
    plane = grid("Plane", 1.0, 2, material=diffuse_material("grey", (rho, rho, rho)))
    plane.modifiers.new("subsurf", "SUBSURF").levels = 2
    _sun(S)
    select_only(plane)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    L = attribute(plane)
    assert len(L) == len(plane.data.loops)
    np.testing.assert_allclose(L[:, :3], rho * S / math.pi, rtol=1e-6)
