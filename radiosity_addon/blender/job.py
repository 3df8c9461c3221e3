"""One bake: prepare (main thread, reads Blender) -> run (any thread, NumPy only) -> finish (main
thread, writes Blender). The operator, the command line and the tests all go through here."""
import threading
import time
import warnings

import bpy
import numpy as np

from ..core import Cancelled, RadiosityError, RadiosityWarning, SceneTooLarge, bake
from ..core.progress import Progress
from ..core.outputs import lightmaps
from ..core.outputs.sides import chosen_sides, corner_values
from ..core.transport.memory import check_memory
from .extract import ExtractError, extract
from .output import lightmap
from .output.attributes import render_colour_name, set_render_colour, write_values
from .output.materials import OBJECT_IMAGE_KEY
from .output.preview import show_preview

#: form factors that need one-sided faces (a two-sided bake then passes every face twice)
PAIRWISE = ("raycast", "analytic", "hemicube")
#: share of the bake's progress bar the solve takes; the corner gather takes the rest
SOLVE_SHARE = 0.5


class BakeError(Exception):
    """A bake that cannot start or did not finish; the message is for the user."""


class Job:
    def __init__(self, extracted, settings):
        self.extracted = extracted
        self.attribute_name = settings.attribute_name or "Radiosity"
        self.smooth_angle = settings.smooth_angle
        self.show_in_viewport = settings.show_in_viewport
        # what Color Attribute nodes without a name render, kept as it was (write_result changes it)
        self.render_colour = [(part, render_colour_name(part.obj.data)) for part in extracted.targets]
        if settings.patch_size > 0:
            patch_size = settings.patch_size
        else:   # automatic: `auto_patches` per side over the one-sided area of all visible meshes
            patch_size = float(np.sqrt(extracted.one_sided_area / max(settings.auto_patches, 1)))
        self.options = dict(patch_size=patch_size, form_factors=settings.form_factors, solver=settings.solver,
                            tolerance=settings.tolerance, rays_per_pair=settings.rays_per_pair,
                            gather_error=settings.gather_error)
        self.corner_mode = settings.corner_values
        self.contents = settings.contents          # "RADIANCE" or "LIGHT" (core.outputs.shading)
        # per object the side `attribute_name` shows (read here: the worker must not touch Blender data)
        self.side_override = {p.obj.name: getattr(p.obj, "radiosity_side", "AUTO") for p in extracted.targets}
        self.back_shown = {}             # object name -> share of its area shown from the back (run())
        self.values = None               # per target part: ({side: (L,3)}, chosen sides), from run()
        self.result = None
        self.partial = None              # (radiosity, patches) while a shooting solve converges
        self.partial_version = 0
        self._partial_time = 0.0
        self.detail_report = None
        self.warnings = []
        self.seconds = 0.0
        # lightmap output (prepare() fills `lightmaps` and `uv_created`)
        self.attribute = settings.output in ("COLOR_ATTRIBUTE", "BOTH")
        self.lightmaps = []              # core.outputs.lightmaps.Layout per target object
        self.uv_created = []             # UV layers prepare() made (removed again by discard())
        self.lightmap_options = dict(samples=settings.lightmap_samples, margin=settings.lightmap_margin,
                                     adaptive=settings.lightmap_adaptive)
        self.lightmap_pack = settings.lightmap_pack
        self.lightmap_save = settings.lightmap_directory if settings.lightmap_save else None
        self.lightmap_depth = settings.lightmap_depth
        self.lightmap_atlas = settings.lightmap_atlas        # one image ATLAS_NAME for all the objects
        self.images = []                 # [(image name, (H,W,3) radiance B/pi, warnings)] from run()
        self.texel_points = [0, 0]       # the lightmaps' points: shown, gathered (the rest interpolated)

    def _capture(self, radiosity, patches):
        """Core preview callback (worker thread): keep a copy at most 4 times a second."""
        now = time.perf_counter()
        if now - self._partial_time >= 0.25:
            self.partial = (radiosity.copy(), patches)
            self.partial_version += 1
            self._partial_time = now

    def run(self, progress=None, capture=False):
        """Run the core bake. progress(fraction, message) -> False cancels. Raises BakeError.
        capture: keep partial results of the shooting (southwell) solver for a progressive preview."""
        t = time.perf_counter()
        options = dict(self.options)
        if capture and options["solver"] == "southwell":
            options["preview"] = self._capture
        try:
            # (catch_warnings is process-wide; the main thread does not rely on warnings meanwhile)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", RadiosityWarning)
                self.result = bake(self.extracted.scene, progress=_scaled(progress, 0.0, SOLVE_SHARE), **options)
                split = 1.0 if not self.lightmaps else SOLVE_SHARE if not self.attribute else 0.5 * (1 + SOLVE_SHARE)
                self.values = self._corner_values(_scaled(progress, SOLVE_SHARE, split)) if self.attribute else []
                self.images = self._texel_values(_scaled(progress, split, 1.0))
            self.warnings = [str(w.message) for w in caught if issubclass(w.category, RadiosityWarning)]
        except Cancelled:
            raise
        except SceneTooLarge as exc:
            raise BakeError(f"Scene too large: {exc}") from None
        except RadiosityError as exc:
            raise BakeError(f"Bake failed: {exc}") from None
        except MemoryError:
            raise BakeError("Bake failed: out of memory; increase Patch Size or bake fewer objects") from None
        self.seconds = time.perf_counter() - t
        return self.result

    def _corner_values(self, progress):
        """Corner values of every target mesh (once per mesh data) and the side each polygon shows."""
        ex, out, seen = self.extracted, [], set()
        parts = [p for p in ex.targets if not (p.obj.data.name_full in seen or seen.add(p.obj.data.name_full))]
        for k, part in enumerate(parts):
            sub = None if progress is None else Progress(
                lambda f, m, k=k, name=part.obj.name: progress((k + f) / len(parts), f"corners of '{name}': {m}"))
            override = self.side_override.get(part.obj.name, "AUTO")
            sides = chosen_sides(self.result, ex, part, override)
            for other in ex.targets:          # linked duplicates show the same sides
                if other.obj.data.name_full == part.obj.data.name_full:
                    self._note_sides(other.obj.name, part, sides, override)
            values = corner_values(self.result, ex, part, self.corner_mode, self.smooth_angle, sub, sides,
                                   self.contents)
            out.append((part, values, sides))
        return out

    def _note_sides(self, name, part, sides, override):
        """Remember the share of `name`'s area that shows its back, and whether it was asked for
        (Object.radiosity_side BACK), for the summary."""
        area = part.poly_area.sum()
        share = float((part.poly_area * sides).sum() / area) if area > 0 else float(np.any(sides))
        if share > 0:
            self.back_shown[name] = (share, override == "BACK")

    def _texel_values(self, progress):
        """Lightmap of every target object, or their atlas (worker thread): texels on the side its
        attribute shows. Returns [(image name, (H,W,3) radiance B/pi, warnings)]."""
        out, n = [], len(self.lightmaps)
        atlas = lightmaps.Atlas(self.lightmaps[0].size) if self.lightmap_atlas and self.lightmaps else None
        owner, notes = {}, []                 # (atlas) mesh -> the first object baked on it
        for k, lay in enumerate(self.lightmaps):
            sub = None if progress is None else Progress(
                lambda f, m, k=k, name=lay.name: progress((k + f) / n, f"texels of '{name}': {m}"))
            if atlas is not None and lay.mesh in owner:      # a linked duplicate: the same UVs, the same texels
                notes.append(f"'{lay.name}' shares its mesh with '{owner[lay.mesh]}': in '{lay.image}' both "
                             f"use the same texels, which show '{owner[lay.mesh]}'")
                continue
            owner[lay.mesh] = lay.name
            override = self.side_override.get(lay.name, "AUTO")
            sides = chosen_sides(self.result, self.extracted, lay.part, override)
            self._note_sides(lay.name, lay.part, sides, override)
            if atlas is None:
                rgb, stats = lightmaps.texel_values(self.result, self.extracted, lay, sides, progress=sub,
                                                   contents=self.contents, **self.lightmap_options)
                out.append((lay.image, rgb, _overlap_notes(lay.name, stats)))
                self._count_points(stats)
            else:
                tx, values, stats = lightmaps.object_texels(self.result, self.extracted, lay, sides, progress=sub,
                                                           contents=self.contents, **self.lightmap_options)
                atlas.add(lay.name, tx, values)
                notes.extend(_overlap_notes(lay.name, stats))
                self._count_points(stats)
                del tx
        if atlas is not None:
            out.append((lightmap.ATLAS_NAME, atlas.image(self.lightmap_options["margin"]), notes + atlas.notes(lightmap.ATLAS_NAME, lightmap.UV_NAME)))
        return out

    def _count_points(self, stats):
        self.texel_points[0] += stats["sub_samples"]
        self.texel_points[1] += stats["gathered"]

    def discard(self):
        """Undo what prepare() changed in Blender (the new UV layers): for a bake that did not finish."""
        lightmap.discard_uv(self.uv_created)

    def _write_images(self, context):
        """The lightmap images (main thread); returns their names and warnings."""
        names, notes = [], []
        for name, rgb, warned in self.images:
            image = lightmap.write_image(name, rgb)
            image[lightmap.CONTENTS_KEY] = self.contents
            if self.lightmap_save is not None:
                try:
                    lightmap.save_exr(image, context.scene, self.lightmap_save, self.lightmap_depth)
                except (lightmap.LightmapError, RuntimeError, OSError) as exc:
                    notes.append(f"'{image.name}' not saved: {exc}")
            if self.lightmap_pack:
                image.pack()
            notes.extend(warned)
            names.append(image.name)
        return names, notes

    def finish(self, context):
        """Write the attributes and statistics; returns a one-line summary."""
        ex, r = self.extracted, self.result
        for part in ex.targets:
            try:
                changed = part.matches_original and len(part.obj.data.loops) != len(part.corner_vert)
            except ReferenceError:
                raise BakeError("a baked object was deleted during the bake; nothing was written") from None
            if changed:
                raise BakeError(f"'{part.obj.name}' changed during the bake; nothing was written")
        written = []
        for part, values, sides in self.values:
            write_values(ex, part, values, sides, self.attribute_name)
            part.obj.data[lightmap.CONTENTS_KEY] = self.contents
            written.append(part.obj.name)
        for part, name in self.render_colour:
            set_render_colour(part.obj.data, name)
        images, notes = self._write_images(context)
        for lay in self.lightmaps:              # which image each object shows (apply_to_materials)
            bpy.data.objects[lay.name][OBJECT_IMAGE_KEY] = lay.image
        self.warnings.extend(notes)
        self.detail_report = _detail_report(r, ex) if self.attribute else None
        if self.show_in_viewport:
            if images:
                bare = lightmap.show_texture_preview(context, [bpy.data.objects[lay.name] for lay in self.lightmaps],
                                                     {lay.name: lay.image for lay in self.lightmaps})
                if bare and context.screen is not None:
                    self.warnings.append("No material with nodes on " + ", ".join(f"'{n}'" for n in bare[:5])
                                         + ": solid viewports cannot show their lightmap")
            else:
                lightmap.untexture_viewports(context)
                show_preview(context)
        s = r.stats
        shared = len(ex.targets) - len(written) if self.attribute else 0
        baked = len(written) if self.attribute else len(self.lightmaps)
        links = f" ({s['links']} hierarchical links)" if s.get("transport") == "hierarchical" else ""
        summary = (f"Baked {baked} object(s): {s['n_patches']} patches{links} in {self.seconds:.1f} s, "
                   f"{s['iterations']} iterations, residual {s['residual']:.1e}"
                   + ("" if s["converged"] else " (NOT converged)")
                   + (f"; {shared} object(s) share mesh data with another and kept its values" if shared else "")
                   + (f"; lightmaps: {', '.join(images[:3])}" + (" ..." if len(images) > 3 else "") if images else "")
                   + (f" (light gathered at {self.texel_points[1]:,} of {self.texel_points[0]:,} texel points)"
                      if images and self.texel_points[0] else "")
                   + _back_note(self.back_shown))
        rs = context.scene.radiosity
        rs["_last_patches"] = int(s["n_patches"])
        rs["_last_seconds"] = float(self.seconds)
        rs["_last_iterations"] = int(s["iterations"])
        rs["_last_residual"] = float(s["residual"])
        rs["_last_converged"] = bool(s["converged"])
        rs["_last_summary"] = summary
        rs["_last_attribute"] = self.attribute_name       # what Render with Baked Light shows
        rs["_last_two_sided"] = bool(ex.two_sided)
        rs["_last_contents"] = self.contents
        return summary


