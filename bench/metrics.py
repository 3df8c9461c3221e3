"""Per-corner error measures against a per-corner reference (pure NumPy, no bpy).

Every value array is (L,3) RGB, one row per face corner, in any one unit (the benchmarks use exitant
radiance B / pi). |x| below is the Euclidean norm of an RGB row; rms_c over a set C of corners is
sqrt(sum_{c in C} x_c^2 / |C|). All errors are ratios (0.01 = 1%), hence unit-free.

* per-corner error of values v against reference r over C:
      E(C) = rms_c |v_c - r_c|  /  rms_c |r_c|
  C = all corners of an object, or all compared corners of all objects pooled ("all").
* lit corners of an object: |r_c| > 0.05 * rms_c |r| over that object ("where the light reaches");
  E_lit = E over those corners (pooled over objects for "all", each object keeping its own threshold).
* object mean error: |m(v) - m(r)| / |m(r)| with m(x) = sum_c w_c x_c / sum_c w_c, w = corner areas
  (each face's area shared equally by its corners; "area-weighted") or w = 1 ("corner-weighted").
* reference noise: the reference is the mean of S >= 2 independent seeds s_k. Over C, the noise of
  one seed is  N_1(C) = sqrt( sum_c sum_k |s_kc - mean_c|^2 / (S - 1) / |C| ) / rms_c |mean_c|
  (for S = 2: rms_c |s_0 - s_1| / sqrt(2) / rms_c |mean|) and the noise of the mean is
  N_mean = N_1 / sqrt(S).
* noise-corrected error: E_corr = sqrt(max(E^2 - N_mean^2, 0)), valid because the reference's noise
  is independent of v and adds in quadrature to E^2 (same denominator). It is flagged unresolved
  when E^2 < 2 N_mean^2 (the measured error is mostly the reference's own noise).
"""
import numpy as np

LIT_FRACTION = 0.05


def _norm(a):
    return np.linalg.norm(np.asarray(a, dtype=np.float64), axis=-1)


def rms(x):
    """sqrt(mean(x^2)) of a 1-D array (0 for an empty one)."""
    x = np.asarray(x, dtype=np.float64)
    return float(np.sqrt(np.mean(x * x))) if x.size else 0.0


def lit_mask(ref, fraction=LIT_FRACTION):
    """(L,) bool: corners where |ref| exceeds `fraction` of rms |ref| over all of ref's corners."""
    n = _norm(ref)
    return n > fraction * rms(n)


def per_corner_error(value, ref, mask=None):
    """E = rms_c |value - ref| / rms_c |ref| over the corners selected by mask (all if None)."""
    d, r = _norm(np.asarray(value) - np.asarray(ref)), _norm(ref)
    if mask is not None:
        d, r = d[mask], r[mask]
    den = rms(r)
    return rms(d) / den if den > 0 else float("nan")


def mean_error(value, ref, weights=None, mask=None):
    """|m(value) - m(ref)| / |m(ref)|, m = weighted mean over corners (weights None: 1 per corner)."""
    v, r = np.asarray(value, float), np.asarray(ref, float)
    w = np.ones(len(r)) if weights is None else np.asarray(weights, float)
    if mask is not None:
        v, r, w = v[mask], r[mask], w[mask]
    mv, mr = (w[:, None] * v).sum(0) / w.sum(), (w[:, None] * r).sum(0) / w.sum()
    return float(np.linalg.norm(mv - mr) / np.linalg.norm(mr))


def _noise_sq(seeds):
    """(L,) per-corner squared noise of ONE seed, sum_k |s_k - mean|^2 / (S-1), and the mean (L,3)."""
    s = np.asarray(seeds, dtype=np.float64)
    if s.ndim != 3 or s.shape[0] < 2:
        raise ValueError("need (S,L,3) seeds with S >= 2")
    m = s.mean(axis=0)
    return ((s - m) ** 2).sum(axis=(0, 2)) / (s.shape[0] - 1), m


def reference_noise(seeds, mask=None):
    """(N_1, N_mean): relative noise of one seed and of the seeds' mean (module docstring)."""
    q, m = _noise_sq(seeds)
    r = _norm(m)
    if mask is not None:
        q, r = q[mask], r[mask]
    den = rms(r)
    n1 = float(np.sqrt(q.mean()) / den) if den > 0 and q.size else float("nan")
    return n1, n1 / np.sqrt(np.asarray(seeds).shape[0])


