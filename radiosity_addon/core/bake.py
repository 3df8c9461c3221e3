"""bake(): the radiosity pipeline and its Result. Solve coarse, gather fine:

1. elements: every face cut into convex pieces no larger than the patch size;
2. patches (the unknowns): element sides grouped by clusters.cluster, so the solve's size follows
   the scene's extent, not its tessellation (form_factors "auto"/"montecarlo"); the pairwise methods
   ("analytic", "raycast", "hemicube") keep one patch per element of a uniform subdivision;
3. form factors, direct light at the patches, solve;
4. Result.irradiance_at(points, normals): the final gather at any surface point (gather.py).

Quantities (linear RGB, per patch unless named face_* or *_at):
- radiosity B, W/m^2: light leaving a patch's side (exitance). Blender/Cycles radiance is B / pi.
- irradiance H, W/m^2: light arriving at that side; B = emission + reflectance * H.
- direct_irradiance: the part of H that comes straight from lights and the sky (emitting surfaces
  reach it through the form factors, exact ones for small emitters).
"""
import resource
import time
import warnings

import numpy as np

from .clusters import PatchSet, cluster, face_side_means, single
from .contacts import Contacts
from .direct import hemisphere_probe, patch_direct
from .elements import make_elements
from .errors import InvalidScene, RadiosityWarning, SceneTooLarge
from .formfactors import METHODS, NEEDS_RAYS, compute_transport
from .formfactors.clustered import clustered_form_factors
from .gather import Gather, NearRadiosity
from . import hierarchy
from .hierarchy import LinkTransport, link_transport
from .lighting import bright_emitters, bright_for_gather, exact_light_columns
from .lights import Sky
from .patches import auto_patch_size, count_patches, subdivide
from .progress import Progress
from .refine import light_signature
from .rays import backend_available, make_tracer
from .sampling import stratified_points
from .scene import Scene
from .solvers import SOLVERS
from .tracing import ElementRays
from .transport import (CLOSED_LOSS, Transport, balance, check_elements, check_memory, memory_cap, row_targets,
                        symmetrize)

FORM_FACTORS = ("auto",) + METHODS
TRANSPORTS = ("auto", "dense", "hierarchical")
#: transport="auto" is dense up to this many patches and hierarchical beyond (when the solver allows)
AUTO_HIERARCHICAL_PATCHES = 12000
#: Methods that solve on clusters of element sides (the others need one convex patch per element).
CLUSTERED = ("auto", "montecarlo")

DEFAULTS = dict(rays_per_pair=None, hemicube_resolution=128, rays_per_patch=256, light_samples=4,
                sky_rays=256, probe_rays=64, ray_backend="auto", max_memory=None, max_iterations=None,
                preview=None, gather_rays=768, gather_light_samples=128, gather_error=0.05)

#: Visibility rays a raycast bake spends on distant pairs when rays_per_pair is None.
RAY_BUDGET = 3e6
#: Contact tolerance in ray epsilons: face sides closer than this touch.
CONTACT_EPS = 4.0
#: Sky rays (a 3 x 3 stratified grid) at each point where a gather ray reads a near side
#: (gather.NearRadiosity): the share of the sky it sees is read there, not averaged over the side's
#: patch (0: only the direct light is read there)
NEAR_SKY_RAYS = 9


