"""Per-corner error of the corpus (pure NumPy): issue 18's relative error, noise-corrected, on top of
bench/metrics.py.

For one object, values v (L,3) and reference seeds s (S,L,3) with mean r and corner areas w:

* floor = 0.05 * |m(r)|, m = the area-weighted mean RGB of the object (bench/metrics.py LIT_FRACTION
  of the object's mean: the reference is clipped below there, so a corner in deep shadow counts
  against its object's typical brightness, not against its own near-zero value);
* per-corner error e_c = |v_c - r_c| / max(|r_c|, floor)    (|.|: Euclidean norm of the RGB row);
* the reference's own noise at the corner, of one seed n1_c = sqrt(q_c) / max(|r_c|, floor) with q_c
  bench/metrics.py's per-corner one-seed variance, and of the mean of the seeds n_c = n1_c / sqrt(S);
* rms = sqrt(max(rms_c(e)^2 - rms_c(n)^2, 0)) (noise-corrected as bench/metrics.py corrected(); flagged
  unresolved when rms_c(e)^2 < 2 rms_c(n)^2); p95, p99 and the share of corners over 10% are of e
  itself (not corrected);
* mean error (signed) = (sum m(v) - sum m(r)) / sum m(r), sums over the RGB channels;
* pooled over a scene's objects: the same over all their corners, each with its own object's floor.

Cycles' time at equal error, estimated without another bake: a Cycles bake of N samples has per-corner
error rms_c(n1) * sqrt(S_ref / N) (unbiased, adaptive sampling off), so it matches the add-on's rms at
N = S_ref * (rms_c(n1) / rms)^2 samples, in about t_seed * N / S_ref seconds (t_seed: the reference's
mean time per seed, measured under the load recorded in its meta; scene sync not separated).
"""
import numpy as np

import metrics  # bench/metrics.py

FLOOR = 0.05
BAD = 0.10


def object_terms(value, seeds, weights):
    """Per-corner arrays of one object: e (error), n (noise of the mean), n1 (noise of one seed), den,
    and the area-weighted means of value and reference (RGB)."""
    s = np.asarray(seeds, dtype=np.float64)
    q, r = metrics._noise_sq(s)
    v = np.asarray(value, dtype=np.float64)
    w = np.ones(len(r)) if weights is None else np.asarray(weights, dtype=np.float64)
    w = np.where(np.isfinite(w) & (w > 0), w, 0.0)
    if w.sum() <= 0:
        w = np.ones(len(r))
    mr = (w[:, None] * r).sum(0) / w.sum()
    mv = (w[:, None] * v).sum(0) / w.sum()
    den = np.maximum(np.linalg.norm(r, axis=1), FLOOR * np.linalg.norm(mr))
    den = np.where(den > 0, den, 1.0)
    n1 = np.sqrt(q) / den
    return {"e": np.linalg.norm(v - r, axis=1) / den, "n": n1 / np.sqrt(s.shape[0]), "n1": n1, "den": den,
            "mean_value": mv, "mean_ref": mr, "ref": r}


def summarize(terms):
    """rms (noise-corrected), raw rms, noise, p95, p99, share over 10%, resolved, of one object's terms
    or of a list of them (pooled); mean error when one object."""
    ts = terms if isinstance(terms, list) else [terms]
    e = np.concatenate([t["e"] for t in ts])
    n = np.concatenate([t["n"] for t in ts])
    n1 = np.concatenate([t["n1"] for t in ts])
    raw, noise = metrics.rms(e), metrics.rms(n)
    corr, resolved = metrics.corrected(raw, noise)
    out = {"rms": corr, "rms_raw": raw, "noise": noise, "noise_seed": metrics.rms(n1),
           "p95": float(np.percentile(e, 95)) if e.size else float("nan"),
           "p99": float(np.percentile(e, 99)) if e.size else float("nan"),
           "max": float(e.max()) if e.size else float("nan"),
           "over_10": float((e > BAD).mean()) if e.size else float("nan"),
           "n_over_10": int((e > BAD).sum()), "corners": int(e.size), "resolved": resolved,
           "noise_p99": float(np.percentile(n, 99)) if n.size else float("nan")}
    if not isinstance(terms, list):
        mv, mr = terms["mean_value"], terms["mean_ref"]
        out["mean_error"] = float((mv.sum() - mr.sum()) / mr.sum()) if mr.sum() > 0 else float("nan")
        out["mean_value"], out["mean_ref"] = mv.tolist(), mr.tolist()
        out["dark_reference"] = bool(mr.sum() <= 0)          # Cycles reads 0 everywhere: nothing to compare
    return out


def cycles_equal_error(pooled, ref_meta):
    """(seconds, samples) of a Cycles bake with the add-on's noise-corrected rms (module docstring),
    or (None, None) when the add-on's error is not resolved against the reference's noise."""
    e = pooled["rms"]
    if not pooled["resolved"] or e <= 0:
        return None, None
    ratio = (pooled["noise_seed"] / e) ** 2
    t_seed = float(np.mean(ref_meta["seconds"]))
    return t_seed * ratio, ref_meta["samples"] * ratio


def worst(terms, value, k=10):
    """Indices of the k worst corners of one object (largest e), worst first."""
    e = terms["e"]
    k = min(k, len(e))
    idx = np.argpartition(-e, k - 1)[:k] if k else np.array([], int)
    return idx[np.argsort(-e[idx])]
