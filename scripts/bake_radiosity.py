"""Bake radiosity into a .blend file from the command line.

    blender -b scene.blend --python scripts/bake_radiosity.py -- [options]
    python scripts/bake_radiosity.py scene.blend [options]          (bpy 5.0 as a Python module)

Bakes the named (default: all visible) mesh objects with the add-on's operator, every visible mesh
taking part in the light transport, and saves the result (default: over the input file; Blender keeps
a .blend1 backup). Exit status: 0 baked, 1 the bake failed (message on stderr), 2 bad arguments.
"""
import argparse
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

FORM_FACTORS = ("raycast", "analytic", "hemicube", "montecarlo")
SOLVERS = ("gauss_seidel", "jacobi", "southwell", "conjugate_gradient", "direct")


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="bake_radiosity.py", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("blend", nargs="?", help="the .blend file to bake (optional inside Blender: the open file)")
    ap.add_argument("--objects", nargs="+", metavar="NAME", help="mesh objects to bake (default: all visible meshes)")
    ap.add_argument("--quality", choices=("PREVIEW", "FINAL"), help="preset applied before the options below")
    ap.add_argument("--patch-size", type=float, metavar="METRES", help="longest patch edge in metres (0 = automatic)")
    ap.add_argument("--target-patches", type=int, metavar="N", help="patches per side when the patch size is automatic")
    ap.add_argument("--form-factors", choices=FORM_FACTORS)
    ap.add_argument("--solver", choices=SOLVERS)
    ap.add_argument("--tolerance", type=float, help="relative residual at which the solver stops")
    ap.add_argument("--rays-per-pair", type=int, help="visibility rays per patch pair (raycast)")
    sided = ap.add_mutually_exclusive_group()
    sided.add_argument("--two-sided", dest="two_sided", action="store_true", default=None,
                       help="light both sides of every face, as Cycles does (default)")
    sided.add_argument("--one-sided", dest="two_sided", action="store_false", help="only the normal side")
    ap.add_argument("--attribute", metavar="NAME", help='colour attribute name (default "Radiosity")')
    ap.add_argument("--output", choices=("COLOR_ATTRIBUTE", "TEXTURE", "BOTH"),
                    help="colour attribute (default), lightmap images '<object> Radiosity' on the UV map "
                         "RadiosityLightmap, or both")
    ap.add_argument("--contents", choices=("RADIANCE", "LIGHT"),
                    help="RADIANCE (default): what Cycles shows, albedo included; LIGHT: the light alone (as a "
                         "white surface reflects it), for engines that multiply by their own albedo")
    size = ap.add_mutually_exclusive_group()
    size.add_argument("--lightmap-size", type=int, metavar="PIXELS", help="pixels per side of each lightmap (default 128)")
    size.add_argument("--lightmap-density", type=float, metavar="TEXELS_PER_M",
                      help="size each lightmap by sqrt(object area) x this instead")
    ap.add_argument("--lightmap-atlas", action="store_true",
                    help="bake all the objects into one shared lightmap 'Radiosity Atlas' (sized from their "
                         "total area with --lightmap-density)")
    ap.add_argument("--no-adaptive-texels", action="store_true",
                    help="gather the light at every texel point (by default it is gathered where it changes and "
                         "interpolated in between)")
    ap.add_argument("--exr-dir", metavar="DIR", help="also save each lightmap as a linear OpenEXR file in DIR")
    ap.add_argument("--exr-depth", choices=("16", "32"), help="OpenEXR bits per channel (default 32)")
    ap.add_argument("--no-pack", action="store_true", help="do not pack the lightmaps into the saved .blend")
    ap.add_argument("--no-preview", action="store_true",
                    help="leave the viewport shading alone (by default the saved file's solid viewports show the attribute)")
    ap.add_argument("--render-preview", action="store_true",
                    help="renders of the saved file show the baked light: the view layer's material override "
                         "(Render with Baked Light; Clear Preview in the add-on's panel undoes it)")
    ap.add_argument("--output-blend", metavar="PATH", help="where to save (default: over the input file)")
    return ap.parse_args(argv)


