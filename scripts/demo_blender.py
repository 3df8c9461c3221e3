"""Demo: the Cornell box built in Blender, baked with the add-on's operator, rendered with Cycles.

    python scripts/demo_blender.py [--out DIR] [--patch-size METRES] [--samples N]

Writes DIR/cornell_blender.png (256 x 256, the preview material: Emission of the baked attribute)
and DIR/cornell_blender.blend, and prints each surface's mean radiance next to the Cycles reference
of docs/references.md.
"""
import argparse
import os
import sys
import time
import warnings

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

import bpy  # noqa: E402
import bmesh  # noqa: E402  (importable only after bpy)
import numpy as np  # noqa: E402

import radiosity_addon  # noqa: E402
from tests.support.scenes import cornell_box  # noqa: E402

#: Cycles reference means (W m^-2 sr^-1), docs/references.md; ceiling without the light, floor: all of it
REFERENCE = {"back": (0.499, 0.480, 0.414), "red": (0.413, 0.039, 0.028), "green": (0.103, 0.322, 0.059),
             "ceiling": (0.300, 0.266, 0.207), "floor": (0.401, 0.391, 0.338)}
Y_UP_TO_Z_UP = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=np.float64)   # rotation: keeps CCW


def _grid_quad(corners, step):
    """Split a planar quad (4,3) into an m x n grid of quads no longer than `step` metres per edge."""
    c = np.asarray(corners)
    m = max(1, int(np.ceil(max(np.linalg.norm(c[1] - c[0]), np.linalg.norm(c[2] - c[3])) / step)))
    n = max(1, int(np.ceil(max(np.linalg.norm(c[3] - c[0]), np.linalg.norm(c[2] - c[1])) / step)))
    u, v = np.meshgrid(np.linspace(0, 1, m + 1), np.linspace(0, 1, n + 1), indexing="ij")
    u, v = u[..., None], v[..., None]
    pts = (1 - u) * (1 - v) * c[0] + u * (1 - v) * c[1] + u * v * c[2] + (1 - u) * v * c[3]
    idx = np.arange((m + 1) * (n + 1)).reshape(m + 1, n + 1)
    quads = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], axis=-1).reshape(-1, 4)
    return pts.reshape(-1, 3), quads


def _grid_triangle(corners, step):
    """Split a triangle (3,3) into m^2 triangles, m from its longest edge (so two triangles sharing
    their longest edge get matching points along it)."""
    c = np.asarray(corners)
    m = max(1, int(np.ceil(max(np.linalg.norm(c[k] - c[k - 1]) for k in range(3)) / step)))
    ij = [(i, j) for i in range(m + 1) for j in range(m + 1 - i)]
    index = {key: k for k, key in enumerate(ij)}
    pts = np.array([c[0] + i / m * (c[1] - c[0]) + j / m * (c[2] - c[0]) for i, j in ij])
    tris = [(index[i, j], index[i + 1, j], index[i, j + 1]) for i, j in ij if i + j < m]
    tris += [(index[i + 1, j], index[i + 1, j + 1], index[i, j + 1]) for i, j in ij if i + j < m - 1]
    return pts, np.array(tris)


def _material(name, rho, radiance):
    mat = bpy.data.materials.new(name)
    tree = mat.node_tree
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    if radiance > 0:
        node = tree.nodes.new("ShaderNodeEmission")
        node.inputs["Strength"].default_value = radiance
        tree.links.new(node.outputs["Emission"], out.inputs["Surface"])
    else:
        node = tree.nodes.new("ShaderNodeBsdfDiffuse")
        node.inputs["Color"].default_value = (*rho, 1.0)
        tree.links.new(node.outputs["BSDF"], out.inputs["Surface"])
    return mat


