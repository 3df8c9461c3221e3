"""Lightmaps from texels (NumPy only, any thread): one object's image (texel_values), an object's
covered texels for an atlas (object_texels) and the atlas shared by several objects (Atlas). Values
are radiance B/pi (contents "LIGHT": H/pi; core.outputs.shading), float32; every texel an island
covers has its own value (one under an object or a contact reads the dark there, as in a Cycles
texture bake); only texels no island covers are
dilated from the covered ones, for margin_rings(margin) rings, the rest take the covered texels'
mean (mip levels do not darken)."""
from dataclasses import dataclass

import numpy as np

from .sides import _side_faces
from .texel_cache import COARSE
from .texel_values import dilate, texel_radiosity, texture_attributes
from .texels import rasterize, texel_inset


@dataclass
class Layout:
    """One object's lightmap as the worker needs it (NumPy only)."""
    name: str                 # object name
    part: object              # the Blender layer's MeshPart of the object (its evaluated mesh)
    size: int                 # pixels per side
    uv: np.ndarray            # (L,2) lightmap UV coordinates of the evaluated mesh's corners
    triangles: np.ndarray     # (T,3) corner indices of its loop triangles
    image: str = ""           # the image it is baked into: its own image or the atlas
    mesh: str = ""            # name_full of its mesh data (linked duplicates share one)


def margin_rings(margin):
    """Dilation rings: past the margin, enough for bilinear filtering and the first mip levels."""
    return max(4, 2 * int(margin) + 2)


def _gather(result, extracted, lay, sides, samples, progress, contents="RADIANCE", adaptive=True):
    """Texels of one object's UV layout and their gathered radiance ((H,W,3) float32, filled (H,W)):
    B/pi, or H/pi for contents "LIGHT"; a polygon with a texture (part.textures) reflects its colour.
    Polygons shown from the back (sides 1) are rasterised with their corner normals reversed, so
    that every point texel_radiosity places on them (also the finer ones where regions meet) lies
    on that side."""
    part = lay.part
    corner_poly = np.repeat(np.arange(part.n_polys), part.loop_total)
    sides = np.asarray(sides, dtype=np.int64)
    poly_face, normals = part.poly_face, part.corner_normal
    if (sides == 1).any():
        back_faces, _ = _side_faces(extracted, part, 1)
        poly_face = np.where(sides == 1, back_faces, part.poly_face)
        normals = np.where((sides[corner_poly] == 1)[:, None], -np.asarray(normals), normals)
    textures = getattr(part, "textures", None)
    tx = rasterize(lay.uv, part.corner_pos, normals, corner_poly, lay.triangles, lay.size, lay.size,
                   samples=samples, inset=texel_inset(result.scene), attributes=texture_attributes(textures))
    stats = {}
    B, filled = texel_radiosity(result, tx, poly_face, progress, part.poly_reflectance, part.poly_emission,
                                contents, textures, cache=COARSE if adaptive else 1, stats=stats)
    n = int(filled.sum())
    stats.update(texels=len(tx), filled=n, overlaps=tx.overlaps, missing=int(len(tx) - n))
    return tx, B / np.pi, filled, stats


def texel_values(result, extracted, lay, sides, samples=2, margin=1, progress=None, contents="RADIANCE",
                 adaptive=True):
    """(H,W,3) float32 radiance B/pi and stats of one object's lightmap (worker thread, NumPy only).
    sides: core.outputs.sides.chosen_sides() of its part: each texel shows the side its polygon's attribute
    shows. Texels outside the islands are dilated for margin_rings(margin) rings, then set to the
    mean of the filled ones (mip levels do not darken towards black). adaptive: the light gathered
    where it asks and interpolated between (texel_cache), else at every texel point. stats: texels,
    filled, overlaps, missing, and the points shown (sub_samples) and gathered."""
    tx, B, filled, stats = _gather(result, extracted, lay, sides, samples, progress, contents, adaptive)
    image, reached = dilate(B, filled, margin_rings(margin))
    if filled.any():
        image[~reached] = image[filled].mean(axis=0)
    return image.astype(np.float32), stats


def object_texels(result, extracted, lay, sides, samples=2, margin=1, progress=None, contents="RADIANCE",
                 adaptive=True):
    """(Texels, (N,3) float32 radiance B/pi of its N covered texels, stats) of one object of an atlas
    (worker thread): the values texel_values() gives those texels in the object's own image (every
    covered texel has its own; margin is not used here: Atlas.image() dilates)."""
    tx, B, filled, stats = _gather(result, extracted, lay, sides, samples, progress, contents, adaptive)
    i, j = tx.ij
    return tx, B[j, i].astype(np.float32), stats


class Atlas:
    """One image shared by several objects (worker thread, NumPy only): add() each object's covered
    texels and values; a texel that two objects cover shows the one covering more of it (the one
    added first on a tie), and the pair is noted (clashes). image() dilates into the texels no
    object covers, never into another object's."""

    def __init__(self, size):
        n = int(size) ** 2
        self.size = int(size)
        self.values = np.zeros((n, 3), np.float32)
        self.coverage = np.zeros(n)                   # coverage of the texel by the object it shows
        self.first = np.full(n, -1, np.int32)         # first object covering the texel
        self.inside = np.zeros(n, np.int64)           # sub-samples inside an island so far (bit mask)
        self.names = []
        #: {(earlier object, later object): [shared texels, of those with a sub-sample inside both]}
        self.clashes = {}

    def add(self, name, tx, values):
        k = len(self.names)
        self.names.append(name)
        t = tx.texel
        mine = (tx.inside.astype(np.int64) << np.arange(tx.inside.shape[1], dtype=np.int64)).sum(axis=1)
        prev = self.first[t]
        hit = np.flatnonzero(prev >= 0)
        for a in np.unique(prev[hit]):
            sel = hit[prev[hit] == a]
            both = int(((self.inside[t[sel]] & mine[sel]) != 0).sum())
            self.clashes[(int(a), k)] = [len(sel), both]
        take = tx.coverage > self.coverage[t]
        self.values[t[take]] = values[take]
        self.coverage[t[take]] = tx.coverage[take]
        self.first[t[prev < 0]] = k
        self.inside[t] |= mine

    def image(self, margin=1):
        """(H,W,3) float32 radiance: the objects' texels as added, the others dilated from them for
        margin_rings(margin) rings, the rest the mean of the covered ones."""
        W = self.size
        covered = (self.first >= 0).reshape(W, W)
        image, reached = dilate(self.values.reshape(W, W, 3), covered, margin_rings(margin))
        if covered.any():
            image[~reached] = image[covered].mean(axis=0)
        return image.astype(np.float32)

    def notes(self, image="Radiosity Atlas", uv="RadiosityLightmap"):
        """Warnings for the user: objects whose islands overlap or share texels (image: the atlas
        image's name, uv: the UV map's)."""
        out = []
        for (a, b), (shared, both) in self.clashes.items():
            A, B = self.names[a], self.names[b]
            if both:
                out.append(f"The UV islands of '{A}' and '{B}' overlap in '{image}': {shared} texel(s) are "
                           f"covered by both and show only one of them. Lay their UV maps '{uv}' out apart, "
                           "or remove those UV maps so that the bake packs them together")
            else:
                out.append(f"'{A}' and '{B}' share {shared} border texel(s) in '{image}' (their UV islands "
                           "are less than a texel apart): each shows the object covering more of it")
        return out
