"""Shared pieces of the benchmarks: reference numbers, closed-form test configurations, error measures.

Units: radiosity B in W/m^2 (exitance); the Cycles numbers are exitant radiance B / pi in
W m^-2 sr^-1, linear RGB. Every error below is relative (0.01 = 1%).
"""
import os
import sys
import time
import warnings

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

import numpy as np  # noqa: E402


def _import_core():
    """Import radiosity_addon.core. The package's own __init__ registers the Blender glue; if that
    glue cannot be imported here (no bpy, or the add-on half-installed), load the core without it:
    the core never needs bpy."""
    try:
        import radiosity_addon.core  # noqa: F401
    except ImportError:
        import types
        for name in [m for m in sys.modules if m == "radiosity_addon" or m.startswith("radiosity_addon.")]:
            del sys.modules[name]
        pkg = types.ModuleType("radiosity_addon")
        pkg.__path__ = [os.path.join(ROOT, "radiosity_addon")]
        sys.modules["radiosity_addon"] = pkg
        import radiosity_addon.core  # noqa: F401


_import_core()
from radiosity_addon.core import Scene, bake  # noqa: E402
from tests.support.closed_forms import parallel_rectangles, perpendicular_rectangles  # noqa: E402
from tests.support.scenes import cornell_box  # noqa: E402

#: Cycles reference means of the Cornell box (docs/references.md): exitant radiance,
#: light = Emission strength 50, diffuse bounces unlimited, clamping off. Three significant digits,
#: so a surface agrees to about 0.1-0.3% at best.
CYCLES_REFERENCE = {
    "back": (0.499, 0.480, 0.414),
    "red": (0.413, 0.039, 0.028),
    "green": (0.103, 0.322, 0.059),
    "ceiling": (0.300, 0.266, 0.207),     # without the light hole
    "floor": (0.401, 0.391, 0.338),       # visible part: the block footprints excluded
}
SURFACES = tuple(CYCLES_REFERENCE)

#: The headline configuration: about 5,000 patches (5,080 with the Cornell box of core commit 6d96593;
#: 0.024 m gave 5,144 while the bent red wall was split into two triangles, 3,518 since).
HEADLINE_PATCH_SIZE = 0.020


# ------------------------------------------------------------------ closed forms (Howell's catalog)
def parallel_squares_scene(gap=1.0, size=1.0):
    """Receiver (face 0, z = 0, facing +z, black) below an emitter (face 1, z = gap, facing -z,
    exitance 1, black). The receiver's face_irradiance is its form factor to the emitter."""
    s = size
    V = [(0, 0, 0), (s, 0, 0), (s, s, 0), (0, s, 0), (0, 0, gap), (s, 0, gap), (s, s, gap), (0, s, gap)]
    return Scene(V, [[0, 1, 2, 3], [4, 7, 6, 5]], 0.0, [[0, 0, 0], [1, 1, 1]])


def perpendicular_squares_scene():
    """Unit receiver floor (face 0, z = 0, facing +z) and unit emitting wall (face 1, y = 0, facing +y)
    sharing the edge y = z = 0."""
    V = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1)]
    return Scene(V, [[0, 1, 2, 3], [0, 4, 5, 1]], 0.0, [[0, 0, 0], [1, 1, 1]])


CLOSED_FORM_CASES = {
    # name: (scene builder, exact F receiver -> emitter)
    "parallel": (parallel_squares_scene, float(parallel_rectangles(1.0, 1.0, 1.0))),       # 0.199825
    "perpendicular": (perpendicular_squares_scene, float(perpendicular_rectangles(1.0, 1.0, 1.0))),  # 0.200044
}


# ------------------------------------------------------------------ Cornell box surface means
def floor_visible_area(scene, groups):
    """Floor area minus the two block footprints (block tops are horizontal: top area = footprint)."""
    floor = scene.face_area[groups["floor"]].sum()
    tops = 0.0
    for name in ("short_block", "tall_block"):
        faces = groups[name]
        up = faces[scene.face_normal[faces, 1] > 0.99]
        tops += scene.face_area[up].sum()
    return float(floor - tops)


def surface_means(face_radiance, scene, groups):
    """Area-weighted mean radiance per surface of SURFACES from (F,3) face radiance (B / pi).

    The floor is divided by its visible area: under the blocks it sees only the blocks' black
    backs, so the integral over the whole floor equals the integral over its visible part."""
    out = {}
    A = scene.face_area
    for name in SURFACES:
        idx = groups[name]
        total = (face_radiance[idx] * A[idx, None]).sum(axis=0)
        area = floor_visible_area(scene, groups) if name == "floor" else A[idx].sum()
        out[name] = total / area
    return out


def means_error(means, reference=None):
    """(rms, max) over surfaces of |mean - ref| / |ref| (RGB vectors). reference: dict or CYCLES_REFERENCE."""
    reference = reference or CYCLES_REFERENCE
    e = np.array([np.linalg.norm(np.subtract(means[s], reference[s])) / np.linalg.norm(reference[s])
                  for s in SURFACES])
    return float(np.sqrt((e ** 2).mean())), float(e.max())


def quiet_bake(scene, **kwargs):
    """bake() with RadiosityWarnings captured; returns (result, wall seconds, [warning messages]).
    result.stats["cpu_seconds"] is the process CPU time of the bake (all threads): less sensitive
    than wall time to other processes sharing the machine."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t, c = time.perf_counter(), time.process_time()
        result = bake(scene, **kwargs)
        seconds = time.perf_counter() - t
        result.stats["cpu_seconds"] = time.process_time() - c
    return result, seconds, [str(w.message) for w in caught if "non-planar" not in str(w.message)]


def cornell():
    """The built-in Cornell box (its red wall is slightly bent and split into triangles: warning muted)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return cornell_box()
