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
    assert addon.quality == "FINAL" and addon.form_factors == "auto" and addon.corner_values == "GATHER"
    addon.quality = "PREVIEW"
    assert (addon.auto_patches, addon.rays_per_pair) == (600, 1)
    assert abs(addon.tolerance - 1e-3) < 1e-9 and abs(addon.gather_error - 1.0) < 1e-9
    addon.solver = "jacobi"                   # a hand edit leaves the preset
    assert addon.quality == "CUSTOM" and addon.solver == "jacobi" and addon.rays_per_pair == 1
    addon.quality = "FINAL"
    assert addon.auto_patches == 2000 and addon.rays_per_pair == 4 and addon.solver == "gauss_seidel"
    assert abs(addon.tolerance - 1e-4) < 1e-9 and abs(addon.gather_error - 0.05) < 1e-9
    assert addon.quality == "FINAL"


class _Layout:
    """Stands in for UILayout (headless bpy cannot draw): checks every property the panels show."""

    def __init__(self):
        self.props, self.operators = [], []

    def __getattr__(self, name):            # use_property_split, scale_y, enabled ... are plain attributes
        if name in ("row", "column", "box"):
            return lambda *a, **k: self
        raise AttributeError(name)

    def prop(self, data, name, **kwargs):
        assert name in data.bl_rna.properties, name
        self.props.append(name)

    def operator(self, idname, **kwargs):
        module, op = idname.split(".")
        assert hasattr(getattr(bpy.ops, module), op), idname
        self.operators.append(idname)

    def label(self, **kwargs):
        pass


def test_panels_draw(addon):
    from radiosity_addon.blender.ui import panels

    for cls in (panels.RADIOSITY_PT_bake, panels.RADIOSITY_PT_stats):
        fake = type("P", (), {"layout": _Layout()})()
        cls.draw(fake, bpy.context)
    addon["_last_summary"] = "x"
    fake = type("P", (), {"layout": _Layout()})()
    panels.RADIOSITY_PT_stats.draw(fake, bpy.context)
    layout = _Layout()
    panels.RADIOSITY_PT_bake.draw(type("P", (), {"layout": layout})(), bpy.context)
    assert {"patch_size", "form_factors", "solver", "two_sided", "attribute_name"} <= set(layout.props)
    assert "radiosity.bake" in layout.operators
    addon.output = "TEXTURE"                  # the lightmap settings, the atlas option among them
    layout = _Layout()
    panels.RADIOSITY_PT_bake.draw(type("P", (), {"layout": layout})(), bpy.context)
    assert {"lightmap_atlas", "lightmap_sizing", "lightmap_size", "lightmap_margin"} <= set(layout.props)
    assert not addon.lightmap_atlas


def test_importing_the_core_needs_no_bpy():
    import subprocess
    import sys

    from tests.support.blender import ROOT
    code = "import sys; import radiosity_addon.core; print('bpy' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "False", r.stdout + r.stderr
