"""extract(): every visible mesh (objects and instances), lamp and the world of a Blender scene ->
the core Scene, as an Extracted; ExtractError for scenes that cannot be baked."""
import numpy as np

from ...core import Scene
from .lights import convert_light, world_sky
from .meshes import Extracted, _Builder
from .origins import map_corners


class ExtractError(Exception):
    """The Blender scene cannot be baked; the message is for the user."""


def extract(context, targets, two_sided=True, depsgraph=None, duplicate_sides=False):
    """Build the core Scene from every visible mesh (objects and their instances, e.g. collection or
    geometry-nodes instances), lamp and the world of `context.scene`.

    targets: original mesh objects to write later (they must be visible). duplicate_sides: pass a
    two-sided bake's faces twice (for the pairwise form factors) instead of marking them two-sided.
    Raises ExtractError."""
    depsgraph = depsgraph or context.evaluated_depsgraph_get()
    view_layer = context.view_layer
    notes = set()
    reports = []
    meshes = [o for o in context.scene.objects if o.type == "MESH" and o.visible_get(view_layer=view_layer)]
    hidden = [o.name for o in targets if o not in meshes]
    if hidden:
        raise ExtractError(f"selected mesh(es) not visible: {', '.join(hidden)}")
    b = _Builder(two_sided, notes, reports, duplicate_sides)
    for obj in meshes:
        b.add(obj, obj.name, obj.evaluated_get(depsgraph), obj.matrix_world)
    n_instances = 0
    for inst in depsgraph.object_instances:      # instances are valid only during this iteration
        if (inst.is_instance and inst.object.type == "MESH" and inst.parent is not None
                and inst.parent.original.visible_get(view_layer=view_layer)):
            b.add(None, f"{inst.parent.name} instance", inst.object, inst.matrix_world.copy())
            n_instances += 1
    if n_instances:
        reports.append(f"{n_instances} instance(s) take part in the transport (they are not written)")
    if not b.faces:
        raise ExtractError("no visible mesh faces to bake")
    # meshes whose modifiers change the topology: their corners on the evaluated surface, as Blender bakes
    modified = [p for p in b.parts if p.obj is not None and p.obj in targets and not p.matches_original]
    if modified:
        map_corners(modified, depsgraph, reports, faces_known=not (two_sided and duplicate_sides))
    lights = []
    for obj in context.scene.objects:
        if obj.type == "LIGHT" and obj.visible_get(view_layer=view_layer):
            light = convert_light(obj, notes)
            if light is not None and light.is_nonzero():
                lights.append(light)
    sky = world_sky(context.scene.world, notes)
    if sky is not None:
        lights.append(sky)
    native = two_sided and not duplicate_sides
    scene = Scene(np.concatenate(b.verts), b.faces, np.concatenate(b.rho), np.concatenate(b.emit), lights,
                  two_sided=native, back_reflectance=np.concatenate(b.rho_back) if native else None,
                  back_emission=np.concatenate(b.emit_back) if native else None)
    reports.extend(sorted(notes))
    target_parts = [p for p in b.parts if p.obj is not None and p.obj in targets]
    return Extracted(scene, b.parts, target_parts, np.concatenate(b.face_poly), np.concatenate(b.face_side),
                     two_sided, b.one_sided_area, reports)
