"""Principled BSDF materials and meshes without a material against Cycles' Diffuse bake: Cycles 4.0+
layers a dielectric specular coat over the Principled diffuse lobe, which takes F0 x its albedo at
normal incidence (extract.materials.principled_diffuse: 3.7% at IOR 1.5 and roughness 0.5, 10% at
IOR 2), and from Blender 5.0 on renders a mesh without material with a default Principled BSDF
(Base Color 0.8; 4.2: a Diffuse BSDF of 0.8). Its
specular reflection, which radiosity leaves out, lights the others in Cycles: where it is strong
(F0 0.18 at IOR 2 and level 0.8) only the Principled surface itself is compared."""
import bpy
import numpy as np
import pytest

from radiosity_addon.blender.extract.materials import principled_diffuse
from tests.support.blender import attribute, cycles_diffuse_bake, grid, new_material, relative_errors, select_only, \
    sun_and_sky


def _principled(name, base, roughness, ior, level):
    mat = new_material(name)
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = (*base, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["IOR"].default_value = ior
    bsdf.inputs["Specular IOR Level"].default_value = level
    return mat


def test_the_specular_layers_share_at_normal_incidence():
    assert principled_diffuse(0.0, 1.5) == pytest.approx(0.96)                 # 1 - F0 for a mirror
    assert principled_diffuse(0.5, 1.5) == pytest.approx(1 - 0.04 * 0.9346)
    assert principled_diffuse(0.5, 1.5, 1.0) == pytest.approx(1 - 0.08 * 0.9346)   # level scales F0
    assert principled_diffuse(0.3, 1.0) == 1.0 and principled_diffuse(0.3, 1.5, 0.0) == 1.0
    assert 0.0 <= principled_diffuse(1.0, 50.0, 1.0) < principled_diffuse(1.0, 1.5)


@pytest.mark.parametrize("roughness, ior, level", [(0.5, 1.5, 0.5), (0.2, 2.0, 0.8), (0.8, 1.33, 0.5)])
def test_principled_ground_and_a_cube_without_material_per_corner_against_cycles(addon, roughness, ior, level):
    ground = grid("Ground", 3.0, 11, material=_principled("p", (0.6, 0.5, 0.4), roughness, ior, level))
    bpy.ops.mesh.primitive_cube_add(size=0.6, location=(0.2, 0.1, 0.3))
    cube = bpy.context.object
    sun_and_sky((0.5, 0.3, 0.0), 3.0, 0.05, (0.3, 0.35, 0.4))
    addon.show_in_viewport = False
    select_only(ground, cube)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    # the cube also sees the ground's specular reflection in Cycles, which radiosity leaves out: it is
    # compared where that reflection is small
    for obj in (ground, cube) if principled_diffuse(roughness, ior, level) > 0.95 else (ground,):
        ours = attribute(obj, "Radiosity_front")[:, :3]
        ref = cycles_diffuse_bake(obj, samples=128)
        e = relative_errors(ours, ref)
        assert np.sqrt(np.mean(e ** 2)) < 0.03, (obj.name, np.sqrt(np.mean(e ** 2)))
        assert abs(ours.mean() / ref.mean() - 1) < 0.01, (obj.name, ours.mean() / ref.mean())