class Result:
    """Output of bake(); see the module docstring for units. Re-solve with relight(); gather at any
    point with irradiance_at() / radiosity_at()."""

    def __init__(self, scene, elements, layout, patches, transport, context, emission, reflectance, direct,
                 radiosity, stats, solve_info):
        self.scene = scene
        self.elements = elements                  # convex pieces (patches.Patches)
        self.layout = layout                      # clusters.PatchSet: element sides -> patches
        self.patches = patches                    # the solve's patches (PatchSet, or Patches)
        self.transport = transport
        self._context = context
        self.emission = emission                  # (P,3) W/m^2
        self.reflectance = reflectance            # (P,3)
        self.direct_irradiance = direct           # (P,3) W/m^2
        self.radiosity = radiosity                # (P,3) W/m^2
        self.irradiance = direct + transport.matvec(radiosity)
        self.stats = stats
        self.solve_info = solve_info
        self._gather = None

    @property
    def patch_face(self):
        return self.patches.face

    @property
    def patch_area(self):
        return self.patches.area

    @property
    def patch_visible_area(self):
        """(P,) m^2 of each patch that is open to the scene: its area less the parts buried inside
        objects or touching another face (clustered patches; the full area for pairwise ones)."""
        return self.transport.area

    def _face_mean(self, values, side=0):
        """Area-weighted mean of per-patch values over each face's elements on `side`."""
        return face_side_means(values, self.layout, self.scene.n_faces)[:, side]

    @property
    def face_radiosity(self):
        """(F,3) area-weighted mean of B over each face's front side."""
        return self._face_mean(self.radiosity)

    @property
    def face_irradiance(self):
        return self._face_mean(self.irradiance)

    @property
    def face_radiosity_back(self):
        """(F,3) the same for the back side of two-sided faces (0 for one-sided faces)."""
        return self._face_mean(self.radiosity, side=1)

    # ------------------------------------------------------------------ final gather
    def gatherer(self):
        """The Gather that irradiance_at uses (built once, on first use)."""
        if self._gather is None:
            ctx = self._context
            if ctx["rays"] is None:
                _ensure_rays(self.scene, self.elements, ctx)
            lay = self.layout
            side_b = np.where((lay.side_patch >= 0)[..., None], self.radiosity[np.maximum(lay.side_patch, 0)], 0.0)
            emitters, _ = bright_emitters(self.scene, self.elements, lay)
            emitters = bright_for_gather(emitters, lay, self.radiosity)
            sky = [l.radiance for l in self.scene.lights if isinstance(l, Sky)]
            near = NearRadiosity(self.scene, self.elements, lay, side_b,
                                 [l for l in self.scene.lights if not isinstance(l, Sky)], emitters,
                                 self._direct_without_sky(emitters), ctx["rays"], sky=sky[0] if sky else None,
                                 patch_sky=ctx.get("escaped"), sky_rays=NEAR_SKY_RAYS)
            self._gather = Gather(self.scene, self.elements, ctx["rays"], ctx["contacts"], side_b,
                                  self.scene.lights, emitters, ctx["gather_rays"], ctx["gather_light_samples"],
                                  ctx["gather_error"], near=near)
        return self._gather

    def _direct_without_sky(self, emitters):
        """(P,3) W/m^2 each patch received from lights and small emitters in the solve (no sky)."""
        D = self.direct_irradiance.copy()
        escaped = self._context.get("escaped")
        for light in self.scene.lights:
            if isinstance(light, Sky) and escaped is not None:
                D -= (np.pi * escaped)[:, None] * light.radiance[None]
        cols = np.unique(np.concatenate([em.patch for em in emitters])) if emitters else np.zeros(0, dtype=np.int64)
        if cols.size:
            D += self.transport.columns(cols) @ self.emission[cols]
        return np.maximum(D, 0.0)

    def irradiance_at(self, points, normals, faces=None, return_valid=False, progress=None, target_error=None,
                      rays=None):
        """(N,3) W/m^2 arriving at the front (the side `normals` points to) of surface points (N,3),
        computed at each point: direct light with exact visibility, the final gather from the
        solution (gather.py). faces: (N,) face index of each point, or -1 / None for points on no
        face; with it, points touching another face face to face read that face's radiosity and the
        ray origin is lifted along the face's own normal. return_valid: also return (N,) bool, False
        for points that lie inside an object (most of their rays reach one-sided backs).
        target_error: the adaptive gather's target for this call (default: the bake's gather_error;
        inf: one pass of gather_rays rays). rays: this call's first-pass rays per point (default the
        bake's gather_rays)."""
        x, n, f = _points(points, normals, faces, self.scene.n_faces)
        H, valid = self.gatherer().irradiance(x, n, f, seed=self._context["seed"], progress=progress,
                                              target_error=target_error, rays=rays)
        return (H, valid) if return_valid else H

    def radiosity_at(self, points, normals, faces, return_valid=False, progress=None, target_error=None,
                     rays=None):
        """(N,3) W/m^2 leaving surface points on faces (N,): the face's emission on that side plus its
        reflectance times irradiance_at (Blender radiance: divide by pi). target_error, rays: as for
        irradiance_at."""
        x, n, f = _points(points, normals, faces, self.scene.n_faces)
        if (f < 0).any():
            raise InvalidScene("radiosity_at needs the face of every point (a face index >= 0)")
        H, valid = self.irradiance_at(x, n, f, return_valid=True, progress=progress, target_error=target_error,
                                      rays=rays)
        side = (np.einsum("ij,ij->i", n, self.scene.face_normal[f]) < 0)
        side = side.astype(np.int64)
        B = self.scene.side_emission(f, side) + self.scene.side_reflectance(f, side) * H
        return (B, valid) if return_valid else B

    def relight(self, emission=None, lights=None, reflectance=None, solver=None, tolerance=None,
                progress=None, preview=None):
        """A new Result for new per-face emission, lights or reflectance, re-using the form factors.

        Arguments left as None keep this result's values."""
        scene = self.scene
        keep_back = reflectance is None and emission is None
        new_scene = Scene(scene.vertices, scene.faces,
                          scene.reflectance if reflectance is None else reflectance,
                          scene.emission if emission is None else emission,
                          scene.lights if lights is None else lights, two_sided=scene.two_sided,
                          back_reflectance=scene.back_reflectance if keep_back else None,
                          back_emission=scene.back_emission if keep_back else None)
        ctx = dict(self._context)
        if solver is not None:
            ctx["solver"] = solver
        if tolerance is not None:
            ctx["tolerance"] = tolerance
        ctx["preview"] = preview
        layout = _relayout(new_scene, self.elements, self.layout)
        patches = layout if isinstance(self.patches, PatchSet) else self.patches
        return _light_and_solve(new_scene, self.elements, layout, patches, self.transport, ctx,
                                Progress(progress), dict(self.stats), time.perf_counter())


