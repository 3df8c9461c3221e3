"""Closed-form form factors (Howell's catalog; Siegel & Howell) and scene builders for the tests."""
import numpy as np

from radiosity_addon.core import Scene


def parallel_rectangles(a, b, c):
    """F between directly opposed parallel a x b rectangles at gap c."""
    X, Y = a / c, b / c
    return 2 / (np.pi * X * Y) * (
        0.5 * np.log((1 + X**2) * (1 + Y**2) / (1 + X**2 + Y**2))
        + X * np.sqrt(1 + Y**2) * np.arctan(X / np.sqrt(1 + Y**2))
        + Y * np.sqrt(1 + X**2) * np.arctan(Y / np.sqrt(1 + X**2))
        - X * np.arctan(X) - Y * np.arctan(Y))


def perpendicular_rectangles(l, w, h):
    """F from surface 1 (width w) to surface 2 (height h), perpendicular, sharing an edge of length l."""
    W, H = w / l, h / l
    return 1 / (np.pi * W) * (
        W * np.arctan(1 / W) + H * np.arctan(1 / H) - np.sqrt(H**2 + W**2) * np.arctan(1 / np.sqrt(H**2 + W**2))
        + 0.25 * (np.log((1 + W**2) * (1 + H**2) / (1 + W**2 + H**2))
                  + W**2 * np.log(W**2 * (1 + W**2 + H**2) / ((1 + W**2) * (W**2 + H**2)))
                  + H**2 * np.log(H**2 * (1 + W**2 + H**2) / ((1 + H**2) * (W**2 + H**2)))))


def coaxial_discs(r1, r2, L):
    """F from disc 1 (radius r1) to the coaxial parallel disc 2 (radius r2) at distance L."""
    R1, R2 = r1 / L, r2 / L
    S = 1 + (1 + R2**2) / R1**2
    return 0.5 * (S - np.sqrt(S**2 - 4 * (r2 / r1) ** 2))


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
