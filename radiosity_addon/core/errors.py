"""Errors and warnings raised by the radiosity core.

Every failure the user can cause is reported through one of these classes with a message that names
the offending item (face index, patch count, memory, ...). They subclass the matching built-in
exception so callers may catch either.
"""


class RadiosityError(Exception):
    """Base class of all radiosity errors."""


class InvalidScene(RadiosityError, ValueError):
    """The scene or an option is invalid (bad shape, NaN, reflectance >= 1, degenerate face ...)."""


class SceneTooLarge(RadiosityError, MemoryError):
    """The dense form-factor matrix (or a workspace) would not fit in the memory allowed."""


class Cancelled(RadiosityError):
    """The progress callback returned False; the bake stopped and produced no result."""


class SolverDiverged(RadiosityError, ArithmeticError):
    """An iterative solver's residual grew without bound (spectral radius of RF >= 1)."""


class RayBackendUnavailable(RadiosityError, RuntimeError):
    """No ray tracer (embreex or mathutils.bvhtree) is available for a method that needs rays."""


class RadiosityWarning(UserWarning):
    """A recoverable problem: the result is usable but the user should know (e.g. not converged)."""