def _back_note(back_shown):
    """The summary's note naming every object shown (wholly or in part) from its back: chosen
    automatically (core.outputs.sides.chosen_sides: its normals point away from the scene) or asked
    for with Object.radiosity_side. back_shown: {name: (share of its area, asked)}."""
    def names(asked):
        shown = sorted((n, share) for n, (share, a) in back_shown.items() if a == asked)
        return len(shown), ", ".join(f"'{n}'" + ("" if share > 0.999 else f" ({100 * share:.0f}% of its area)")
                                     for n, share in shown)
    (n_auto, auto), (_, asked) = names(False), names(True)
    return ((f"; shown from the back ({'its' if n_auto == 1 else 'their'} normals point away from the scene): "
             + auto if auto else "") + ("; shown from the back as Radiosity Side asks: " + asked if asked else ""))


def _overlap_notes(name, stats):
    if not stats["overlaps"]:
        return []
    return [f"'{name}': {stats['overlaps']} texel(s) of the UV map '{lightmap.UV_NAME}' are covered by "
            "overlapping islands (they show one of them)"]


def _detail_report(result, extracted):
    """A warning when baked faces are much larger than a patch: a corner attribute holds values at
    their corners only, so the light inside them (shadows, contact darkening) cannot show."""
    size = result.stats["patch_size"]
    big = []
    for part in extracted.targets:
        n = int((part.poly_area > 4 * size * size).sum())
        if n:
            big.append(f"'{part.obj.name}' ({n})")
    if not big:
        return None
    return ("Large faces on " + ", ".join(big[:5]) + (" and more" if len(big) > 5 else "")
            + f": each spans more than 4 patches ({size:.3g} m), but a colour attribute holds values at face "
            "corners only, so shadows and contacts inside those faces do not show; subdivide them")


