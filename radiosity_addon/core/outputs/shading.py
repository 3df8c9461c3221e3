"""What a shown point (a corner, a texel's sub-sample) shows, from the irradiance H arriving there.

contents:
- "RADIANCE" (the default): exitance B = emission + reflectance x H in W/m^2 (radiance B/pi: what
  Cycles shows, a DIFFUSE bake with Direct, Indirect and Colour, plus the surface's own emission).
- "LIGHT": H alone, i.e. what a white diffuse surface there would leave (radiance H/pi: Cycles'
  DIFFUSE bake with Direct and Indirect and without Colour); no emission. A game engine multiplies
  it by its own albedo.

Textures: where a polygon's reflectance comes from an image (MeshTextures), a point's reflectance is
the image's colour at the point (its UV interpolated across the triangle, through the texture's
mapping, wrapped by its extension), times the material's factor; the solve keeps face means.

Image convention (Blender's image.pixels): texels (H,W,3) linear RGB, row 0 the bottom (v = 0);
pixel (i, j) covers u in [i/W, (i+1)/W], v in [j/H, (j+1)/H].
"""
from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidScene

CONTENTS = ("RADIANCE", "LIGHT")
#: Texture.box: half-extents (image texels) up to which a box reads one point, and up to which it
#: reads BOX_SAMPLES^2 filtered points (beyond: the exact mean of the texels it covers)
POINT_FOOTPRINT, SAT_FOOTPRINT = 0.02, 2.0
BOX_SAMPLES = 4
INTERPOLATIONS = ("Linear", "Closest", "Cubic", "Smart")
EXTENSIONS = ("REPEAT", "EXTEND", "CLIP", "MIRROR")


