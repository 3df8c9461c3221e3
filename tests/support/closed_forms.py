"""Truth for the tests and benchmarks, independent of the engine (not shipped in the add-on):
closed-form form factors from the literature (Howell's catalog; Siegel & Howell), a rectangle's
solid angle, and an exact segment-against-box occlusion test for hard shadows.

The form factors are dimensionless fractions F(1 -> 2) of the energy leaving surface 1 that
reaches surface 2.
"""
import numpy as np


def parallel_rectangles(a, b, c):
    """Directly opposed parallel a x b rectangles at gap c. Unit squares, c = 1: 0.199825."""
    X, Y = a / c, b / c
    return 2 / (np.pi * X * Y) * (
        0.5 * np.log((1 + X**2) * (1 + Y**2) / (1 + X**2 + Y**2))
        + X * np.sqrt(1 + Y**2) * np.arctan(X / np.sqrt(1 + Y**2))
        + Y * np.sqrt(1 + X**2) * np.arctan(Y / np.sqrt(1 + X**2))
        - X * np.arctan(X) - Y * np.arctan(Y))


def perpendicular_rectangles(l, w, h):
    """Surface 1 (width w) to surface 2 (height h), perpendicular, sharing an edge of length l.
    Unit squares: 0.200044."""
    W, H = w / l, h / l
    return 1 / (np.pi * W) * (
        W * np.arctan(1 / W) + H * np.arctan(1 / H) - np.sqrt(H**2 + W**2) * np.arctan(1 / np.sqrt(H**2 + W**2))
        + 0.25 * (np.log((1 + W**2) * (1 + H**2) / (1 + W**2 + H**2))
                  + W**2 * np.log(W**2 * (1 + W**2 + H**2) / ((1 + W**2) * (W**2 + H**2)))
                  + H**2 * np.log(H**2 * (1 + W**2 + H**2) / ((1 + H**2) * (W**2 + H**2)))))


def coaxial_discs(r1, r2, L):
    """Disc of radius r1 to the coaxial parallel disc of radius r2 at distance L. r1 = r2 = L: 0.381966."""
    R1, R2 = r1 / L, r2 / L
    S = 1 + (1 + R2**2) / R1**2
    return 0.5 * (S - np.sqrt(S**2 - 4 * (r2 / r1) ** 2))


def point_to_parallel_rectangle(x0, x1, y0, y1, c):
    """Differential area at the origin (facing +z) to the rectangle [x0,x1] x [y0,y1] at height c
    facing it: superposition of the corner formula
    F(a, b) = 1/(2 pi) [a/A atan(b/A) + b/B atan(a/B)], A = sqrt(a^2 + c^2), B = sqrt(b^2 + c^2)."""
    def corner(x, y):
        a, b = abs(x), abs(y)
        A, B = np.hypot(a, c), np.hypot(b, c)
        return np.sign(x) * np.sign(y) * (a / A * np.arctan(b / A) + b / B * np.arctan(a / B)) / (2 * np.pi)
    return corner(x1, y1) - corner(x0, y1) - corner(x1, y0) + corner(x0, y0)


def point_to_polygons(x, n, polys):
    """(P,) Lambert's contour integral: the unoccluded form factor from a point x (unit normal n) to
    each planar polygon of polys (P,k,3) (a repeated corner pads a shorter one), wholly above x's
    horizon and counter-clockwise seen from where it emits."""
    r = np.asarray(polys, float) - np.asarray(x, float)
    a, b = r, np.roll(r, -1, axis=1)
    c = np.cross(a, b)
    cn = np.linalg.norm(c, axis=-1)
    cos = (a * b).sum(-1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    edge = np.where(cn > 0, np.arccos(np.clip(cos, -1, 1)) * (c @ np.asarray(n, float)) / np.where(cn > 0, cn, 1), 0.0)
    return -edge.sum(-1) / (2 * np.pi)


def wall_foot_from_floor(floor_b, height, far=40.0, n=200001):
    """Irradiance at height `height` on a wall standing on an infinite floor, from the floor alone:
    the integral over the distance t from the wall of floor_b(t) t h / (2 (t^2 + h^2)^1.5) (the
    kernel of an infinite strip parallel to the wall), by trapezoids on a geometric grid to `far`."""
    t = np.geomspace(1e-6, far, n)
    k = floor_b(t) * t * height / (2 * (t * t + height * height) ** 1.5)
    return ((k[1:] + k[:-1]) * np.diff(t)).sum() / 2


def wall_foot_errors(result, wall_face, truth, heights, n=40, seed=3):
    """{height: (n,) H / truth(height) - 1} at n points of a wall in the plane y = 0 (facing +y, x in
    -5..5) at each height, gathered by result.irradiance_at on face `wall_face`."""
    rng = np.random.default_rng(seed)
    out = {}
    for h in heights:
        x = np.zeros((n, 3))
        x[:, 0], x[:, 2] = rng.uniform(-5, 5, n), h
        H = result.irradiance_at(x, np.tile([0.0, 1.0, 0.0], (n, 1)), faces=np.full(n, wall_face))[:, 0]
        out[h] = H / truth(h) - 1
    return out


def rectangle_solid_angle_from_corner(a, b, h):
    """Solid angle of an a x b rectangle seen from height h above one corner."""
    return np.arctan(a * b / (h * np.sqrt(a * a + b * b + h * h)))


def segment_hits_box(p, q, lo, hi):
    """(N,) True where the segment p -> q (N,3) passes through the box (slab test). A segment
    parallel to a slab (a zero component) misses unless it runs between that slab's planes."""
    d = q - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (lo - p) / d, (hi - p) / d
    tmin = np.nanmax(np.where(np.isfinite(t0), np.minimum(t0, t1), -np.inf), axis=1)
    tmax = np.nanmin(np.where(np.isfinite(t0), np.maximum(t0, t1), np.inf), axis=1)
    beside = ((d == 0) & ((p <= lo) | (p >= hi))).any(axis=1)
    return (tmax > tmin) & (tmax > 1e-9) & (tmin < 1 - 1e-9) & ~beside