def _scaled(progress, start, end):
    """progress(fraction, message) for a sub-range [start, end] of the bar (None stays None)."""
    if progress is None:
        return None
    return lambda f, m: progress(start + (end - start) * f, m)


class Worker:
    """Runs job.run() in a thread (NumPy and Embree release the GIL, so Blender stays responsive).
    The main thread polls `fraction`, `message`, `alive`; cancel() makes the next progress call stop
    the bake with Cancelled, which ends up in `error`. Blender data is never touched here."""

    def __init__(self, job):
        self.job = job
        self.fraction, self.message = 0.0, "starting"
        self.cancelled = False
        self.error = None
        self._thread = threading.Thread(target=self._work, daemon=True)

    def _progress(self, fraction, message):
        self.fraction, self.message = fraction, message
        return not self.cancelled

    def _work(self):
        try:
            self.job.run(self._progress, capture=True)
        except Exception as exc:        # handed to the main thread: Cancelled, BakeError, or a bug
            self.error = exc

    def start(self):
        self._thread.start()
        return self

    def cancel(self):
        self.cancelled = True

    @property
    def alive(self):
        return self._thread.is_alive()

    def join(self, timeout=None):
        self._thread.join(timeout)


def _check_size(context, settings):
    """Refuse huge scenes before converting them (raises SceneTooLarge). With the pairwise form
    factors every face is at least one patch (twice when two-sided) and the dense matrix needs
    memory for patches^2; clustered patches follow the scene's extent, and the core checks them."""
    if settings.form_factors not in PAIRWISE:
        return
    depsgraph = context.evaluated_depsgraph_get()
    n = sum(len(o.evaluated_get(depsgraph).data.polygons) for o in context.scene.objects
            if o.type == "MESH" and o.visible_get(view_layer=context.view_layer))
    check_memory(n * (2 if settings.two_sided else 1), settings.solver)


