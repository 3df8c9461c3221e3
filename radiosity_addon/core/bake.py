"""bake(): the radiosity pipeline (patches -> form factors -> direct light -> solve) and its Result.

Quantities (linear RGB, per patch unless named face_*):
- radiosity B, W/m^2: light leaving the front side (exitance). Blender/Cycles radiance is B / pi.
- irradiance H, W/m^2: light arriving at the front side; B = emission + reflectance * H.
- direct_irradiance: the part of H that comes straight from the lights (not from surfaces).
"""
import resource
import time
import warnings

import numpy as np

from .errors import InvalidScene, RadiosityWarning
from .formfactors import METHODS, NEEDS_RAYS, compute_transport
from .direct import direct_irradiance, hemisphere_probe
from .lights import Sky
from .patches import auto_patch_size, count_patches, subdivide
from .progress import Progress
from .scene import Scene
from .rays import backend_available, make_tracer
from .solvers import SOLVERS, solve
from .transport import check_memory

DEFAULTS = dict(rays_per_pair=None, hemicube_resolution=128, rays_per_patch=1024, light_samples=4,
                sky_rays=256, probe_rays=64, ray_backend="auto", max_memory=None, max_iterations=None,
                preview=None)


#: Visibility rays a raycast bake spends on distant pairs when rays_per_pair is None.
RAY_BUDGET = 3e6


class Result:
    """Output of bake(); see the module docstring for units. Re-solve with relight()."""

    def __init__(self, scene, patches, transport, context, emission, reflectance, direct, radiosity,
                 stats, solve_info):
        self.scene = scene
        self.patches = patches
        self.transport = transport
        self._context = context
        self.emission = emission                  # (P,3) W/m^2
        self.reflectance = reflectance            # (P,3)
        self.direct_irradiance = direct           # (P,3) W/m^2
        self.radiosity = radiosity                # (P,3) W/m^2
        self.irradiance = direct + transport.matvec(radiosity)
        self.stats = stats
        self.solve_info = solve_info

    @property
    def patch_face(self):
        return self.patches.face

    @property
    def patch_area(self):
        return self.patches.area

    def _face_mean(self, values):
        F = self.scene.n_faces
        w = self.patches.area
        num = np.stack([np.bincount(self.patches.face, weights=values[:, c] * w, minlength=F)
                        for c in range(values.shape[1])], axis=1)
        return num / np.bincount(self.patches.face, weights=w, minlength=F)[:, None]

    @property
    def face_radiosity(self):
        """(F,3) area-weighted mean of B over each face's patches."""
        return self._face_mean(self.radiosity)

    @property
    def face_irradiance(self):
        return self._face_mean(self.irradiance)

    def relight(self, emission=None, lights=None, reflectance=None, solver=None, tolerance=None,
                progress=None, preview=None):
        """A new Result for new per-face emission, lights or reflectance, re-using the form factors.

        Arguments left as None keep this result's values."""
        scene = self.scene
        new_scene = Scene(scene.vertices, scene.faces,
                          scene.reflectance if reflectance is None else reflectance,
                          scene.emission if emission is None else emission,
                          scene.lights if lights is None else lights)
        ctx = dict(self._context)
        if solver is not None:
            ctx["solver"] = solver
        if tolerance is not None:
            ctx["tolerance"] = tolerance
        ctx["preview"] = preview
        return _light_and_solve(new_scene, self.patches, self.transport, ctx, Progress(progress),
                                dict(self.stats), time.perf_counter())


