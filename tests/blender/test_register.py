import bpy
import radiosity_addon


def test_register_unregister_twice():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    for _ in range(2):
        radiosity_addon.register()
        assert hasattr(bpy.types.Scene, "radiosity")
        assert hasattr(bpy.ops.radiosity, "bake")
        rs = bpy.context.scene.radiosity
        assert rs.attribute_name == "Radiosity" and rs.output == "COLOR_ATTRIBUTE"
        assert "RADIOSITY_PT_bake" in dir(bpy.types)
        radiosity_addon.unregister()
        assert not hasattr(bpy.types.Scene, "radiosity")
        assert "RADIOSITY_PT_bake" not in dir(bpy.types)


def test_quality_presets_set_settings(addon):
    addon.quality = "FINAL"
    assert (addon.auto_patches, addon.rays_per_pair) == (1500, 4)
    assert abs(addon.tolerance - 1e-5) < 1e-9
    addon.quality = "PREVIEW"
    assert addon.auto_patches == 400 and addon.rays_per_pair == 1