def prepare(context, objects=None):
    """A Job for `objects` (default: the selected objects) with the scene's settings. Raises BakeError
    with a message for the user when the selection or the scene cannot be baked."""
    settings = context.scene.radiosity
    if context.mode != "OBJECT":
        raise BakeError("Switch to Object Mode to bake (edit-mode changes are not in the mesh yet)")
    selected = list(context.selected_objects if objects is None else objects)
    if not selected:
        raise BakeError("Nothing selected: select the mesh objects to bake")
    targets = [o for o in selected if o.type == "MESH"]
    if not targets:
        names = ", ".join(f"'{o.name}' ({o.type.lower()})" for o in selected[:5])
        raise BakeError(f"No mesh in the selection ({names}): only meshes can be baked")
    name = settings.attribute_name or "Radiosity"
    names = [name] + ([name + "_front", name + "_back"] if settings.two_sided else [])
    for obj in targets:
        clash = [n for n in names if n in obj.data.attributes and n not in obj.data.color_attributes]
        if clash or name.startswith("."):
            raise BakeError(f"Attribute name '{(clash or [name])[0]}' cannot be used on '{obj.name}': "
                            "it is taken by a non-colour attribute or reserved; choose another name")
    texture = settings.output in ("TEXTURE", "BOTH")
    created = []
    try:
        _check_size(context, settings)
        if texture:     # (before the extraction: the evaluated meshes then carry the new UV layer)
            sizes = lightmap.check(targets, settings, settings.lightmap_samples)
            created = lightmap.prepare_uv(targets, sizes, settings.lightmap_margin, atlas=settings.lightmap_atlas)
        depsgraph = context.evaluated_depsgraph_get()
        extracted = extract(context, targets, two_sided=settings.two_sided,
                            duplicate_sides=settings.form_factors in PAIRWISE, depsgraph=depsgraph)
        if not extracted.scene.has_light():
            raise BakeError("No light: add a lamp, an emissive material or a world background colour")
        job = Job(extracted, settings)
        if texture:
            job.lightmaps = [lightmap.layout(part, sizes[part.obj.name], depsgraph, atlas=settings.lightmap_atlas)
                             for part in extracted.targets]
        job.uv_created = created
        return job
    except BaseException as exc:
        lightmap.discard_uv(created)
        if isinstance(exc, (ExtractError, lightmap.LightmapError)):
            raise BakeError(str(exc)) from None
        if isinstance(exc, SceneTooLarge):
            raise BakeError(f"Scene too large: {exc}") from None
        if isinstance(exc, RadiosityError):       # InvalidScene from the core's validation
            raise BakeError(f"Cannot bake this scene: {exc}") from None
        raise