def bake(scene, patch_size=None, form_factors="raycast", solver="gauss_seidel", tolerance=1e-4, seed=0,
         progress=None, **options):
    """Compute radiosity for `scene`. See the package README / docs for every option.

    patch_size: longest patch edge in metres (None: about 2000 patches over the scene).
    form_factors: "analytic", "raycast", "hemicube" or "montecarlo".
    solver: "direct", "jacobi", "gauss_seidel", "southwell" or "conjugate_gradient".
    progress: callable(fraction, message); returning False cancels (raises Cancelled).
    options: rays_per_pair (raycast visibility rays per distant pair; None: as many as a budget of
    RAY_BUDGET rays allows, 1 to 8), hemicube_resolution
    (128), rays_per_patch (montecarlo, 1024), light_samples (n for n x n points per patch, 4),
    sky_rays (256), probe_rays (closure test, 64), ray_backend ("auto", "embree", "mathutils"),
    max_memory (bytes; default 80% of available), max_iterations, preview (callable(B (P,3),
    patches) called with the current radiosity after every solver iteration, for progressive display).
    """
    t_start = time.perf_counter()
    unknown = set(options) - set(DEFAULTS)
    if unknown:
        raise InvalidScene(f"unknown bake option(s) {sorted(unknown)}; known: {sorted(DEFAULTS)}")
    opts = {**DEFAULTS, **options}
    _validate(scene, form_factors, solver, tolerance, opts)
    prog = Progress(progress)
    timings = {}
    rng = np.random.default_rng(seed)

    t = time.perf_counter()
    prog(0.0, "subdividing into patches")
    if patch_size is None:
        patch_size = auto_patch_size(scene)
    elif not (isinstance(patch_size, (int, float)) and np.isfinite(patch_size) and patch_size > 0):
        raise InvalidScene(f"patch_size must be a positive length in metres or None, got {patch_size!r}")
    n = count_patches(scene, patch_size)
    need = check_memory(n, solver, opts["max_memory"])
    patches = subdivide(scene, patch_size)
    timings["patches"] = time.perf_counter() - t

    needs_rays = form_factors in NEEDS_RAYS or bool(scene.lights)
    tracer = tri_owner = None
    t = time.perf_counter()
    if needs_rays or (form_factors == "analytic" and backend_available(opts["ray_backend"])):
        tris, tri_owner = patches.triangles()
        tracer = make_tracer(tris, opts["ray_backend"])
    timings["ray_scene"] = time.perf_counter() - t
    eps = scene.ray_epsilon

    t = time.perf_counter()
    escaped = closed = None
    if tracer is not None and (form_factors in ("analytic", "raycast")
                               or any(isinstance(light, Sky) for light in scene.lights)):
        prog(0.02, "probing hemispheres")
        has_sky = any(isinstance(light, Sky) for light in scene.lights)
        n_probe = max(opts["probe_rays"], opts["sky_rays"]) if has_sky else opts["probe_rays"]
        escaped, closed = hemisphere_probe(patches, tracer, tri_owner, eps, n_probe, rng)
        if escaped.any():       # an opening anywhere: a probe can miss a small hole, so no row is
            closed[:] = False   # trusted to be closed (at rho 0.99 a 0.3% row error costs 30%)
    timings["probe"] = time.perf_counter() - t

    rays_per_pair = opts["rays_per_pair"]
    if rays_per_pair is None:          # about half of all pairs can see each other
        rays_per_pair = int(np.clip(RAY_BUDGET / max(1.0, 0.25 * len(patches) ** 2), 1, 8))
    t = time.perf_counter()
    transport = compute_transport(form_factors, patches, scene.scale, eps, prog.sub(0.03, 0.85), tracer,
                                  tri_owner, seed, rays_per_pair, opts["hemicube_resolution"],
                                  opts["rays_per_patch"], closed)
    timings["form_factors"] = time.perf_counter() - t

    ctx = dict(tracer=tracer, tri_owner=tri_owner, eps=eps, seed=seed, solver=solver, tolerance=tolerance,
               escaped=escaped, light_samples=opts["light_samples"], sky_rays=opts["sky_rays"],
               max_iterations=opts["max_iterations"], ray_backend=opts["ray_backend"],
               preview=opts["preview"])
    stats = {
        "n_patches": len(patches), "patch_size": patches.patch_size, "form_factors": form_factors,
        "ray_backend": getattr(tracer, "name", None), "ray_epsilon": eps,
        "memory_estimate_bytes": need, "rays_per_pair": rays_per_pair if form_factors == "raycast" else None, "transport_bytes": transport.nbytes,
        **{f"ff_{k}": v for k, v in transport.stats.items() if k != "method"},
    }
    stats["timings"] = timings
    return _light_and_solve(scene, patches, transport, ctx, prog.sub(0.85, 1.0), stats, t_start)