def script_argv():
    """Our arguments: after '--' under Blender, else everything after the script name."""
    if "--" in sys.argv:
        return sys.argv[sys.argv.index("--") + 1:]
    import bpy
    return [] if bpy.app.binary_path else sys.argv[1:]


def fail(message, code=1):
    print(f"bake_radiosity: error: {message}", file=sys.stderr)
    return code


def main(argv=None):
    args = parse_args(script_argv() if argv is None else argv)
    import bpy
    if args.blend:
        if not os.path.isfile(args.blend):
            return fail(f"no such file: {args.blend}", 2)
        try:
            bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.blend))
        except RuntimeError as exc:
            return fail(f"cannot open {args.blend}: {exc}", 2)
    elif not bpy.data.filepath and not args.output_blend:
        return fail("give a .blend file (or --output-blend)", 2)
    if bpy.context.mode != "OBJECT" and bpy.context.object is not None:
        bpy.ops.object.mode_set(mode="OBJECT")
    if not hasattr(bpy.types.Scene, "radiosity"):          # not installed as an extension: use the repo
        if ROOT not in sys.path:
            sys.path.insert(0, ROOT)
        import radiosity_addon
        radiosity_addon.register()
    rs = bpy.context.scene.radiosity
    if args.quality:
        rs.quality = args.quality
    for option, prop in (("patch_size", "patch_size"), ("target_patches", "auto_patches"),
                         ("form_factors", "form_factors"), ("solver", "solver"), ("tolerance", "tolerance"),
                         ("rays_per_pair", "rays_per_pair"), ("two_sided", "two_sided"),
                         ("attribute", "attribute_name"), ("output", "output"), ("contents", "contents"), ("lightmap_size", "lightmap_size"),
                         ("lightmap_density", "lightmap_density"), ("exr_depth", "lightmap_depth")):
        value = getattr(args, option)
        if value is not None:
            try:
                setattr(rs, prop, value)
            except (TypeError, ValueError) as exc:
                return fail(f"--{option.replace('_', '-')}: {exc}", 2)
    if args.lightmap_density is not None:
        rs.lightmap_sizing = "DENSITY"
    if args.exr_dir:
        rs.lightmap_save, rs.lightmap_directory = True, os.path.abspath(args.exr_dir)
    if args.lightmap_atlas:
        rs.lightmap_atlas = True
    if args.no_pack:
        rs.lightmap_pack = False
    if args.no_adaptive_texels:
        rs.lightmap_adaptive = False
    if args.no_preview:
        rs.show_in_viewport = False
    view_layer = bpy.context.view_layer
    if args.objects:
        missing = [n for n in args.objects if n not in bpy.data.objects]
        if missing:
            return fail(f"no object named {', '.join(missing)} in {bpy.data.filepath or 'the file'}", 2)
        targets = [bpy.data.objects[n] for n in args.objects]
    else:
        targets = [o for o in bpy.context.scene.objects if o.type == "MESH" and o.visible_get(view_layer=view_layer)]
    for o in view_layer.objects:
        o.select_set(False)
    for o in targets:
        if o.name in view_layer.objects:
            o.select_set(True)
    view_layer.objects.active = targets[0] if targets else None
    if bpy.ops.radiosity.bake() != {"FINISHED"}:
        return fail(rs.last_error or "the bake did not finish")
    if args.render_preview:
        bpy.ops.radiosity.render_preview()
    out = os.path.abspath(args.output_blend or bpy.data.filepath)
    try:
        bpy.ops.wm.save_as_mainfile(filepath=out)
    except RuntimeError as exc:
        return fail(f"cannot save {out}: {exc}")
    print(f"bake_radiosity: {rs.last_summary}; saved {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
