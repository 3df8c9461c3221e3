"""bpy.ops.radiosity.bake(): bake the selected meshes (every visible mesh takes part in the light
transport). In background mode, or when called without a window, it runs synchronously and prints
progress; interactively it runs the NumPy bake in a worker thread and stays modal: the status bar
shows progress and Esc cancels, leaving the scene untouched (nothing is written until the end). With
the southwell (shooting) solver the viewport shows the radiosity converging in a temporary
attribute, removed again when the bake ends or is cancelled.

bpy.ops.radiosity.render_preview(): the opt-in to render with the baked light (a view-layer material
override); bpy.ops.radiosity.clear_preview() undoes it and the viewport preview (see output/preview.py)."""
import time
import traceback

import bpy

from ...core import Cancelled
from ..job import BakeError, Worker, prepare
from ..output.lightmap import clear_texture_preview
from ..output.preview import ProgressPreview, clear_preview, render_preview


#: events that reach the viewport during an interactive bake (everything else is held back)
NAVIGATION = {"MIDDLEMOUSE", "WHEELUPMOUSE", "WHEELDOWNMOUSE", "MOUSEMOVE", "INBETWEEN_MOUSEMOVE",
              "TRACKPADPAN", "TRACKPADZOOM", "MOUSEROTATE", "NDOF_MOTION", "WINDOW_DEACTIVATE"}


class _PrintProgress:
    """Background-mode progress: one line per stage, at most one per second within a stage."""

    def __init__(self):
        self.last, self.stage = 0.0, None

    def __call__(self, fraction, message):
        stage = message.split(" (")[0]
        now = time.monotonic()
        if stage != self.stage or now - self.last > 1.0:
            print(f"radiosity: {fraction * 100:5.1f}%  {message}", flush=True)
            self.last, self.stage = now, stage


class RADIOSITY_OT_bake(bpy.types.Operator):
    """Bake radiosity into a colour attribute or lightmap images on the selected meshes"""
    bl_idname = "radiosity.bake"
    bl_label = "Bake Radiosity"
    bl_options = {"REGISTER", "UNDO"}

    _timer = None
    _worker = None

    def _fail(self, context, message):
        """Report a bake that did not happen; the message is kept for the panel and the CLI."""
        self.report({"WARNING"}, message)
        context.scene.radiosity["_last_error"] = message
        return {"CANCELLED"}

    def _prepare(self, context):
        try:
            return prepare(context)
        except BakeError as exc:
            self._fail(context, str(exc))
        except Exception as exc:           # a bug: report it, keep the traceback for the console
            traceback.print_exc()
            self._fail(context, f"Cannot read the scene: {type(exc).__name__}: {exc}")
        return None

    def _finish(self, context, job):
        warned = list(job.warnings)
        for text in job.extracted.reports + warned:
            self.report({"WARNING"}, text)
        try:
            summary = job.finish(context)
        except BakeError as exc:
            job.discard()
            return self._fail(context, str(exc))
        except Exception as exc:           # a bug: report it, keep the traceback for the console
            traceback.print_exc()
            job.discard()
            return self._fail(context, f"Writing the bake failed: {type(exc).__name__}: {exc}")
        for text in job.warnings[len(warned):]:       # found while writing (lightmap images)
            self.report({"WARNING"}, text)
        context.scene.radiosity["_last_error"] = ""
        if job.detail_report:
            self.report({"WARNING"}, job.detail_report)
        self.report({"INFO"}, summary)
        return {"FINISHED"}

    def execute(self, context):
        job = self._prepare(context)
        if job is None:
            return {"CANCELLED"}
        try:
            job.run(_PrintProgress() if bpy.app.background else None)
        except Cancelled as exc:
            job.discard()
            return self._fail(context, f"Bake cancelled ({exc}); nothing was changed")
        except BakeError as exc:
            job.discard()
            return self._fail(context, str(exc))
        except Exception as exc:           # a bug: report it, keep the traceback for the console
            traceback.print_exc()
            job.discard()
            return self._fail(context, f"Bake failed: {type(exc).__name__}: {exc}")
        return self._finish(context, job)

    # ------------------------------------------------------------------ interactive, modal
    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        job = self._prepare(context)
        if job is None:
            return {"CANCELLED"}
        self._progressive = ProgressPreview(context, job)
        self._worker = Worker(job).start()
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        w = self._worker
        if event.type == "ESC":
            w.cancel()
        if event.type != "TIMER":
            # view navigation passes; edits are blocked while the bake reads the extracted scene
            return {"PASS_THROUGH"} if event.type in NAVIGATION else {"RUNNING_MODAL"}
        context.window_manager.progress_update(int(100 * w.fraction))
        if w.alive:
            self._progressive.update(context)      # southwell: partial radiosity in the viewport
        context.workspace.status_text_set(f"Radiosity {100 * w.fraction:.0f}%: {w.message}  (Esc to cancel)")
        if w.alive:
            return {"RUNNING_MODAL"}
        self._end(context)
        err = w.error
        if err is not None or w.cancelled:
            w.job.discard()
        if isinstance(err, Cancelled) or w.cancelled:
            return self._fail(context, "Bake cancelled; nothing was changed")
        if isinstance(err, BakeError):
            return self._fail(context, str(err))
        if err is not None:
            return self._fail(context, f"Bake failed: {type(err).__name__}: {err}")
        return self._finish(context, w.job)

    def _end(self, context):
        self._progressive.discard()
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)


class RADIOSITY_OT_render_preview(bpy.types.Operator):
    """Opt-in: renders show the baked light through the view layer's material override"""
    bl_idname = "radiosity.render_preview"
    bl_label = "Render with Baked Light"
    bl_description = ("Renders and Cycles bakes of this view layer show the baked light instead of your "
                      "materials: sets the view layer's Material Override to an Emission of the attribute "
                      "(for every object). Clear Preview undoes it")
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        rs = context.scene.radiosity
        name = rs.get("_last_attribute") or rs.attribute_name or "Radiosity"
        two_sided = bool(rs.get("_last_two_sided", rs.two_sided))
        if not any(o.type == "MESH" and name in o.data.color_attributes for o in context.view_layer.objects):
            self.report({"WARNING"}, f"No mesh in this view layer has the colour attribute '{name}': bake first")
            return {"CANCELLED"}
        render_preview(context, name, two_sided)
        self.report({"INFO"}, f"Renders show the baked light ('{name}') through the view layer's material "
                              "override; Clear Preview restores your materials")
        return {"FINISHED"}


class RADIOSITY_OT_clear_preview(bpy.types.Operator):
    """Undo the previews: viewports get their shading back, the view layer its previous material override"""
    bl_idname = "radiosity.clear_preview"
    bl_label = "Clear Preview"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        textures = clear_texture_preview(context)      # (first: clear_preview then restores the viewports)
        if not clear_preview(context) and not textures:
            self.report({"INFO"}, "No radiosity preview to clear")
        return {"FINISHED"}


CLASSES = (RADIOSITY_OT_bake, RADIOSITY_OT_render_preview, RADIOSITY_OT_clear_preview)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