def _light_and_solve(scene, patches, transport, ctx, prog, stats, t_start):
    timings = dict(stats.get("timings", {}))
    rng = np.random.default_rng([ctx["seed"], 1])
    if not scene.has_light():
        warnings.warn("scene has no emitters and no lights: radiosity is zero everywhere",
                      RadiosityWarning, stacklevel=3)
    if scene.lights and ctx["tracer"] is None:      # relit with lights after a ray-free bake
        tris, ctx["tri_owner"] = patches.triangles()
        ctx["tracer"] = make_tracer(tris, ctx["ray_backend"])
    t = time.perf_counter()
    prog(0.0, "direct light")
    direct, dstats = direct_irradiance(scene.lights, patches, ctx["tracer"], ctx["tri_owner"], ctx["eps"], rng,
                                       ctx["light_samples"], sky_rays=ctx["sky_rays"], escaped=ctx["escaped"])
    timings["direct_light"] = time.perf_counter() - t

    rho = scene.reflectance[patches.face]
    emission = scene.emission[patches.face]
    e = emission + rho * direct
    t = time.perf_counter()
    tol = ctx["tolerance"]

    def on_iteration(k, res, B):
        # residual falls from about 1 to tol: show log-progress along the way
        frac = float(np.clip(np.log(np.clip(res, tol, 1.0)) / np.log(tol), 0.0, 1.0))
        prog(0.1 + 0.9 * frac, f"solving ({ctx['solver']}, iteration {k}, residual {res:.2e})")
        if ctx.get("preview") is not None:
            ctx["preview"](B, patches)

    kwargs = {"tol": tol, "callback": on_iteration}
    if ctx["max_iterations"]:
        kwargs["maxiter"] = ctx["max_iterations"]
    B, info = solve(ctx["solver"], transport.F, rho, e, patches.area, **kwargs)
    timings["solve"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t_start
    rays = getattr(ctx["tracer"], "rays_cast", 0)
    stats.update(solver=ctx["solver"], iterations=info.iterations, residual=info.residual,
                 converged=info.converged, rays=int(rays), shadow_rays=dstats["shadow_rays"],
                 peak_rss_bytes=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024, timings=timings)
    prog(1.0, "done")
    return Result(scene, patches, transport, ctx, emission, rho, direct, B, stats, info)


def _validate(scene, form_factors, solver, tolerance, opts):
    if not isinstance(scene, Scene):
        raise InvalidScene(f"bake() needs a Scene, got {type(scene).__name__}")
    if form_factors not in METHODS:
        raise InvalidScene(f"unknown form_factors {form_factors!r}; choose from " + ", ".join(METHODS))
    if solver not in SOLVERS:
        raise InvalidScene(f"unknown solver {solver!r}; choose from " + ", ".join(SOLVERS))
    if not (isinstance(tolerance, (int, float)) and 0 < tolerance < 1):
        raise InvalidScene(f"tolerance must be in (0, 1), got {tolerance!r}")
    if opts["rays_per_pair"] is None:
        pass
    elif not (isinstance(opts["rays_per_pair"], (int, np.integer)) and opts["rays_per_pair"] >= 1):
        raise InvalidScene(f"rays_per_pair must be a positive integer or None, got {opts['rays_per_pair']!r}")
    for key in ("hemicube_resolution", "rays_per_patch", "light_samples", "sky_rays",
                "probe_rays"):
        v = opts[key]
        if not (isinstance(v, (int, np.integer)) and v >= 1):
            raise InvalidScene(f"{key} must be a positive integer, got {v!r}")
    if opts["hemicube_resolution"] % 2:
        raise InvalidScene("hemicube_resolution must be even (the side faces are half height)")