@dataclass
class Texture:
    """An image on a material's colour: reflectance(uv) = scale x texel colour at transform(uv).

    texels (H,W,3) RGB as stored (linear, or sRGB-encoded with `srgb`), kept as float32; scale (3,)
    the material's factor (its reflectance over the image's mean colour); transform (2,3) affine map from mesh UV to image UV (a Mapping node), identity
    by default; interpolation as Blender's Image Texture ("Cubic" and "Smart" are read as "Linear");
    extension: "REPEAT" wraps, "EXTEND" clamps to the edge, "CLIP" is black outside [0,1], "MIRROR"
    reflects; uv_layer: index of the UV layer it reads in MeshTextures.uv; srgb: the texels are
    sRGB-encoded (an 8-bit image): filtered as they are, then made linear, as Cycles does."""
    texels: np.ndarray
    scale: np.ndarray = field(default_factory=lambda: np.ones(3))
    transform: np.ndarray = field(default_factory=lambda: np.eye(2, 3))
    interpolation: str = "Linear"
    extension: str = "REPEAT"
    uv_layer: int = 0
    srgb: bool = False
    #: the summed-area table, computed once and shared by the copies dataclasses.replace makes
    _shared: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        self.texels = np.asarray(self.texels, dtype=np.float32)     # (a 4k image: 200 MB as float32)
        if self.texels.ndim != 3 or self.texels.shape[2] < 3 or min(self.texels.shape[:2]) < 1:
            raise InvalidScene("Texture.texels must be an (H,W,3) array")
        self.texels = self.texels[..., :3]
        self.scale = np.asarray(self.scale, dtype=np.float64).reshape(3)
        self.transform = np.asarray(self.transform, dtype=np.float64).reshape(2, 3)
        if self.interpolation not in INTERPOLATIONS or self.extension not in EXTENSIONS:
            raise InvalidScene(f"Texture: interpolation {self.interpolation!r} or extension {self.extension!r} unknown")

    def image_uv(self, uv):
        """(m,2) image coordinates of mesh UVs (m,2)."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        return uv @ self.transform[:, :2].T + self.transform[:, 2]

    def colour(self, uv):
        """(m,3) texel colour at mesh UVs (m,2), filtered as the node filters it (no scale)."""
        st = self.image_uv(uv)
        H, W = self.texels.shape[:2]
        x, y = st[:, 0] * W, st[:, 1] * H
        if self.interpolation == "Closest":
            out = self._fetch(np.floor(x).astype(np.int64), np.floor(y).astype(np.int64))
        else:                       # bilinear between the four texel centres around the point
            x0, y0 = np.floor(x - 0.5), np.floor(y - 0.5)
            fx, fy = (x - 0.5 - x0)[:, None], (y - 0.5 - y0)[:, None]
            i, j = x0.astype(np.int64), y0.astype(np.int64)
            out = ((1 - fy) * ((1 - fx) * self._fetch(i, j) + fx * self._fetch(i + 1, j))
                   + fy * ((1 - fx) * self._fetch(i, j + 1) + fx * self._fetch(i + 1, j + 1)))
        if self.srgb:
            out = srgb_to_linear(out)
        if self.extension == "CLIP":
            outside = (st < 0).any(axis=1) | (st > 1).any(axis=1)
            out[outside] = 0.0
        return out

    def _fetch(self, i, j):
        """(m,3) texels at integer columns i, rows j (m,), outside the image by the extension."""
        H, W = self.texels.shape[:2]
        if self.extension == "REPEAT":
            i, j = i % W, j % H
        elif self.extension == "MIRROR":
            i, j = _mirror(i, W), _mirror(j, H)
        else:                       # EXTEND (CLIP is cut after filtering, its border clamped)
            i, j = np.clip(i, 0, W - 1), np.clip(j, 0, H - 1)
        return self.texels[j, i]

    def box(self, uv, half):
        """(m,3) colour averaged over boxes of mesh UVs: centres uv (m,2), half-extents half (m,2)
        (a texel's footprint, Texels.footprint), as a bake that samples the box evenly reads it: a
        box within POINT_FOOTPRINT image texels reads colour() at its centre, one up to
        SAT_FOOTPRINT the mean of colour() at BOX_SAMPLES^2 points, a larger one the mean of the
        image texels (linear) it covers, each by its share (exact, from a summed-area table;
        "REPEAT" tiles the image, "MIRROR" tiles it mirrored, "EXTEND" and "CLIP" keep the part
        inside the image, "CLIP" counting the rest black)."""
        uv, half = np.asarray(uv, dtype=np.float64).reshape(-1, 2), np.asarray(half, dtype=np.float64).reshape(-1, 2)
        H, W = self.texels.shape[:2]
        h = np.abs(half) @ np.abs(self.transform[:, :2]).T * (W, H)            # half-extents in texels
        reach = h.max(axis=1)
        out = self.colour(uv)
        mid = np.flatnonzero((reach > POINT_FOOTPRINT) & (reach <= SAT_FOOTPRINT))
        if mid.size:                       # the filtered image at BOX_SAMPLES^2 points of the box
            g = (np.arange(BOX_SAMPLES) + 0.5) / BOX_SAMPLES * 2 - 1
            grid = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)     # (k,2) in [-1,1]
            pts = uv[mid, None] + grid[None] * half[mid, None]
            out[mid] = self.colour(pts.reshape(-1, 2)).reshape(len(mid), -1, 3).mean(axis=1)
        big = np.flatnonzero(reach > SAT_FOOTPRINT)
        if big.size:                       # many texels: their exact mean (summed-area table)
            st = self.image_uv(uv[big])
            x, y = st[:, 0] * W, st[:, 1] * H
            out[big] = self._box_mean(x - h[big, 0], x + h[big, 0], y - h[big, 1], y + h[big, 1])
        return out

    def _box_mean(self, x0, x1, y0, y1):
        """(m,3) mean linear colour of the image (texels constant over their squares) over the boxes
        [x0,x1] x [y0,y1] in texel units."""
        H, W = self.texels.shape[:2]
        area = (x1 - x0) * (y1 - y0)
        if self.extension in ("EXTEND", "CLIP"):
            x0, x1, y0, y1 = np.clip(x0, 0, W), np.clip(x1, 0, W), np.clip(y0, 0, H), np.clip(y1, 0, H)
            inside = (x1 - x0) * (y1 - y0)
            if self.extension == "EXTEND":
                area = inside
        total = self._integral(x1, y1) - self._integral(x0, y1) - self._integral(x1, y0) + self._integral(x0, y0)
        return total / np.maximum(area, 1e-300)[:, None]

    def _integral(self, x, y):
        """(m,3) integral of the tiled linear image over [0,x] x [0,y] (texel units, any x, y): the
        table is periodic in the image (MIRROR: in the image and its mirror images, twice the size)."""
        sat = self._sat()
        H, W = sat.shape[0] - 1, sat.shape[1] - 1
        qx, qy = np.floor(x / W), np.floor(y / H)
        rx, ry = x - qx * W, y - qy * H

        def at(px, py):                    # bilinear in the table: exact for piecewise constant texels
            i0 = np.clip(np.floor(px).astype(np.int64), 0, W - 1)
            j0 = np.clip(np.floor(py).astype(np.int64), 0, H - 1)
            fx, fy = (px - i0)[:, None], (py - j0)[:, None]
            return ((1 - fx) * (1 - fy) * sat[j0, i0] + fx * (1 - fy) * sat[j0, i0 + 1]
                    + (1 - fx) * fy * sat[j0 + 1, i0] + fx * fy * sat[j0 + 1, i0 + 1])
        full_w, full_h = np.full_like(x, W, dtype=np.float64), np.full_like(y, H, dtype=np.float64)
        return ((qx * qy)[:, None] * sat[H, W] + qx[:, None] * at(full_w, ry) + qy[:, None] * at(rx, full_h)
                + at(rx, ry))

    def _sat(self):
        """(H+1, W+1, 3) summed-area table of the linear texels, for MIRROR of the (2H, 2W) image with
        its mirror images (one period of the mirrored tiling); cached and shared by copies."""
        key = "sat mirrored" if self.extension == "MIRROR" else "sat"
        sat = self._shared.get(key)
        if sat is None:
            lin = srgb_to_linear(self.texels) if self.srgb else self.texels
            if self.extension == "MIRROR":
                lin = np.concatenate([lin, lin[:, ::-1]], axis=1)
                lin = np.concatenate([lin, lin[::-1]], axis=0)
            sat = np.zeros((lin.shape[0] + 1, lin.shape[1] + 1, 3))
            sat[1:, 1:] = lin
            np.cumsum(sat, axis=0, out=sat)
            np.cumsum(sat, axis=1, out=sat)
            self._shared[key] = sat
        return sat

    def reflectance(self, uv, half=None):
        """(m,3) reflectance at mesh UVs (m,2), averaged over the boxes of half-extents `half` (m,2)
        if given."""
        return (self.colour(uv) if half is None else self.box(uv, half)) * self.scale


def srgb_to_linear(c):
    """sRGB-encoded values in [0, 1] -> linear (the IEC 61966-2-1 curve)."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((np.maximum(c, 0.04045) + 0.055) / 1.055) ** 2.4)


def _mirror(i, n):
    period = np.mod(i, 2 * n)
    return np.where(period < n, period, 2 * n - 1 - period)


@dataclass
class MeshTextures:
    """The textures of one mesh's polygons. uv (K,L,2): the UV layers the textures read, per corner
    of the mesh (L corners, the mesh's corner order); poly_texture (n_polys,) int: the texture of each
    polygon (index into textures), -1 for polygons whose reflectance is a plain colour."""
    uv: np.ndarray
    poly_texture: np.ndarray
    textures: list

    def __post_init__(self):
        self.uv = np.asarray(self.uv, dtype=np.float64).reshape(len(self.uv), -1, 2)
        self.poly_texture = np.asarray(self.poly_texture, dtype=np.int64)

    def reflectance(self, poly, uv, half=None):
        """(m,3) reflectance at points on polygons poly (m,) with UVs uv (K,m,2) (every layer), NaN
        on polygons without a texture; half (K,m,2): the boxes to average over (Texture.box), or None."""
        poly = np.asarray(poly, dtype=np.int64)
        out = np.full((len(poly), 3), np.nan)
        tex = self.poly_texture[poly]
        for k, texture in enumerate(self.textures):
            sel = np.flatnonzero(tex == k)
            if sel.size:
                box = None if half is None else half[texture.uv_layer][sel]
                out[sel] = texture.reflectance(uv[texture.uv_layer][sel], box)
        return out

    def corner_reflectance(self, corner_poly):
        """(L,3) reflectance at the mesh's corners (NaN where the polygon has no texture)."""
        return self.reflectance(corner_poly, self.uv)


def shown(contents, H, emission, reflectance, point_reflectance=None):
    """(m,3) W/m^2 a point shows (module docstring): H (m,3) irradiance, emission and reflectance
    (m,3) of its face's side, point_reflectance (m,3) or None: the texture's there (NaN: none)."""
    if contents == "LIGHT":
        return np.array(H, dtype=np.float64, copy=True)
    if point_reflectance is not None:
        reflectance = np.where(np.isnan(point_reflectance), reflectance, point_reflectance)
    return emission + reflectance * H


def check_contents(contents):
    if contents not in CONTENTS:
        raise InvalidScene(f"contents must be one of {CONTENTS}, not {contents!r}")
    return contents