def build_cornell(step):
    """One mesh object per surface group, faces gridded to `step` metres (the attribute's detail).
    Returns the objects by group name and the blocks' (4,2) floor footprints."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")        # the data's slightly bent red wall is split: expected
        scene, groups = cornell_box()
    objects = {}
    for name, faces in groups.items():
        verts, quads = [], []
        for f in faces:
            corners = scene.vertices[scene.faces[f]] @ Y_UP_TO_Z_UP.T
            pts, q = (_grid_quad if len(corners) == 4 else _grid_triangle)(corners, step)
            quads.extend((np.asarray(q) + sum(len(v) for v in verts)).tolist())
            verts.append(pts)
        me = bpy.data.meshes.new(name)
        me.from_pydata(np.concatenate(verts).tolist(), [], quads)
        bm = bmesh.new()                          # weld the pieces (ceiling strips, the wall's triangles)
        bm.from_mesh(me)
        bmesh.ops.remove_doubles(bm, verts=bm.verts, dist=1e-6)
        bm.to_mesh(me)
        bm.free()
        f0 = faces[0]
        radiance = scene.emission[f0, 0] / np.pi
        me.materials.append(_material(name, tuple(scene.reflectance[f0]), radiance))
        obj = bpy.data.objects.new(name, me)
        bpy.context.collection.objects.link(obj)
        objects[name] = obj
    # the blocks' top faces (first of each group) seen from above: the floor hidden under them
    footprints = [(scene.vertices[scene.faces[groups[b][0]]] @ Y_UP_TO_Z_UP.T)[:, :2]
                  for b in ("short_block", "tall_block")]
    return objects, footprints


def _inside(points, polygon):
    """(N,) points (x, y) inside a convex polygon (k, 2) of either orientation."""
    d = np.roll(polygon, -1, axis=0) - polygon
    cross = d[None, :, 0] * (points[:, None, 1] - polygon[None, :, 1]) - \
        d[None, :, 1] * (points[:, None, 0] - polygon[None, :, 0])
    return (cross > 0).all(axis=1) | (cross < 0).all(axis=1)


def surface_mean(obj, name="Radiosity", exclude=()):
    """Area-weighted mean of the attribute (corner means per face) in W m^-2 sr^-1; faces whose centre
    lies inside one of the `exclude` footprints (k,2 in x, y) are left out."""
    me = obj.data
    a = me.color_attributes[name]
    v = np.empty(len(a.data) * 4, dtype=np.float32)
    a.data.foreach_get("color", v)
    v = v.reshape(-1, 4)[:, :3]
    n = len(me.polygons)
    total, area = np.empty(n, dtype=np.int64), np.empty(n)
    me.polygons.foreach_get("loop_total", total)
    me.polygons.foreach_get("area", area)
    poly = np.repeat(np.arange(n), total)
    per_face = np.stack([np.bincount(poly, weights=v[:, k]) for k in range(3)], 1) / total[:, None]
    centre = np.empty(n * 3)
    me.polygons.foreach_get("center", centre)
    centre = centre.reshape(-1, 3) @ np.array(obj.matrix_world)[:3, :3].T
    for footprint in exclude:
        area = np.where(_inside(centre[:, :2], footprint), 0.0, area)
    return (per_face * area[:, None]).sum(axis=0) / area.sum()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default: out)")
    ap.add_argument("--patch-size", type=float, default=0.04, help="patch edge and mesh grid in metres (0.04)")
    ap.add_argument("--samples", type=int, default=16, help="Cycles samples of the preview render (16)")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    radiosity_addon.register()
    objects, blocks = build_cornell(args.patch_size)
    rs = bpy.context.scene.radiosity
    rs.quality = "CUSTOM"
    rs.patch_size = args.patch_size * 1.01      # one patch per grid face
    rs.tolerance = 1e-5
    rs.two_sided = False                        # the box's faces all face the inside: 4x cheaper
    for obj in objects.values():
        obj.select_set(True)
    t = time.perf_counter()
    if bpy.ops.radiosity.bake() != {"FINISHED"}:
        print(f"demo: bake failed: {rs.last_error}", file=sys.stderr)
        return 1
    print(f"demo: {rs.last_summary} (operator total {time.perf_counter() - t:.1f} s)")
    print("mean radiance per surface (W m^-2 sr^-1): radiosity | Cycles reference (docs/references.md; floor: "
          "the part not under the blocks, whose uncut grid blends the covered faces in along the contact lines)")
    for name, ref in REFERENCE.items():
        got = surface_mean(objects[name], exclude=blocks if name == "floor" else ())
        diff = 100 * (got / np.array(ref) - 1)
        print(f"  {name:<8} {got[0]:.3f} {got[1]:.3f} {got[2]:.3f} | {ref[0]:.3f} {ref[1]:.3f} {ref[2]:.3f}"
              f"  ({diff[0]:+.1f}% {diff[1]:+.1f}% {diff[2]:+.1f}%)")

    bpy.ops.radiosity.render_preview()           # renders show the baked light (view-layer override)
    scene = bpy.context.scene
    cam_data = bpy.data.cameras.new("Camera")
    cam_data.angle = np.radians(39.3)
    cam = bpy.data.objects.new("Camera", cam_data)
    scene.collection.objects.link(cam)
    cam.location = (0.278, 0.800, 0.273)
    cam.rotation_euler = (np.pi / 2, 0, np.pi)   # looks along -Y, Z up
    scene.camera = cam
    scene.render.engine = "CYCLES"
    scene.cycles.samples = args.samples
    scene.cycles.use_denoising = False
    scene.cycles.max_bounces = 0                 # the preview is pure emission: no bounce needed
    scene.render.resolution_x = scene.render.resolution_y = 256
    scene.render.resolution_percentage = 100
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.exposure = 0.7
    png = os.path.abspath(os.path.join(args.out, "cornell_blender.png"))
    scene.render.filepath = png
    scene.render.image_settings.file_format = "PNG"
    t = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    print(f"demo: rendered {png} in {time.perf_counter() - t:.1f} s")
    blend = os.path.abspath(os.path.join(args.out, "cornell_blender.blend"))
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    print(f"demo: saved {blend}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