def corrected(error, noise):
    """(E_corr, resolved): sqrt(max(E^2 - noise^2, 0)) and whether E^2 >= 2 noise^2."""
    e2, n2 = error * error, noise * noise
    return float(np.sqrt(max(e2 - n2, 0.0))), bool(e2 >= 2.0 * n2)


def _pooled(values, refs, masks):
    num = sum(float((_norm(values[k] - refs[k])[masks[k]] ** 2).sum()) for k in refs)
    den = sum(float((_norm(refs[k])[masks[k]] ** 2).sum()) for k in refs)
    return float(np.sqrt(num / den)) if den > 0 else float("nan")


def _pooled_noise(seeds, masks):
    num = den = 0.0
    S = None
    for k, s in seeds.items():
        q, m = _noise_sq(s)
        S = np.asarray(s).shape[0]
        num += float(q[masks[k]].sum())
        den += float((_norm(m)[masks[k]] ** 2).sum())
    n1 = float(np.sqrt(num / den)) if den > 0 else float("nan")
    return n1, n1 / np.sqrt(S)


def compare(values, ref_seeds, weights=None, objects=None):
    """Per-corner comparison of {name: (L,3)} values against {name: (S,L,3)} reference seeds (the
    reference is their mean). weights: {name: (L,)} corner areas for the area-weighted mean error.
    Returns {name or "all": {"error", "error_lit", "noise", "noise_lit", "corrected", "corrected_lit",
    "resolved", "resolved_lit", "mean_error_area", "mean_error_corner", "corners", "lit_corners"}}
    where noise* are N_mean of the reference over the same corners and "all" pools every object."""
    names = list(objects or ref_seeds)
    refs = {k: np.asarray(ref_seeds[k], float).mean(axis=0) for k in names}
    vals = {k: np.asarray(values[k], float) for k in names}
    seeds = {k: ref_seeds[k] for k in names}
    every = {k: np.ones(len(refs[k]), bool) for k in names}
    lit = {k: lit_mask(refs[k]) for k in names}
    out = {}
    for k in names:
        e, el = per_corner_error(vals[k], refs[k]), per_corner_error(vals[k], refs[k], lit[k])
        n, nl = reference_noise(seeds[k])[1], reference_noise(seeds[k], lit[k])[1]
        w = None if weights is None else weights[k]
        out[k] = _row(e, el, n, nl, len(refs[k]), int(lit[k].sum()))
        out[k]["mean_error_area"] = mean_error(vals[k], refs[k], w) if w is not None else float("nan")
        out[k]["mean_error_corner"] = mean_error(vals[k], refs[k])
    e, el = _pooled(vals, refs, every), _pooled(vals, refs, lit)
    n, nl = _pooled_noise(seeds, every)[1], _pooled_noise(seeds, lit)[1]
    out["all"] = _row(e, el, n, nl, sum(len(refs[k]) for k in names), sum(int(lit[k].sum()) for k in names))
    out["all"]["mean_error_area"] = rms([out[k]["mean_error_area"] for k in names])     # rms over objects
    out["all"]["mean_error_corner"] = rms([out[k]["mean_error_corner"] for k in names])
    return out


def _row(e, el, n, nl, corners, lit_corners):
    c, ok = corrected(e, n)
    cl, okl = corrected(el, nl)
    return {"error": e, "error_lit": el, "noise": n, "noise_lit": nl, "corrected": c, "corrected_lit": cl,
            "resolved": ok, "resolved_lit": okl, "corners": corners, "lit_corners": lit_corners}


def format_table(result, title=""):
    """Text table of compare()'s result, percentages."""
    lines = [title] if title else []
    lines.append(f"  {'object':<12} {'corners':>7} {'error':>7} {'corr.':>7} {'lit':>7} {'lit cor':>7} "
                 f"{'ref nz':>7} {'mean(A)':>8} {'mean(c)':>8}")
    for k, r in result.items():
        flag = "" if r["resolved"] else " (unresolved: ~ reference noise)"
        lines.append(f"  {k:<12} {r['corners']:>7d} {100 * r['error']:6.2f}% {100 * r['corrected']:6.2f}% "
                     f"{100 * r['error_lit']:6.2f}% {100 * r['corrected_lit']:6.2f}% {100 * r['noise']:6.2f}% "
                     f"{100 * r['mean_error_area']:7.2f}% {100 * r['mean_error_corner']:7.2f}%{flag}")
    return "\n".join(lines)
