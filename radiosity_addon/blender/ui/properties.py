"""Bake settings stored on each scene as `bpy.types.Scene.radiosity`, plus the last bake's statistics
(read-only in the UI; written by job.py through ID properties)."""
import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

FORM_FACTORS = [
    ("auto", "Automatic", "Patches that follow the scene (clusters of small faces, pieces of large ones), "
     "cosine rays between them, exact form factors to small lights (recommended)"),
    ("raycast", "Ray Cast", "One patch per piece of every face; exact unoccluded form factors with "
     "ray-traced visibility"),
    ("analytic", "Analytic", "Exact contour integrals; visibility only for closed-form safe scenes"),
    ("hemicube", "Hemicube", "Classic hemicube rasterisation (fast, aliases on small patches)"),
    ("montecarlo", "Monte Carlo", "The same as Automatic"),
]
SOLVERS = [
    ("gauss_seidel", "Gauss-Seidel", "Iterative, in place; good default"),
    ("jacobi", "Jacobi", "Iterative, simplest"),
    ("southwell", "Progressive (Southwell)", "Progressive refinement: shoots the brightest patch first"),
    ("conjugate_gradient", "Conjugate Gradient", "Krylov solver on the symmetrised system"),
    ("direct", "Direct", "Dense LU solve; exact, memory heavy"),
]
#: quality preset -> (target patches per side when patch_size is 0, form_factors, solver, tolerance,
#: rays per pair, gather error)
PRESETS = {
    "PREVIEW": (600, "auto", "gauss_seidel", 1e-3, 1, 1.0),
    "FINAL": (2000, "auto", "gauss_seidel", 1e-4, 4, 0.05),
}


_applying = False


def _apply_preset(self, _context):
    global _applying
    if self.quality in PRESETS:
        _applying = True
        try:
            (self.auto_patches, self.form_factors, self.solver, self.tolerance, self.rays_per_pair,
             self.gather_error) = PRESETS[self.quality]
        finally:
            _applying = False


def _to_custom(self, _context):
    """Editing a preset's setting by hand makes the quality Custom."""
    if not _applying and self.quality != "CUSTOM":
        self.quality = "CUSTOM"


def _stat(key, default):
    return lambda self: self.get(key, default)


