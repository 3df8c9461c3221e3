"""bake()'s options: their defaults and their validation (a clear InvalidScene for every bad value)."""
import numpy as np

from .errors import InvalidScene
from .formfactors import METHODS
from .scene.scene import Scene
from .solvers import SOLVERS
from .transport import hierarchical

FORM_FACTORS = ("auto",) + METHODS
TRANSPORTS = ("auto", "dense", "hierarchical")
#: Methods that solve on clusters of element sides (the others need one convex patch per element).
CLUSTERED = ("auto", "montecarlo")

DEFAULTS = dict(rays_per_pair=None, hemicube_resolution=128, rays_per_patch=256, light_samples=4,
                sky_rays=256, probe_rays=64, ray_backend="auto", max_memory=None, max_iterations=None,
                preview=None, gather_rays=768, gather_light_samples=128, gather_error=0.05)


def with_defaults(options):
    """The options of one bake: DEFAULTS updated by `options`; unknown names raise InvalidScene."""
    unknown = set(options) - set(DEFAULTS)
    if unknown:
        raise InvalidScene(f"unknown bake option(s) {sorted(unknown)}; known: {sorted(DEFAULTS)}")
    return {**DEFAULTS, **options}


def validate_transport(transport, form_factors, solver):
    if transport not in TRANSPORTS:
        raise InvalidScene(f"unknown transport {transport!r}; choose from " + ", ".join(TRANSPORTS))
    if transport == "hierarchical":
        if form_factors not in CLUSTERED:
            raise InvalidScene(f"transport='hierarchical' links clustered patches: it needs form_factors 'auto' or "
                               f"'montecarlo', not {form_factors!r}")
        if solver not in hierarchical.SOLVERS:
            raise InvalidScene(f"transport='hierarchical' solves with " + " or ".join(hierarchical.SOLVERS)
                               + f", not {solver!r} (which needs the dense matrix)")


def validate(scene, form_factors, solver, tolerance, opts):
    if not isinstance(scene, Scene):
        raise InvalidScene(f"bake() needs a Scene, got {type(scene).__name__}")
    if form_factors not in FORM_FACTORS:
        raise InvalidScene(f"unknown form_factors {form_factors!r}; choose from " + ", ".join(FORM_FACTORS))
    if solver not in SOLVERS:
        raise InvalidScene(f"unknown solver {solver!r}; choose from " + ", ".join(SOLVERS))
    if not (isinstance(tolerance, (int, float)) and 0 < tolerance < 1):
        raise InvalidScene(f"tolerance must be in (0, 1), got {tolerance!r}")
    if opts["rays_per_pair"] is None:
        pass
    elif not (isinstance(opts["rays_per_pair"], (int, np.integer)) and opts["rays_per_pair"] >= 1):
        raise InvalidScene(f"rays_per_pair must be a positive integer or None, got {opts['rays_per_pair']!r}")
    for key in ("hemicube_resolution", "rays_per_patch", "light_samples", "sky_rays",
                "probe_rays", "gather_rays", "gather_light_samples"):
        v = opts[key]
        if not (isinstance(v, (int, np.integer)) and v >= 1):
            raise InvalidScene(f"{key} must be a positive integer, got {v!r}")
    if not (isinstance(opts["gather_error"], (int, float)) and opts["gather_error"] > 0):
        raise InvalidScene(f"gather_error must be a positive number, got {opts['gather_error']!r}")
    if opts["hemicube_resolution"] % 2:
        raise InvalidScene("hemicube_resolution must be even (the side faces are half height)")
