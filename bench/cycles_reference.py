"""The Cornell box in Cycles (bpy), baked to vertex colours: the path-traced side of the comparison.

    .venv/bin/python bench/cycles_reference.py [--samples 16 64 256] [--grid 0.024]

Geometry is cornell_box()'s, one object per surface group, each face subdivided into a welded grid
of about `grid` metres (vertex bake points). Materials: Diffuse BSDF with the same albedo; the light
is an Emission strength 50 quad in the ceiling hole, emitting from its front only (Backfacing mix:
Cycles emitters are two-sided). Cycles: CPU, diffuse bounces 128, clamping off, no denoising, black
world. The COMBINED bake gives exitant radiance B / pi (emission included) at every vertex; the
surface mean integrates it linearly over the mesh triangles, in the same units as
bench.common.surface_means. The floor's block footprints read about 0 (the block insides are
closed), so the floor integral is divided by the visible area as on the radiosity side.
"""
import argparse
import time
import warnings

import numpy as np

import bpy  # noqa: F401  (must come before mathutils users)

from common import SURFACES, cornell, floor_visible_area, means_error  # noqa: E402
from radiosity_addon.core.discretize.uniform import subdivide  # noqa: E402

LIGHT_STRENGTH = 50.0


def _mesh_from_patches(name, corners, weld=1e-7):
    """One welded mesh of quad / triangle patches (corners (P,4,3), triangles repeat corner 3)."""
    pts = corners.reshape(-1, 3)
    key = np.round(pts / weld).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    verts = pts[first]
    idx = inverse.reshape(-1, 4)
    tri = idx[:, 3] == idx[:, 2]
    polys = [row[:3].tolist() if t else row.tolist() for row, t in zip(idx, tri)]
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts.tolist(), [], polys)
    mesh.update()
    return mesh


def _use_nodes(idblock):
    with warnings.catch_warnings():          # deprecated in 5.0 (node trees become the default)
        warnings.simplefilter("ignore", DeprecationWarning)
        idblock.use_nodes = True


def _diffuse_material(name, rgb):
    mat = bpy.data.materials.new(name)
    _use_nodes(mat)
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Color"].default_value = (*rgb, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.0          # Lambertian
    nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


def _light_material(strength):
    """Emission on the front face only; black on the back (Cycles emission is two-sided)."""
    mat = bpy.data.materials.new("light")
    _use_nodes(mat)
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (1, 1, 1, 1)
    em.inputs["Strength"].default_value = strength
    black = nt.nodes.new("ShaderNodeBsdfDiffuse")
    black.inputs["Color"].default_value = (0, 0, 0, 1)
    geo = nt.nodes.new("ShaderNodeNewGeometry")
    mix = nt.nodes.new("ShaderNodeMixShader")
    nt.links.new(geo.outputs["Backfacing"], mix.inputs["Fac"])
    nt.links.new(em.outputs["Emission"], mix.inputs[1])
    nt.links.new(black.outputs["BSDF"], mix.inputs[2])
    nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
    return mat


class CyclesCornell:
    """Builds the scene once; bake(samples) returns (surface means dict, seconds, per-vertex values)."""

    def __init__(self, grid=0.024):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        self.scene_data, self.groups = cornell()
        sc = self.scene_data
        patches = subdivide(sc, grid)
        self.objects = {}
        scn = bpy.context.scene
        for name, faces in self.groups.items():
            sel = np.isin(patches.face, faces)
            mesh = _mesh_from_patches(name, patches.corners[sel])
            if name == "light":
                mat = _light_material(LIGHT_STRENGTH)
            else:
                mat = _diffuse_material(name, sc.reflectance[faces[0]].tolist())
            mesh.materials.append(mat)
            obj = bpy.data.objects.new(name, mesh)
            scn.collection.objects.link(obj)
            if name != "light":
                mesh.color_attributes.new("bake", "FLOAT_COLOR", "POINT")
                mesh.color_attributes.active_color = mesh.color_attributes["bake"]
            self.objects[name] = obj
        self.n_vertices = sum(len(o.data.vertices) for n, o in self.objects.items() if n != "light")
        world = bpy.data.worlds.new("black")
        _use_nodes(world)
        world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
        scn.world = world
        scn.render.engine = "CYCLES"
        cy = scn.cycles
        cy.device = "CPU"
        cy.use_denoising = False
        cy.use_adaptive_sampling = False
        cy.max_bounces = 128
        cy.diffuse_bounces = 128
        cy.glossy_bounces = 0
        cy.transmission_bounces = 0
        cy.volume_bounces = 0
        cy.transparent_max_bounces = 128      # lamps let light through (see cycles_bake.configure)
        cy.sample_clamp_direct = 0.0
        cy.sample_clamp_indirect = 0.0
        cy.caustics_reflective = False
        cy.caustics_refractive = False
        cy.use_light_tree = True
        scn.render.threads_mode = "AUTO"
        scn.render.bake.target = "VERTEX_COLORS"

    def bake(self, samples, seed=0):
        scn = bpy.context.scene
        scn.cycles.samples = samples
        scn.cycles.seed = seed
        for o in bpy.data.objects:
            o.select_set(False)
        targets = [o for n, o in self.objects.items() if n != "light"]
        for o in targets:
            o.select_set(True)
        bpy.context.view_layer.objects.active = targets[0]
        t, c = time.perf_counter(), time.process_time()
        bpy.ops.object.bake(type="COMBINED")
        seconds = time.perf_counter() - t
        self.last_cpu_seconds = time.process_time() - c
        values = {}
        means = {}
        for name, o in self.objects.items():
            if name == "light":
                continue
            attr = o.data.color_attributes["bake"]
            buf = np.empty(len(attr.data) * 4, dtype=np.float32)
            attr.data.foreach_get("color", buf)
            values[name] = buf.reshape(-1, 4)[:, :3].astype(np.float64)
            means[name] = self._integrate(o.data, values[name])
        out = {}
        for name in SURFACES:
            total, area = means[name]
            if name == "floor":
                area = floor_visible_area(self.scene_data, self.groups)
            out[name] = total / area
        return out, seconds, values

    @staticmethod
    def _integrate(mesh, vals):
        """(integral of the linearly interpolated vertex values over the mesh, area)."""
        co = np.empty(len(mesh.vertices) * 3)
        mesh.vertices.foreach_get("co", co)
        co = co.reshape(-1, 3)
        mesh.calc_loop_triangles()
        tri = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int64)
        mesh.loop_triangles.foreach_get("vertices", tri)
        tri = tri.reshape(-1, 3)
        a = 0.5 * np.linalg.norm(np.cross(co[tri[:, 1]] - co[tri[:, 0]], co[tri[:, 2]] - co[tri[:, 0]]), axis=1)
        total = (vals[tri].mean(axis=1) * a[:, None]).sum(axis=0)
        return total, a.sum()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, nargs="+", default=[16, 64, 256])
    ap.add_argument("--grid", type=float, default=0.024, help="vertex spacing in metres")
    args = ap.parse_args(argv)
    cc = CyclesCornell(args.grid)
    print(f"Cycles Cornell box: {cc.n_vertices} bake vertices (grid {args.grid} m)")
    for s in args.samples:
        means, seconds, _ = cc.bake(s)
        rms, mx = means_error(means)
        print(f"  {s:6d} samples  {seconds:7.2f} s  error vs reference means: rms {rms * 100:.2f}%  max {mx * 100:.2f}%")
        for name in SURFACES:
            print(f"      {name:<8} " + " ".join(f"{v:.4f}" for v in means[name]))


if __name__ == "__main__":
    main()
