"""The visible fraction of a sampled surface from receiving points, by shadow rays (a ratio estimator)."""
import numpy as np

from ..util.arrays import dot


def visible_ratio(x, n, o, y, ny, rays, eps):
    """Visible fraction (N,) of a surface from points x (N,3) with normals n, by shadow rays from
    the lifted origins o to its sample points y (N,S,3) (normals ny, lifted by eps), weighted by
    the point-to-point kernel cos cos / r^2: a ratio estimator, exact where the surface is wholly
    visible or wholly hidden. Returns (fraction, its estimated variance (N,), rays cast)."""
    v = y - x[:, None]
    r2 = dot(v, v)
    w = np.maximum(dot(v, n[:, None]), 0.0) * np.maximum(-dot(v, ny), 0.0) / np.maximum(r2 * r2, 1e-300)
    live = w > 0
    vis = np.zeros(w.shape)
    oo = np.broadcast_to(o[:, None], y.shape)
    vis[live] = rays.visible(oo[live], (y + eps * ny)[live])
    ws = w.sum(axis=1)
    safe = np.where(ws > 0, ws, 1.0)
    frac = np.where(ws > 0, (w * vis).sum(axis=1) / safe, 0.0)
    var = (w * w * (vis - frac[:, None]) ** 2).sum(axis=1) / (safe * safe)
    return frac, var, int(live.sum())
