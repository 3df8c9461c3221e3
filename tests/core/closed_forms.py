"""Closed forms (from radiosity_addon.core.closed_forms) and scene builders for the core tests."""
import numpy as np

from radiosity_addon.core import Scene
from radiosity_addon.core.closed_forms import coaxial_discs, parallel_rectangles, perpendicular_rectangles  # noqa: F401


def rectangle_solid_angle_from_corner(a, b, h):
    """Solid angle of an a x b rectangle seen from height h above one corner."""
    return np.arctan(a * b / (h * np.sqrt(a * a + b * b + h * h)))


def two_polygon_scene(receiver, emitter, emitter_exitance=1.0, lights=()):
    """Black receiver polygon and an emitting, black emitter polygon (each (n,3), CCW = front)."""
    receiver, emitter = np.asarray(receiver, float), np.asarray(emitter, float)
    V = np.concatenate([receiver, emitter])
    faces = [list(range(len(receiver))), list(range(len(receiver), len(V)))]
    return Scene(V, faces, np.zeros((2, 3)), [[0, 0, 0], [emitter_exitance] * 3], lights)


def square(z=0.0, size=1.0, up=True, x0=0.0, y0=0.0):
    """Axis-aligned square in the plane z, facing +z (up) or -z."""
    s = size
    p = [(x0, y0, z), (x0 + s, y0, z), (x0 + s, y0 + s, z), (x0, y0 + s, z)]
    return np.array(p if up else p[::-1], float)


def disc(radius, z, n=96, up=True):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    p = np.stack([radius * np.cos(t), radius * np.sin(t), np.full(n, z)], axis=1)
    return p if up else p[::-1]
