"""Built-in scenes: the Cornell box and closed test enclosures (metres, front faces inward).

Each builder returns (Scene, groups) where groups maps a surface name to its face indices.
"""
import numpy as np

from radiosity_addon.core import Scene

WHITE = (0.73, 0.73, 0.73)
RED = (0.63, 0.065, 0.05)
GREEN = (0.14, 0.45, 0.09)


class _Builder:
    def __init__(self):
        self.vertices, self.faces, self.rho, self.emit, self.groups = [], [], [], [], {}

    def add(self, poly, rho, emission=(0, 0, 0), group=None, facing_point=None, away_from=None):
        """Add polygon (n,3), flipping it so its normal faces `facing_point` (or away from `away_from`)."""
        poly = np.asarray(poly, dtype=np.float64)
        nvec = np.cross(poly, np.roll(poly, -1, axis=0)).sum(axis=0)
        c = poly.mean(axis=0)
        if facing_point is not None and nvec @ (np.asarray(facing_point) - c) < 0:
            poly = poly[::-1]
        if away_from is not None and nvec @ (c - np.asarray(away_from)) < 0:
            poly = poly[::-1]
        start = len(self.vertices)
        self.vertices.extend(poly.tolist())
        self.faces.append(list(range(start, start + len(poly))))
        self.rho.append(rho)
        self.emit.append(emission)
        if group:
            self.groups.setdefault(group, []).append(len(self.faces) - 1)
        return len(self.faces) - 1

    def scene(self, lights=()):
        return Scene(np.array(self.vertices), self.faces, np.array(self.rho, float), np.array(self.emit, float),
                     lights), {k: np.array(v) for k, v in self.groups.items()}


# Cornell Program of Computer Graphics data, millimetres, y up
_FLOOR = [(552.8, 0, 0), (0, 0, 0), (0, 0, 559.2), (549.6, 0, 559.2)]
_BACK = [(549.6, 0, 559.2), (0, 0, 559.2), (0, 548.8, 559.2), (556, 548.8, 559.2)]
_GREEN = [(0, 0, 559.2), (0, 0, 0), (0, 548.8, 0), (0, 548.8, 559.2)]
_RED = [(552.8, 0, 0), (549.6, 0, 559.2), (556, 548.8, 559.2), (556, 548.8, 0)]
_SHORT_TOP = [(130, 165, 65), (82, 165, 225), (240, 165, 272), (290, 165, 114)]
_TALL_TOP = [(423, 330, 247), (265, 330, 296), (314, 330, 456), (472, 330, 406)]
_LIGHT_X, _LIGHT_Z, _CEIL_Y = (213.0, 343.0), (227.0, 332.0), 548.8
#: Cycles "Emission strength 50" light: radiance 50 W/(m^2 sr), exitance 50 pi W/m^2.
CORNELL_LIGHT_RADIANCE = 50.0


def cornell_box(light_radiance=CORNELL_LIGHT_RADIANCE, white=WHITE, red=RED, green=GREEN):
    """The Cornell box in metres, open at the front; the light fills a 130 x 105 mm hole in the
    ceiling. Groups: floor, ceiling, back, red, green, short_block, tall_block, light."""
    b = _Builder()
    mm = 0.001
    inside = np.array([278.0, 274.4, 279.6]) * mm
    P = lambda pts: np.array(pts, dtype=np.float64) * mm
    b.add(P(_FLOOR), white, group="floor", facing_point=inside)
    b.add(P(_BACK), white, group="back", facing_point=inside)
    b.add(P(_GREEN), green, group="green", facing_point=inside)
    b.add(P(_RED), red, group="red", facing_point=inside)      # bent by 0.8 mm: within tolerance
    (x0, x1), (z0, z1), y = _LIGHT_X, _LIGHT_Z, _CEIL_Y
    for xa, xb, za, zb in ((0, 556, 0, z0), (0, 556, z1, 559.2), (0, x0, z0, z1), (x1, 556, z0, z1)):
        b.add(P([(xa, y, za), (xb, y, za), (xb, y, zb), (xa, y, zb)]), white, group="ceiling", facing_point=inside)
    b.add(P([(x0, y, z0), (x1, y, z0), (x1, y, z1), (x0, y, z1)]), (0, 0, 0),
          emission=np.full(3, np.pi * light_radiance) * np.ones(3), group="light", facing_point=inside)
    for name, top, h in (("short_block", _SHORT_TOP, 165.0), ("tall_block", _TALL_TOP, 330.0)):
        top = np.array(top, dtype=np.float64)
        centre = np.append(top.mean(axis=0)[[0]], [h / 2, top.mean(axis=0)[2]])
        b.add(P(top), white, group=name, away_from=P(centre))
        for k in range(4):
            a, c = top[k], top[(k + 1) % 4]
            side = [a, c, (c[0], 0, c[2]), (a[0], 0, a[2])]
            b.add(P(side), white, group=name, away_from=P(centre))
    return b.scene()


def closed_box(size=(1.0, 1.0, 1.0), reflectance=0.5, emission=1.0, occluders=()):
    """Axis-aligned closed box [0,sx]x[0,sy]x[0,sz], faces inward, uniform reflectance and emission.

    occluders: (lo, hi) corner pairs of axis-aligned boxes inside, faces outward, same materials.
    Groups: walls, occluders."""
    b = _Builder()
    rho = np.ones(3) * reflectance
    em = np.ones(3) * emission
    lo, hi = np.zeros(3), np.asarray(size, dtype=np.float64)
    for poly in _box_faces(lo, hi):
        b.add(poly, rho, em, group="walls", facing_point=(lo + hi) / 2)
    for olo, ohi in occluders:
        olo, ohi = np.asarray(olo, float), np.asarray(ohi, float)
        for poly in _box_faces(olo, ohi):
            b.add(poly, rho, em, group="occluders", away_from=(olo + ohi) / 2)
    return b.scene()


def _box_faces(lo, hi):
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    return [
        [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0)],
        [(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)],
        [(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)],
        [(x0, y1, z0), (x1, y1, z0), (x1, y1, z1), (x0, y1, z1)],
        [(x0, y0, z0), (x0, y1, z0), (x0, y1, z1), (x0, y0, z1)],
        [(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)],
    ]


def icosphere_interior(subdivisions=2, radius=1.0, reflectance=0.5, emission=1.0):
    """Triangulated sphere with faces pointing inward (towards the centre)."""
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
         (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11),
         (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, float) / np.linalg.norm(p) for p in v]
    for _ in range(subdivisions):
        cache, nf = {}, []

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]
        for a, b_, c in f:
            ab, bc, ca = mid(a, b_), mid(b_, c), mid(c, a)
            nf += [(a, ab, ca), (b_, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    V = np.array(verts) * radius
    faces = [tri[::-1] for tri in f]  # outward CCW -> reverse to face inward
    nfaces = len(faces)
    return Scene(V, faces, np.full((nfaces, 3), reflectance), np.full((nfaces, 3), emission)), \
        {"sphere": np.arange(nfaces)}
