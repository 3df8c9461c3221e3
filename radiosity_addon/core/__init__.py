"""Radiosity core: pure NumPy (plus embreex or mathutils.bvhtree for rays); never imports bpy.

    from radiosity_addon.core import Scene, bake
    result = bake(Scene(vertices, faces, reflectance, emission))
"""
from .bake import Result, bake
from .errors import (Cancelled, InvalidScene, RadiosityError, RadiosityWarning, RayBackendUnavailable,
                     SceneTooLarge, SolverDiverged)
from .formfactors import METHODS as FORM_FACTOR_METHODS
from .lights import AreaLight, PointLight, Sky, SunLight
from .scene import Scene
from .solvers import SOLVERS

__all__ = ["Scene", "bake", "Result", "PointLight", "SunLight", "AreaLight", "Sky", "RadiosityError",
           "InvalidScene", "SceneTooLarge", "Cancelled", "SolverDiverged", "RayBackendUnavailable",
           "RadiosityWarning", "FORM_FACTOR_METHODS", "SOLVERS"]