class RadiositySettings(bpy.types.PropertyGroup):
    quality: EnumProperty(
        name="Quality", items=[("PREVIEW", "Preview", "Coarse patches, a looser gather: seconds"),
                               ("FINAL", "Final", "Finer patches, a tighter solve and gather"),
                               ("CUSTOM", "Custom", "Keep the settings below as they are")],
        default="FINAL", update=_apply_preset)
    patch_size: FloatProperty(
        name="Patch Size", description="Longest patch edge in metres (0 = automatic from Target Patches)",
        default=0.0, min=0.0, soft_max=10.0, subtype="DISTANCE", unit="LENGTH", precision=3)
    auto_patches: IntProperty(
        name="Target Patches", description="With automatic patch size: about this many patches per side "
        "over all visible meshes (two-sided bakes use twice as many)", default=2000, min=1, soft_max=20000,
        update=_to_custom)
    form_factors: EnumProperty(name="Form Factors", items=FORM_FACTORS, default="auto", update=_to_custom)
    solver: EnumProperty(name="Solver", items=SOLVERS, default="gauss_seidel", update=_to_custom)
    tolerance: FloatProperty(name="Tolerance", description="Relative residual at which the solver stops",
                             default=1e-4, min=1e-8, max=0.5, precision=6, update=_to_custom)
    rays_per_pair: IntProperty(name="Rays per Pair", description="Visibility rays per patch pair (Ray Cast)",
                               default=4, min=1, max=64, update=_to_custom)
    corner_values: EnumProperty(
        name="Corner Values", default="GATHER", items=[
            ("GATHER", "Gathered", "Each corner gathered at its own point with its own normal: exact direct light, "
             "contact shadows and crevices (recommended)"),
            ("PATCH", "Patch Averages", "Each face shows the mean of its patches, averaged across smooth edges: "
             "fast, but soft at contacts and corners")])
    gather_error: FloatProperty(
        name="Gather Error", description="Corners whose estimated error is above this share of their light are "
        "gathered again with 4x the rays (estimate: about 3x the measured noise; 1 = never)", default=0.05, min=0.001,
        max=1.0, precision=3, update=_to_custom)
    two_sided: BoolProperty(
        name="Two-Sided", default=True,
        description="Light both sides of every face, as Cycles does. The attribute shows the side the normals "
                    "point to, or the inside of a room modelled with outward normals (an object can choose: "
                    "Object > Radiosity Side); _front and _back hold both. Off: only the side the normal points "
                    "to receives and emits light")
    smooth_angle: FloatProperty(
        name="Smooth Angle", description="Values are averaged across an edge only if the faces meet at less "
        "than this angle (and the edge is not marked sharp and the material is the same)",
        default=0.5236, min=0.0, max=3.1416, subtype="ANGLE")
    output: EnumProperty(name="Output", items=[
        ("COLOR_ATTRIBUTE", "Color Attribute", "Face-corner FLOAT_COLOR attribute holding radiance B/pi"),
        ("TEXTURE", "Texture", "A float lightmap image '<object> Radiosity' (radiance B/pi) per object, or one "
         "'Radiosity Atlas' for all (Atlas), on the UV map 'RadiosityLightmap' (created by Lightmap Pack when "
         "missing)"),
        ("BOTH", "Both", "The colour attribute and the lightmap image")],
        default="COLOR_ATTRIBUTE")
    contents: EnumProperty(name="Contents", default="RADIANCE", items=[
        ("RADIANCE", "Radiance", "What Cycles shows: the light leaving each surface, its colour and textures "
         "included (B/pi; Cycles' Diffuse bake with Color). For renders, viewers and engines that show the "
         "baked values as they are (unlit)"),
        ("LIGHT", "Light Only", "The light arriving, as a white surface would reflect it (irradiance/pi; Cycles' "
         "Diffuse bake without Color), no emission. For engines that multiply a lightmap by the material's own "
         "albedo (Unity, Unreal, Godot)")])
    lightmap_sizing: EnumProperty(name="Lightmap Size", default="FIXED", items=[
        ("FIXED", "Fixed", "Every image is Lightmap Size pixels per side"),
        ("DENSITY", "Texel Density", "Each image is sqrt(object area) x Texels per Metre pixels per side (an "
         "atlas: sqrt(total area of its objects)), rounded to a multiple of 4")])
    lightmap_size: IntProperty(
        name="Pixels", description="Pixels per side of each object's lightmap image (or of the atlas)", default=128,
        min=1, max=65536, soft_min=16, soft_max=4096)
    lightmap_density: FloatProperty(
        name="Texels per Metre", description="Texel Density sizing: pixels per metre of the object's surface "
        "(sqrt of its area)", default=32.0, min=0.001, soft_max=1024.0)
    lightmap_atlas: BoolProperty(
        name="Atlas", default=False,
        description="Bake all selected meshes into one shared image 'Radiosity Atlas' instead of one image each. "
                    "Meshes without the UV map 'RadiosityLightmap' are packed together into one layout; existing "
                    "ones are used as they are (overlaps between objects are reported)")
    lightmap_margin: IntProperty(
        name="Margin", description="Empty pixels around every island of a new RadiosityLightmap UV map (islands "
        "are twice this apart); the image is dilated past the islands by at least this", default=1, min=0,
        max=64)
    lightmap_samples: IntProperty(
        name="Texel Samples", description="Gather points per texel along each axis (a texel cut by a contact or an "
        "object standing on it reads the mean over the texel, the covered part dark)", default=2, min=1, max=4)
    lightmap_adaptive: BoolProperty(
        name="Adaptive Texels", default=True,
        description="Gather the light on a coarse lattice of the texels' points and more finely only where it "
        "changes (shadow edges, contacts, crevices, creases, seams); interpolate in between. Off: gather at "
        "every point (about 3 times slower; the benches measure the same per-texel error against Cycles)")
    lightmap_pack: BoolProperty(name="Pack into .blend", default=True,
                                description="Pack the lightmap images into the .blend file (kept on save)")
    lightmap_save: BoolProperty(name="Save as OpenEXR", default=False,
                                description="Save each lightmap as a linear OpenEXR file in the directory below")
    lightmap_directory: StringProperty(name="Directory", default="//lightmaps", subtype="DIR_PATH",
                                       description="Where the OpenEXR lightmaps are saved ('//': next to the .blend)")
    lightmap_depth: EnumProperty(name="EXR Depth", default="32", items=[
        ("16", "Half", "16-bit half float"), ("32", "Float", "32-bit float")])
    attribute_name: StringProperty(name="Attribute", default="Radiosity",
                                   description="Name of the colour attribute written on each baked mesh")
    show_in_viewport: BoolProperty(
        name="Show in Viewport", default=True,
        description="After baking, solid viewports show the attribute (flat, unlit). Renders and bakes are "
                    "not changed; Clear Preview restores the shading")
    # its former name (it then also set a render override), kept so that scripts keep working
    preview_material: BoolProperty(
        name="Show in Viewport", description="Old name of show_in_viewport",
        get=lambda self: self.show_in_viewport, set=lambda self, value: setattr(self, "show_in_viewport", value))

    # last bake, read-only (no setter); job.py writes the underlying ID properties
    last_patches: IntProperty(name="Patches", get=_stat("_last_patches", 0))
    last_seconds: FloatProperty(name="Time (s)", get=_stat("_last_seconds", 0.0), precision=2)
    last_iterations: IntProperty(name="Iterations", get=_stat("_last_iterations", 0))
    last_residual: FloatProperty(name="Residual", get=_stat("_last_residual", 0.0), precision=6)
    last_converged: BoolProperty(name="Converged", get=_stat("_last_converged", False))
    last_summary: StringProperty(name="Last Bake", get=_stat("_last_summary", ""))
    last_error: StringProperty(name="Last Problem", get=_stat("_last_error", ""))


SIDES = [("AUTO", "Automatic", "The side the normals point to, unless it sees no other object and the back is "
                                "the inside of a closed shape that does (a room with outward normals)"),
         ("FRONT", "Front", "The side the normals point to"),
         ("BACK", "Back", "The side opposite the normals")]


def register():
    bpy.utils.register_class(RadiositySettings)
    bpy.types.Scene.radiosity = bpy.props.PointerProperty(type=RadiositySettings)
    bpy.types.Object.radiosity_side = EnumProperty(
        name="Radiosity Side", items=SIDES, default="AUTO",
        description="Which side of this object's faces a two-sided bake shows in the attribute")


def unregister():
    del bpy.types.Object.radiosity_side
    del bpy.types.Scene.radiosity
    bpy.utils.unregister_class(RadiositySettings)
