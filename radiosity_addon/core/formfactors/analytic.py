"""Form factors "analytic" (exact contour kernel, no occlusion) and "raycast" (kernel x visibility)."""
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..util import threads
from ..util.sampling import PatchSampler
from .pairs import PairIntegrator


def make_visibility(tracer, patches, eps, tries=4):
    """visibility(origins, r, s, rng) -> (N,) 0/1: is a random point of patch s visible from the origin?

    origins: (N,3) points on patch r, or None to draw them at random on r too. Endpoints are drawn
    where the pair can exchange light (each in front of the other's plane), redrawing up to
    `tries` times, so visibility is estimated over the same region the clipped kernel integrates.
    Endpoints are lifted by eps along their normals: no self-hits, while a gap wider than eps
    still blocks."""
    n, c = patches.normal, patches.centroid
    sampler = PatchSampler(patches.corners)

    def valid(o, y, nr, ns):
        d = y - o
        return (_dot(d, nr) > 0) & (_dot(d, ns) < 0)

    def visibility(origins, r, s, rng):
        fixed = origins is not None
        nr, ns = n[r], n[s]
        o = origins.copy() if fixed else sampler.sample(r, rng)
        y = sampler.sample(s, rng)
        ok = valid(o, y, nr, ns)
        bad = np.flatnonzero(~ok)
        for attempt in range(tries + 1):
            if bad.size == 0:
                break
            if attempt == tries:        # last resort: centroids
                y[bad] = c[s[bad]]
                if not fixed:
                    o[bad] = c[r[bad]]
            else:
                y[bad] = sampler.sample(s[bad], rng)
                if not fixed:
                    o[bad] = sampler.sample(r[bad], rng)
            good = valid(o[bad], y[bad], nr[bad], ns[bad])
            ok[bad[good]] = True
            bad = bad[~good]
        vis = np.zeros(len(r))
        o = o[ok] + eps * nr[ok]
        d = y[ok] + eps * ns[ok] - o
        dist = np.sqrt(_dot(d, d))
        d /= np.maximum(dist, 1e-300)[:, None]
        vis[ok] = ~tracer.occluded(o, d, dist * (1 - 1e-6))
        return vis
    return visibility


def _dot(a, b):
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def pair_form_factors(patches, scale, progress, visibility=None, rays_per_pair=1, seed=0, workers=None):
    """Dense F (P,P) float32 from the pairwise integrator; returns (F, stats).

    Row blocks run on `workers` threads (NumPy and embree release the GIL for most of the work);
    each block draws from its own generator seeded by (seed, block), so the result does not
    depend on thread timing."""
    P = len(patches)
    F = np.zeros((P, P), dtype=np.float32)
    integ = PairIntegrator(patches, scale, visibility, rays_per_pair)
    row_block = max(1, min(P, 1_000_000 // max(P, 1)))
    blocks = [(b, i0, min(P, i0 + row_block)) for b, i0 in enumerate(range(0, P, row_block))]
    area = patches.area
    stop = threading.Event()

    def run(block):
        b, i0, i1 = block
        if stop.is_set():
            return 0, 0, 0
        rng = np.random.default_rng([seed, 7, b])
        r, s = integ.candidate_pairs(i0, i1)
        evals = 0
        if r.size:
            G, evals = integ.integrate(r, s, rng)
            F[r, s] = G / area[r]
            F[s, r] = G / area[s]
        return int(r.size), evals, (i1 - i0) * (P - 1) - (i0 + i1 - 1) * (i1 - i0) // 2   # sum of P-1-i

    workers = workers or threads.workers()
    total_pairs = P * (P - 1) / 2 or 1
    done = n_pairs = n_evals = 0
    with ThreadPoolExecutor(max_workers=workers) as pool:
        try:
            for k, e, d in pool.map(run, blocks):
                n_pairs += k
                n_evals += e
                done += d
                progress(done / total_pairs, "form factors")
        except BaseException:
            stop.set()
            raise
    return F, {"pairs": int(n_pairs), "kernel_evaluations": int(n_evals), "threads": workers}
