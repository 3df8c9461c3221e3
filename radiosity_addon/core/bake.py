"""bake(): the radiosity pipeline. Solve coarse, gather fine:

1. elements: every face cut into convex pieces no larger than the patch size;
2. patches (the unknowns): element sides grouped by clusters.cluster, so the solve's size follows
   the scene's extent, not its tessellation (form_factors "auto"/"montecarlo"); the pairwise methods
   ("analytic", "raycast", "hemicube") keep one patch per element of a uniform subdivision;
3. form factors, direct light at the patches, solve;
4. Result.irradiance_at(points, normals): the final gather at any surface point (core.gather).

Units and conventions of the result: result.py.
"""
import time

import numpy as np

from .discretize.clusters import cluster
from .discretize.elements import make_elements
from .discretize.patchset import single
from .discretize.signature import light_signature, refine_crevices
from .discretize.uniform import auto_patch_size, count_patches, subdivide
from .errors import InvalidScene, SceneTooLarge
from .formfactors import NEEDS_RAYS
from .formfactors.clustered import clustered_form_factors
from .formfactors.pairwise import compute_transport
from .light.selection import bright_emitters, exact_light_columns
from .light.sources import Sky
from .options import CLUSTERED, validate, validate_transport, with_defaults
from .progress import Progress
from .rays.backends import backend_available, make_tracer
from .rays.element_rays import ElementRays
from .rays.hemisphere import hemisphere_probe
from .result import Result
from .scene.contacts import Contacts
from .solution import light_and_solve
from .state import CONTACT_EPS, BakeState, Hidden
from .transport import hierarchical
from .transport.dense import Transport, balance, row_targets, symmetrize
from .transport.hierarchical import link_memory, link_transport
from .transport.memory import check_elements, check_memory, memory_cap

#: transport="auto" is dense up to this many patches and hierarchical beyond (when the solver allows)
AUTO_HIERARCHICAL_PATCHES = 12000
#: Visibility rays a raycast bake spends on distant pairs when rays_per_pair is None.
RAY_BUDGET = 3e6


