"""Scenes and measurements of the stability tests: a receiver facing an emitter, a wall on a floor,
the form factor measured through bake(), a quiet bake, the spectral radius. The truth they are
checked against (closed forms from Howell's catalog) is in tests/support/closed_forms.py.

Every builder returns a core Scene; faces are one-sided (front = counter-clockwise side).
"""
import warnings

import numpy as np

from radiosity_addon.core import PointLight, Scene, bake
# bench/stability_numbers.py takes the square and the closed forms from here, with the builders below
from tests.support.builders import square  # noqa: F401
from tests.support.closed_forms import (parallel_rectangles, perpendicular_rectangles,  # noqa: F401
                                        point_to_parallel_rectangle)


def receiver_emitter(receiver, emitter):
    """Face 0: black receiver; face 1: black emitter of exitance 1. face_irradiance[0] = F_0->1."""
    V = np.array(list(receiver) + list(emitter), float)
    n = len(receiver)
    return Scene(V, [list(range(n)), list(range(n, len(V)))], 0.0, [[0, 0, 0], [1, 1, 1]])


def form_factor(scene, method, patch_size, **options):
    """F from face 0 to face 1 measured through bake() (face 0 black receiver, face 1 unit emitter)."""
    result = quiet_bake(scene, patch_size=patch_size, form_factors=method, solver="direct", **options)
    return float(result.face_irradiance[0, 0]), result


def quiet_bake(scene, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return bake(scene, **kwargs)


def wall_on_floor(light_kind="emitter", thickness=0.0):
    """Floor [0,2] x [0,1] at z = 0 (reflectance 0.5, facing up) and a 1 m wall standing on it at
    x = 1, facing the lit side x < 1. The light is on that side only: an emitting quad facing down
    at z = 0.9 (exitance 10) or a point light at (0.5, 0.5, 0.5). thickness > 0 adds the wall's far
    face and top (a closed slab). The floor beyond the wall (x > 1) can receive no light at all."""
    V = [(0, 0, 0), (2, 0, 0), (2, 1, 0), (0, 1, 0)]
    faces, rho, em = [[0, 1, 2, 3]], [0.5], [[0, 0, 0]]

    def add(poly, r=0.5, e=(0, 0, 0)):
        s = len(V)
        V.extend(poly)
        faces.append(list(range(s, s + len(poly))))
        rho.append(r)
        em.append(list(e))
    add([(1, 0, 0), (1, 0, 1), (1, 1, 1), (1, 1, 0)])                       # lit face, normal -x
    if thickness > 0:
        t = 1 + thickness
        add([(t, 1, 0), (t, 1, 1), (t, 0, 1), (t, 0, 0)])                   # far face, normal +x
        add([(1, 0, 1), (t, 0, 1), (t, 1, 1), (1, 1, 1)])                   # top, normal +z
    lights = []
    if light_kind == "point":
        lights = [PointLight((0.5, 0.5, 0.5), (10, 10, 10))]
    else:
        add([(0.3, 0.3, 0.9), (0.3, 0.7, 0.9), (0.7, 0.7, 0.9), (0.7, 0.3, 0.9)], 0.0, (10, 10, 10))
    return Scene(np.array(V, float), faces, rho, em, lights)


def spectral_radius(M, iterations=2000, seed=0):
    """Largest |eigenvalue| of a non-negative matrix by power iteration (Perron root)."""
    x = np.random.default_rng(seed).random(len(M)) + 0.1
    lam = 0.0
    for _ in range(iterations):
        y = M @ x
        lam = np.linalg.norm(y) / np.linalg.norm(x)
        x = y / np.linalg.norm(y)
    return float(lam)