def _points(points, normals, faces, n_faces):
    x = np.asarray(points, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3 or n.shape != x.shape:
        raise InvalidScene(f"points and normals must both have shape (N,3), got {x.shape} and {n.shape}")
    if not (np.isfinite(x).all() and np.isfinite(n).all()):
        raise InvalidScene("points and normals must be finite")
    length = np.linalg.norm(n, axis=1)
    if (length == 0).any():
        raise InvalidScene(f"normal {int(np.flatnonzero(length == 0)[0])} is the zero vector")
    if faces is None:
        f = np.full(len(x), -1, dtype=np.int64)
    else:
        f = np.asarray(faces, dtype=np.int64).reshape(-1)
        if f.shape != (len(x),) or (f >= n_faces).any() or (f < -1).any():
            raise InvalidScene(f"faces must hold one face index (or -1) per point, in -1..{n_faces - 1}")
    return x, n / length[:, None], f


def _relayout(scene, elements, layout):
    """The same grouping with the patch reflectance and emission of a new scene."""
    lay = PatchSet(**{k: getattr(layout, k) for k in layout.__dataclass_fields__})
    e, s = lay.members[:, 0], lay.members[:, 1]
    a = elements.area[e]
    mp = lay.member_patch
    f = elements.face[e]
    P = len(lay)
    for name, per_side in (("reflectance", scene.side_reflectance(f, s)), ("emission", scene.side_emission(f, s))):
        v = np.stack([np.bincount(mp, weights=a * per_side[:, c], minlength=P) for c in range(3)], axis=1)
        setattr(lay, name, v / lay.area[:, None])
    return lay


def bake(scene, patch_size=None, form_factors="auto", solver="gauss_seidel", tolerance=1e-4, seed=0,
         progress=None, transport="auto", **options):
    """Compute radiosity for `scene`. See docs/core.md for every option.

    patch_size: patch size in metres (None: about 2000 patches over the scene).
    form_factors: "auto" (= "montecarlo": cosine-weighted rays between clustered patches),
    "analytic", "raycast" or "hemicube" (one patch per element of a uniform subdivision).
    solver: "direct", "jacobi", "gauss_seidel", "southwell" or "conjugate_gradient".
    transport: "dense" (every patch pair in a P x P matrix), "hierarchical" (sparse links to
    patches and clusters of patches, refined where the light varies: hierarchy.py; clustered form
    factors and the jacobi / gauss_seidel solvers only) or "auto" (dense up to
    AUTO_HIERARCHICAL_PATCHES patches, hierarchical beyond, where the solver allows).
    progress: callable(fraction, message); returning False cancels (raises Cancelled).
    options: rays_per_pair, hemicube_resolution (128), rays_per_patch (256), light_samples (4),
    sky_rays (256), probe_rays (64), ray_backend ("auto", "embree", "mathutils"), max_memory,
    max_iterations, preview (callable(B (P,3), patches) after every solver iteration), gather_rays
    (768 final-gather rays per point at first), gather_light_samples (128 per soft light per point at
    first), gather_error (0.05: points whose estimated error is larger are gathered again with 4x
    the samples, up to 4096 rays; 1 switches the refinement off).
    """
    t_start = time.perf_counter()
    unknown = set(options) - set(DEFAULTS)
    if unknown:
        raise InvalidScene(f"unknown bake option(s) {sorted(unknown)}; known: {sorted(DEFAULTS)}")
    opts = {**DEFAULTS, **options}
    _validate(scene, form_factors, solver, tolerance, opts)
    _validate_transport(transport, form_factors, solver)
    prog = Progress(progress)
    timings = {}
    clustered = form_factors in CLUSTERED
    method = "montecarlo" if clustered else form_factors
    if not clustered and scene.two_sided.any():
        raise InvalidScene(f"form_factors={form_factors!r} needs one-sided faces ({int(scene.two_sided.sum())} "
                           "are two-sided); use form_factors='auto' or pass each side as its own face")
    if method in NEEDS_RAYS or scene.lights or clustered:
        if not backend_available(opts["ray_backend"]):
            make_tracer(np.zeros((1, 3, 3)), opts["ray_backend"])          # raises the clear error

    t = time.perf_counter()
    prog(0.0, "subdividing into patches")
    if patch_size is None:
        patch_size = auto_patch_size(scene)
    elif not (isinstance(patch_size, (int, float)) and np.isfinite(patch_size) and patch_size > 0):
        raise InvalidScene(f"patch_size must be a positive length in metres or None, got {patch_size!r}")
    if clustered:
        check_elements(count_patches(scene, patch_size), opts["max_memory"])   # bounds make_elements' count
        elements = make_elements(scene, patch_size)
        rays = ElementRays(scene, elements, opts["ray_backend"])
        layout = cluster(scene, elements, patch_size, light_signature(scene, elements, rays, patch_size, seed))
        patches = layout
        hier = transport == "hierarchical" or (
            transport == "auto" and solver in hierarchy.SOLVERS and len(layout) > AUTO_HIERARCHICAL_PATCHES)
        need = _check_links(len(layout), opts) if hier else check_memory(len(layout), solver, opts["max_memory"])
    else:
        hier = False
        need = check_memory(count_patches(scene, patch_size), solver, opts["max_memory"])
        elements = subdivide(scene, patch_size)
        layout = single(scene, elements)
        patches = elements
    timings["patches"] = time.perf_counter() - t

    t = time.perf_counter()
    eps = scene.ray_epsilon
    ctx = dict(rays=None, contacts=None, eps=eps, seed=seed, solver=solver, tolerance=tolerance,
               light_samples=opts["light_samples"], sky_rays=opts["sky_rays"], clustered=clustered,
               max_iterations=opts["max_iterations"], ray_backend=opts["ray_backend"], preview=opts["preview"],
               gather_rays=opts["gather_rays"], gather_light_samples=opts["gather_light_samples"],
               gather_error=opts["gather_error"])
    if clustered:
        ctx["rays"], ctx["contacts"] = rays, Contacts(scene, CONTACT_EPS * eps)
    elif backend_available(opts["ray_backend"]):         # only "analytic" without lights does without
        _ensure_rays(scene, elements, ctx)
    rays, contacts = ctx["rays"], ctx["contacts"]
    timings["ray_scene"] = time.perf_counter() - t
    t = time.perf_counter()
    if clustered:
        F, info = clustered_form_factors(scene, elements, layout, rays, contacts, opts["rays_per_patch"], seed,
                                         prog.sub(0.02, 0.8), sparse=hier)
        prog(0.8, "form factors to small emitters")
        emitters, _ = bright_emitters(scene, elements, layout)
        smp = info["samples"]
        args = (emitters, smp["points"], smp["normals"], smp["valid"], rays, np.random.default_rng([seed, 3]))
        if hier:
            prog(0.82, "cluster tree and links")
            transport = link_transport(scene, elements, layout, info, _visible_area(layout, info), args)
        else:
            exact_light_columns(F, _visible_area(layout, info), *args)
            transport = _finish_clustered(F, layout, info)
        ctx["samples"], ctx["escaped"] = info["samples"], info["escaped"]
        ctx["hidden"] = {"valid": info["valid"], "contact": info["contact"], "pocket": info["pocket"]}
    else:
        transport, ctx["escaped"] = _pairwise(method, scene, elements, rays, eps, seed, opts, prog)
    timings["form_factors"] = time.perf_counter() - t

    stats = {
        "n_patches": len(patches), "n_elements": len(elements), "patch_size": float(patch_size),
        "form_factors": method, "transport": "hierarchical" if hier else "dense",
        "ray_backend": getattr(rays, "name", None), "ray_epsilon": eps,
        "memory_estimate_bytes": need, "transport_bytes": transport.nbytes,
        "contact_pieces": len(contacts) if contacts is not None else 0,
        **{f"ff_{k}": v for k, v in transport.stats.items() if k != "method"},
    }
    if method == "raycast":
        stats["rays_per_pair"] = transport.stats.get("rays_per_pair")
    stats["timings"] = timings
    return _light_and_solve(scene, elements, layout, patches, transport, ctx, prog.sub(0.85, 1.0), stats, t_start)


def _pairwise(method, scene, patches, rays, eps, seed, opts, prog):
    """Transport of the pairwise methods on one patch per element, and the escaped fraction."""
    tracer = rays.tracer if rays is not None else None
    tri_owner = rays.owner if rays is not None else None
    rng = np.random.default_rng(seed)
    escaped = closed = None
    has_sky = any(isinstance(light, Sky) for light in scene.lights)
    if tracer is not None and (method in ("analytic", "raycast") or has_sky):
        prog(0.02, "probing hemispheres")
        n_probe = max(opts["probe_rays"], opts["sky_rays"]) if has_sky else opts["probe_rays"]
        escaped, closed = hemisphere_probe(patches, tracer, tri_owner, eps, n_probe, rng)
        if escaped.any():       # an opening anywhere: a probe can miss a small hole, so no row is
            closed[:] = False   # trusted to be closed (at rho 0.99 a 0.3% row error costs 30%)
    rays_per_pair = opts["rays_per_pair"]
    if rays_per_pair is None:          # about half of all pairs can see each other
        rays_per_pair = int(np.clip(RAY_BUDGET / max(1.0, 0.25 * len(patches) ** 2), 1, 8))
    transport = compute_transport(method, patches, scene.scale, eps, prog.sub(0.03, 0.85), tracer, tri_owner, seed,
                                  rays_per_pair, opts["hemicube_resolution"], opts["rays_per_patch"], closed)
    transport.stats["rays_per_pair"] = rays_per_pair if method == "raycast" else None
    return transport, escaped


def _check_links(n_patches, opts):
    """Raise SceneTooLarge before tracing when even the hierarchy's links would not fit."""
    need = hierarchy.link_memory(n_patches, opts["rays_per_patch"])
    cap = memory_cap(opts["max_memory"])
    if cap is not None and need > cap:
        raise SceneTooLarge(
            f"{n_patches} patches need about {need / 2**30:.1f} GiB for the hierarchical transport's links, but "
            f"only {cap / 2**30:.1f} GiB may be used; increase patch_size or lower rays_per_patch")
    return need


def _visible_area(layout, info):
    return np.maximum(layout.area * info["valid"], 1e-9 * layout.area)


def _finish_clustered(F, layout, info):
    """Reciprocity and row balance of the clustered rays' F (see transport.symmetrize / balance)."""
    area = _visible_area(layout, info)
    n = info["rays_per_patch"] * np.maximum(info["valid"], 1e-9)
    target = row_targets(F.sum(axis=1, dtype=np.float64), n, info["closed"])
    symmetrize(F, area)
    raw = F.sum(axis=1, dtype=np.float64)
    change, iters = balance(F, area, target)
    rows = F.sum(axis=1, dtype=np.float64)
    stats = {"rays_per_patch": info["rays_per_patch"], "row_sum_raw_max": float(raw.max()),
             "row_sum_max": float(rows.max()), "row_sum_min": float(rows.min()),
             "closed_patches": int(info["closed"].sum()), "balance_change": change, "balance_iterations": iters,
             "valid_share_min": float(info["valid"].min()), "lost_max": float(info["lost"].max())}
    return Transport(F, area, "montecarlo", stats)


def _light_and_solve(scene, elements, layout, patches, transport, ctx, prog, stats, t_start):
    timings = dict(stats.get("timings", {}))
    rng = np.random.default_rng([ctx["seed"], 1])
    if not scene.has_light():
        warnings.warn("scene has no emitters and no lights: radiosity is zero everywhere",
                      RadiosityWarning, stacklevel=3)
    if scene.lights and ctx["rays"] is None:            # relit with lights after a ray-free bake
        _ensure_rays(scene, elements, ctx)
    rays, clustered = ctx["rays"], ctx["clustered"]
    t = time.perf_counter()
    prog(0.0, "direct light")
    if clustered:
        smp = ctx["samples"]
        w = smp["valid"].astype(np.float64)
        w /= np.maximum(w.sum(axis=1, keepdims=True), 1)
        direct, cast = patch_direct(scene.lights, [], smp["points"], smp["normals"], w, rays, rng,
                                    ctx["light_samples"], ctx["escaped"])
    else:
        direct, cast = _pairwise_direct(scene, patches, rays, rng, ctx)
    timings["direct_light"] = time.perf_counter() - t

    rho = layout.reflectance
    emission = layout.emission
    e = emission + rho * direct
    t = time.perf_counter()
    tol = solve_tolerance(ctx["tolerance"], e, rho * transport.matvec(e), float(rho.max()) if rho.size else 0.0)
    stats["solve_tolerance"] = tol

    def on_iteration(k, res, B):
        # residual falls from about 1 to tol: show log-progress along the way
        frac = float(np.clip(np.log(np.clip(res, tol, 1.0)) / np.log(tol), 0.0, 1.0))
        prog(0.1 + 0.9 * frac, f"solving ({ctx['solver']}, iteration {k}, residual {res:.2e})")
        if ctx.get("preview") is not None:
            ctx["preview"](B, patches)

    kwargs = {"tol": tol, "callback": on_iteration}
    if ctx["max_iterations"]:
        kwargs["maxiter"] = ctx["max_iterations"]
    B, info = transport.solve(ctx["solver"], rho, e, **kwargs)
    if isinstance(transport, LinkTransport):            # links refined during the solve
        stats.update({f"ff_{k}": v for k, v in transport.stats.items()}, links=transport.stats["links"],
                     transport_bytes=transport.nbytes)
    hidden = ctx.get("hidden")
    if hidden is not None:
        # patches with nothing open to the scene: those touching another face read their pocket's
        # exact value (contacts.pocket_irradiance), the rest (inside objects) only their emission
        pocket = (hidden["valid"] == 0) & (hidden["contact"] > 0)
        B[pocket] = emission[pocket] + rho[pocket] * hidden["pocket"][pocket]
    timings["solve"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t_start
    stats.update(solver=ctx["solver"], iterations=info.iterations, residual=info.residual,
                 converged=info.converged, rays=int(getattr(rays, "rays_cast", 0)), shadow_rays=int(cast),
                 peak_rss_bytes=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024, timings=timings)
    prog(1.0, "done")
    return Result(scene, elements, layout, patches, transport, ctx, emission, rho, direct, B, stats, info)


#: solve_tolerance never tightens the requested tolerance below this times 1 / (1 - rho_max): twice
#: the residual float32 products can resolve (solvers._Monitor.floor)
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


def _ensure_rays(scene, elements, ctx):
    ctx["rays"] = ElementRays(scene, elements, ctx["ray_backend"])
    ctx["contacts"] = Contacts(scene, CONTACT_EPS * ctx["eps"])


def _pairwise_direct(scene, patches, rays, rng, ctx):
    """Direct light of the pairwise path: light_samples x light_samples stratified points per patch."""
    if not scene.lights:
        return np.zeros((len(patches), 3)), 0
    pts, w = stratified_points(patches.corners, ctx["light_samples"], rng)
    nrm = np.broadcast_to(patches.normal[:, None], pts.shape)
    escaped = ctx.get("escaped")
    if escaped is None and any(isinstance(light, Sky) for light in scene.lights):
        escaped, _ = hemisphere_probe(patches, rays.tracer, rays.owner, ctx["eps"], ctx["sky_rays"], rng)
        ctx["escaped"] = escaped
    return patch_direct(scene.lights, [], pts, nrm, w, rays, rng, ctx["light_samples"], escaped)


def _validate_transport(transport, form_factors, solver):
    if transport not in TRANSPORTS:
        raise InvalidScene(f"unknown transport {transport!r}; choose from " + ", ".join(TRANSPORTS))
    if transport == "hierarchical":
        if form_factors not in CLUSTERED:
            raise InvalidScene(f"transport='hierarchical' links clustered patches: it needs form_factors 'auto' or "
                               f"'montecarlo', not {form_factors!r}")
        if solver not in hierarchy.SOLVERS:
            raise InvalidScene(f"transport='hierarchical' solves with " + " or ".join(hierarchy.SOLVERS)
                               + f", not {solver!r} (which needs the dense matrix)")


def _validate(scene, form_factors, solver, tolerance, opts):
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