def bake(scene, patch_size=None, form_factors="auto", solver="gauss_seidel", tolerance=1e-4, seed=0,
         progress=None, transport="auto", **options):
    """Compute radiosity for `scene`. See docs/core.md for every option.

    patch_size: patch size in metres (None: about 2000 patches over the scene).
    form_factors: "auto" (= "montecarlo": cosine-weighted rays between clustered patches),
    "analytic", "raycast" or "hemicube" (one patch per element of a uniform subdivision).
    solver: "direct", "jacobi", "gauss_seidel", "southwell" or "conjugate_gradient".
    transport: "dense" (every patch pair in a P x P matrix), "hierarchical" (sparse links to
    patches and clusters of patches, refined where the light varies: transport/hierarchical.py; clustered form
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
    opts = with_defaults(options)
    validate(scene, form_factors, solver, tolerance, opts)
    validate_transport(transport, form_factors, solver)
    prog = Progress(progress)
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
    state = BakeState(eps=scene.ray_epsilon, seed=seed, solver=solver, tolerance=tolerance,
                      light_samples=opts["light_samples"], sky_rays=opts["sky_rays"], clustered=clustered,
                      max_iterations=opts["max_iterations"], ray_backend=opts["ray_backend"],
                      preview=opts["preview"], gather_rays=opts["gather_rays"],
                      gather_light_samples=opts["gather_light_samples"], gather_error=opts["gather_error"])
    elements, layout, patches, hier, need = _discretize(scene, patch_size, clustered, transport, solver, opts, state)
    timings = {"patches": time.perf_counter() - t}

    t = time.perf_counter()
    if clustered:
        state.contacts = Contacts(scene, CONTACT_EPS * state.eps)
    elif backend_available(opts["ray_backend"]):         # only "analytic" without lights does without
        state.ensure_rays(scene, elements)
    timings["ray_scene"] = time.perf_counter() - t
    t = time.perf_counter()
    if clustered:
        transport = _clustered_transport(scene, elements, layout, state, opts, hier, prog)
    else:
        transport, state.escaped = _pairwise(method, scene, elements, state.rays, state.eps, seed, opts, prog)
    timings["form_factors"] = time.perf_counter() - t

    stats = _stats(patches, elements, patch_size, method, hier, state, need, transport)
    stats["timings"] = timings
    solution = light_and_solve(scene, elements, layout, patches, transport, state, prog.sub(0.85, 1.0), stats,
                               t_start)
    return Result(scene, elements, layout, patches, transport, state, solution)


def _discretize(scene, patch_size, clustered, transport, solver, opts, state):
    """Elements and patches; whether the transport is hierarchical, and the memory it needs. The
    clustered path builds its rays here (the light signature that clusters the patches traces them)."""
    if clustered:
        check_elements(count_patches(scene, patch_size), opts["max_memory"])   # bounds make_elements' count
        elements = make_elements(scene, patch_size)
        state.rays = ElementRays(scene, elements, opts["ray_backend"])
        layout = cluster(scene, elements, patch_size, light_signature(scene, elements, state.rays, patch_size,
                                                                      state.seed))
        hier = transport == "hierarchical" or (
            transport == "auto" and solver in hierarchical.SOLVERS and len(layout) > AUTO_HIERARCHICAL_PATCHES)
        if not hier:
            # elements in crevices (a gap behind a cabinet) are cut to the gap's width, and their
            # patches stay that fine: light falls off across a gap's depth within a few widths, and a
            # patch as large as the element carries the light of its mouth deep into it. (Not on the
            # hierarchical path yet: its links and memory budget are sized on the patches as they are.)
            elements, level, rays = refine_crevices(scene, elements, lambda els: ElementRays(
                scene, els, opts["ray_backend"]), state.seed, rays=state.rays)
            if level.any():
                state.rays = rays
                layout = cluster(scene, elements, patch_size,
                                 light_signature(scene, elements, state.rays, patch_size, state.seed), level)
        need = _check_links(len(layout), opts) if hier else check_memory(len(layout), solver, opts["max_memory"])
        return elements, layout, layout, hier, need
    need = check_memory(count_patches(scene, patch_size), solver, opts["max_memory"])
    elements = subdivide(scene, patch_size)
    return elements, single(scene, elements), elements, False, need


def _clustered_transport(scene, elements, layout, state, opts, hier, prog):
    """Form factors between clustered patches (dense or hierarchical), with exact columns for small
    emitters; keeps the rays' sample points, sky share and hidden shares in `state`."""
    seed = state.seed
    F, info = clustered_form_factors(scene, elements, layout, state.rays, state.contacts, opts["rays_per_patch"],
                                     seed, prog.sub(0.02, 0.8), sparse=hier)
    prog(0.8, "form factors to small emitters")
    emitters, _ = bright_emitters(scene, elements, layout, state.contacts)
    smp = info["samples"]
    args = (emitters, smp["points"], smp["normals"], smp["valid"], state.rays, np.random.default_rng([seed, 3]))
    if hier:
        prog(0.82, "cluster tree and links")
        transport = link_transport(scene, elements, layout, info, _visible_area(layout, info), args)
    else:
        exact_light_columns(F, _visible_area(layout, info), *args)
        transport = _finish_clustered(F, layout, info)
    state.samples, state.escaped = info["samples"], info["escaped"]
    state.hidden = Hidden(valid=info["valid"], contact=info["contact"], pocket=info["pocket"])
    return transport


def _stats(patches, elements, patch_size, method, hier, state, need, transport):
    stats = {
        "n_patches": len(patches), "n_elements": len(elements), "patch_size": float(patch_size),
        "form_factors": method, "transport": "hierarchical" if hier else "dense",
        "ray_backend": getattr(state.rays, "name", None), "ray_epsilon": state.eps,
        "memory_estimate_bytes": need, "transport_bytes": transport.nbytes,
        "contact_pieces": len(state.contacts) if state.contacts is not None else 0,
        **{f"ff_{k}": v for k, v in transport.stats.items() if k != "method"},
    }
    if method == "raycast":
        stats["rays_per_pair"] = transport.stats.get("rays_per_pair")
    return stats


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
                                  rays_per_pair, opts["hemicube_resolution"], closed)
    transport.stats["rays_per_pair"] = rays_per_pair if method == "raycast" else None
    return transport, escaped


def _check_links(n_patches, opts):
    """Raise SceneTooLarge before tracing when even the hierarchy's links would not fit."""
    need = link_memory(n_patches, opts["rays_per_patch"])
    cap = memory_cap(opts["max_memory"])
    if cap is not None and need > cap:
        raise SceneTooLarge(
            f"{n_patches} patches need about {need / 2**30:.1f} GiB for the hierarchical transport's links, but "
            f"only {cap / 2**30:.1f} GiB may be used; increase patch_size or lower rays_per_patch")
    return need


def _visible_area(layout, info):
    return np.maximum(layout.area * info["valid"], 1e-9 * layout.area)


def _finish_clustered(F, layout, info):
    """Reciprocity and row balance of the clustered rays' F (see transport.dense.symmetrize / balance)."""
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


