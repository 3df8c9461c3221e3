"""Radiosity core: pure NumPy (plus embreex or mathutils.bvhtree for rays); never imports bpy.

    from radiosity_addon.core import Scene, bake
    result = bake(Scene(vertices, faces, reflectance, emission))

The pipeline's stages are subpackages: scene/ (the input), discretize/ (elements and patches),
rays/, light/, formfactors/, transport/, solvers/, gather/ (the final gather) and outputs/ (corners,
texels, sides); bake.py runs them and result.py holds what they produce.
"""
from .bake import bake
from .errors import (
                     Cancelled,
                     InvalidScene,
                     RadiosityError,
                     RadiosityWarning,
                     RayBackendUnavailable,
                     SceneTooLarge,
                     SolverDiverged,
)
from .formfactors import METHODS as FORM_FACTOR_METHODS
from .light.sources import AreaLight, PointLight, Sky, SunLight
from .result import Result
from .scene.scene import Scene
from .solvers import SOLVERS

__all__ = ["Scene", "bake", "Result", "PointLight", "SunLight", "AreaLight", "Sky", "RadiosityError",
           "InvalidScene", "SceneTooLarge", "Cancelled", "SolverDiverged", "RayBackendUnavailable",
           "RadiosityWarning", "FORM_FACTOR_METHODS", "SOLVERS"]
