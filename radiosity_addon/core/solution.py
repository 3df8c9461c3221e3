"""The light and the solve of a bake: direct light at the patches, then the radiosity system
B = e + rho (F B) with e = emission + rho * direct, solved to a tolerance relative to the reflected light."""
import resource
import time
import warnings
from dataclasses import dataclass

import numpy as np

from .errors import RadiosityWarning
from .light.direct import patch_direct
from .light.sources import Sky
from .rays.hemisphere import hemisphere_probe
from .solvers.monitor import SolveInfo
from .transport.hierarchical import LinkTransport
from .util.sampling import stratified_points


@dataclass
class Solution:
    """Per patch (P,3): emission and direct irradiance (W/m^2), reflectance, radiosity B (W/m^2);
    the bake's stats and the solver's SolveInfo."""
    emission: np.ndarray
    reflectance: np.ndarray
    direct: np.ndarray
    radiosity: np.ndarray
    stats: dict
    info: SolveInfo


def light_and_solve(scene, elements, layout, patches, transport, state, prog, stats, t_start):
    """Direct light at the patches and the solve: a Solution for these patches and this transport."""
    timings = dict(stats.get("timings", {}))
    rng = np.random.default_rng([state.seed, 1])
    if not scene.has_light():
        warnings.warn("scene has no emitters and no lights: radiosity is zero everywhere",
                      RadiosityWarning, stacklevel=3)
    if scene.lights and state.rays is None:            # relit with lights after a ray-free bake
        state.ensure_rays(scene, elements)
    rays, clustered = state.rays, state.clustered
    t = time.perf_counter()
    prog(0.0, "direct light")
    if clustered:
        smp = state.samples
        w = smp["valid"].astype(np.float64)
        w /= np.maximum(w.sum(axis=1, keepdims=True), 1)
        direct, cast = patch_direct(scene.lights, [], smp["points"], smp["normals"], w, rays, rng,
                                    state.light_samples, state.escaped)
    else:
        direct, cast = _pairwise_direct(scene, patches, rays, rng, state)
    timings["direct_light"] = time.perf_counter() - t

    rho = layout.reflectance
    emission = layout.emission
    e = emission + rho * direct
    t = time.perf_counter()
    tol = solve_tolerance(state.tolerance, e, rho * transport.matvec(e), float(rho.max()) if rho.size else 0.0)
    stats["solve_tolerance"] = tol

    def on_iteration(k, res, B):
        # residual falls from about 1 to tol: show log-progress along the way
        frac = float(np.clip(np.log(np.clip(res, tol, 1.0)) / np.log(tol), 0.0, 1.0))
        prog(0.1 + 0.9 * frac, f"solving ({state.solver}, iteration {k}, residual {res:.2e})")
        if state.preview is not None:
            state.preview(B, patches)

    kwargs = {"tol": tol, "callback": on_iteration}
    if state.max_iterations:
        kwargs["maxiter"] = state.max_iterations
    B, info = transport.solve(state.solver, rho, e, **kwargs)
    if isinstance(transport, LinkTransport):            # links refined during the solve
        stats.update({f"ff_{k}": v for k, v in transport.stats.items()}, links=transport.stats["links"],
                     transport_bytes=transport.nbytes)
    hidden = state.hidden
    if hidden is not None:
        # patches with nothing open to the scene: those touching another face read their pocket's
        # exact value (scene.contacts.pocket_irradiance), the rest (inside objects) only their emission
        pocket = (hidden.valid == 0) & (hidden.contact > 0)
        B[pocket] = emission[pocket] + rho[pocket] * hidden.pocket[pocket]
    timings["solve"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t_start
    stats.update(solver=state.solver, iterations=info.iterations, residual=info.residual,
                 converged=info.converged, rays=int(getattr(rays, "rays_cast", 0)), shadow_rays=int(cast),
                 peak_rss_bytes=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024, timings=timings)
    prog(1.0, "done")
    return Solution(emission, rho, direct, B, stats, info)


#: solve_tolerance never tightens the requested tolerance below this times 1 / (1 - rho_max): twice
#: the residual float32 products can resolve (solvers.monitor.Monitor.floor)
TIGHTEST_TOLERANCE = 2e-6


def solve_tolerance(tol, e, first_bounce, rho_max=0.0):
    """The solvers' tolerance for a requested `tol`. Their residual is relative to ||e||, which a
    small bright emitter dominates (a 0.1 m lamp square of 2000 W/m^2 in a room: the walls were left
    1% short at tol 1e-4). Where the first bounce rho F e is smaller than e, the tolerance shrinks by
    that ratio, so the residual is tol relative to the light the surfaces reflect; never below
    TIGHTEST_TOLERANCE / (1 - rho_max) (nor above tol)."""
    full = np.linalg.norm(e, axis=0)
    live = full > 0
    if not live.any():
        return tol
    ratio = float(np.min(np.linalg.norm(first_bounce, axis=0)[live] / full[live]))
    tightest = TIGHTEST_TOLERANCE / max(1e-3, 1.0 - rho_max)
    return float(max(tol * min(ratio, 1.0), min(tol, tightest)))


def _pairwise_direct(scene, patches, rays, rng, state):
    """Direct light of the pairwise path: light_samples x light_samples stratified points per patch."""
    if not scene.lights:
        return np.zeros((len(patches), 3)), 0
    pts, w = stratified_points(patches.corners, state.light_samples, rng)
    nrm = np.broadcast_to(patches.normal[:, None], pts.shape)
    escaped = state.escaped
    if escaped is None and any(isinstance(light, Sky) for light in scene.lights):
        escaped, _ = hemisphere_probe(patches, rays.tracer, rays.owner, state.eps, state.sky_rays, rng)
        state.escaped = escaped
    return patch_direct(scene.lights, [], pts, nrm, w, rays, rng, state.light_samples, escaped)
