"""Texel values: the gather at a mesh's texels, reduced per texel, and the dilation of an image.

texel_radiosity(result, texels, poly_face) -> (image (H,W,3) float32 of B in W/m^2, filled (H,W)):
the irradiance at every sub-sample (Result.irradiance_at, gathered where the light asks and
interpolated between: texel_cache.py), what it shows there, reduced per texel by resolve() to the mean
over the texel, as a Cycles texture bake averages its samples over the texel: the part of a texel
under another object reads dark, whether the object stands on the surface (its face touches the
texel's face to face: a contact, which reads the pocket between them), is sunk into it or
intersects it (the surface is inside a closed object: region_labels calls it ENCLOSED, and the
gather reads the dark there). Where such regions meet, each region of a texel counts with its share
of the texel, measured at the FINE points (a sub-sample grid of 2 x 2 would put a texel half under
a cylinder at 0, 1/4, ... 1 of its light by chance), and a region that none of its sub-samples lies
in is gathered at one point of it. So every covered texel has its own value (filled): a lightmap
shows the contact line, bilinear filtering and mip levels blur it as they blur Cycles'. The corners
of a mesh (corners.py) read the same: a floor corner under a block gathers in the pocket, one beside
it in the open. Blender radiance is B / pi (the caller divides). dilate(image, filled, margin) then
fills the texels no island covers.
"""
import warnings

import numpy as np

from ..errors import InvalidScene, RadiosityWarning
from ..progress import Progress
from ..util import threads
from ..util.sampling import tangent_frames
from .corners import behind_planes
from .shading import check_contents, shown
from .texel_cache import COARSE, adaptive_irradiance
from .texels import place_only, slices, texel_inset

#: Sub-samples shown and resolved at a time (bounds the temporaries).
GATHER_BATCH = 1 << 16
#: Regions of a surface point (region_labels): open, touching another face face to face (a
#: contact), enclosed by another object.
OPEN, CONTACT, ENCLOSED = 0, 1, 2
LABELS = 3
#: Where regions meet, each texel's share of them is measured at the FINE points of the texel, a
#: Fibonacci lattice of 89 points (even for edges of any direction: 0.7% of the texel on average,
#: at most 5%), FINE_BATCH texels at a time.
FINE = np.stack([np.arange(89) + 0.5, (55 * np.arange(89)) % 89 + 0.5], axis=1) / 89
FINE_BATCH = 1 << 10
#: region_labels labels this many points at a time (its probe rays: 16 per point)
LABEL_BATCH = 1 << 15
#: The probe rays of region_labels (local frame, z along the normal): 4 rings of 4 cosine-weighted
#: directions (Malley's method on a 4 x 4 grid, each ring turned by a quarter of a cell), from 21 to
#: 69 degrees above the surface.
PROBE = np.array([(np.sqrt(u) * np.cos(a), np.sqrt(u) * np.sin(a), np.sqrt(1.0 - u))
                  for ring, u in enumerate((np.arange(4) + 0.5) / 4)
                  for a in 2 * np.pi * (np.arange(4) + 0.5 + ring / 4) / 4])


def region_labels(result, points, normals, faces):
    """(N,) int8 region of surface points (N,3) with normals (N,3) on faces (N,) (-1: a free point):
    CONTACT where the point touches another face face to face (the gather reads that pocket: dark
    in a lit scene), ENCLOSED where each of the PROBE rays from it first reaches the back of a face
    (lost on a one-sided face, side 1 of a two-sided one: inside a closed object, as the floor under
    a box sunk into it), else OPEN. Geometry only: the same points get the same labels. LABEL_BATCH
    points at a time."""
    scene, gather = result.scene, result.gatherer()
    label = np.full(len(points), OPEN, dtype=np.int8)
    for sl in slices(len(points), LABEL_BATCH):
        x = np.asarray(points[sl], dtype=np.float64)
        n = np.asarray(normals[sl], dtype=np.float64)
        n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        f = np.asarray(faces[sl], dtype=np.int64)
        lab = label[sl]
        on = f >= 0
        fn = scene.face_normal[np.maximum(f, 0)]
        back = np.einsum("ij,ij->i", n, fn) < 0
        k = np.flatnonzero(on)
        if k.size:
            lab[k[gather.contacts.partner(x[k], f[k], back[k].astype(np.int64))[0] >= 0]] = CONTACT
        k = np.flatnonzero(lab == OPEN)
        if k.size:
            lift = np.where(on[k, None], np.where(back[k, None], -fn[k], fn[k]), n[k])   # the side's geometric normal
            inside = threads.chunk_map(lambda a, b: _enclosed(gather.rays, x[k[a:b]], lift[a:b]), k.size,
                                       min_chunk=4096)
            lab[k[np.concatenate(inside)]] = ENCLOSED
    return label


def _enclosed(rays, x, lift):
    """(m,) bool: every PROBE ray from points x (m,3) (lifted off their side, geometric normals
    lift (m,3)) first reaches the back of a face."""
    t, b = tangent_frames(lift)
    d = PROBE[None, :, :1] * t[:, None] + PROBE[None, :, 1:2] * b[:, None] + PROBE[None, :, 2:] * lift[:, None]
    K = len(PROBE)
    o, off = rays.lift(x, lift)
    hit = rays.first_hit(np.repeat(o, K, axis=0), d.reshape(-1, 3), np.repeat(off, K))
    behind = hit.lost | ((hit.element >= 0) & (hit.side == 1))
    return behind.reshape(-1, K).all(axis=1)


def _used(texels):
    """(N,S) bool: the sub-samples a texel's value comes from: those inside its island, or all of
    them where none is (a texel at the island's border takes the island's edge)."""
    inside = texels.inside
    return inside | ~inside.any(axis=1)[:, None]


def resolve(values, texels, labels=None, shares=None, extra=None):
    """(N,C) value of each texel from its sub-samples' values (N,S,C): a box filter over the texel,
    as a Cycles texture bake averages its samples over the texel.

    Without shares: the mean of the texel's used sub-samples (_used: those inside its island). With
    labels (N,S) (region_labels of the sub-samples) and shares (N,LABELS) (the share of the texel's
    island area in each region; NaN rows: not measured, the plain mean): sum over the regions of
    share x mean of the used sub-samples of that region, so a texel half under a contact reads half
    its open value whichever of its sub-samples fall there. A region with a share and no sub-sample
    takes its value from extra = (rows (E,), labels (E,), values (E,C)) (a point gathered there);
    without one its share goes to the texel's other regions."""
    values = np.asarray(values, dtype=np.float64)
    used = _used(texels)
    count = used.sum(axis=1)
    out = np.einsum("ns,nsc->nc", used.astype(np.float64), np.where(used[..., None], values, 0.0))
    out /= np.maximum(count, 1)[:, None]
    if labels is None or shares is None:
        return out
    shares = np.asarray(shares, dtype=np.float64)
    k = np.flatnonzero(~np.isnan(shares).any(axis=1))
    if not k.size:
        return out
    lab, u, v = np.asarray(labels)[k], used[k], values[k]
    means = np.zeros((k.size, LABELS, values.shape[2]))
    have = np.zeros((k.size, LABELS), dtype=bool)
    for c in range(LABELS):
        m = u & (lab == c)
        n_c = m.sum(axis=1)
        means[:, c] = np.einsum("ns,nsc->nc", m.astype(np.float64), np.where(m[..., None], v, 0.0))
        means[:, c] /= np.maximum(n_c, 1)[:, None]
        have[:, c] = n_c > 0
    if extra is not None and len(extra[0]):
        rows, labs, vals = (np.asarray(a) for a in extra)
        at = np.searchsorted(k, rows)
        ok = (at < k.size) & (k[np.minimum(at, k.size - 1)] == rows)
        means[at[ok], labs[ok]] = vals[ok]
        have[at[ok], labs[ok]] = True
    w = np.where(have, shares[k], 0.0)
    total = w.sum(axis=1)
    good = total > 0
    w = w[good] / total[good, None]
    out[k[good]] = np.einsum("nl,nlc->nc", w, means[good])
    return out


def dilate(image, filled, margin, background=0.0):
    """(image, filled) with unfilled texels of image (H,W,C) filled, ring by ring for `margin`
    rings, by the mean of their filled 8-neighbours (filled (H,W) bool). Filled texels never
    change; texels out of reach stay `background`; no NaNs from unfilled input. Returns copies."""
    img = np.array(image, copy=True)
    done = np.array(filled, dtype=bool, copy=True)
    img[~done] = background
    for _ in range(int(margin)):
        if done.all():
            break
        w = done.astype(img.dtype)
        s = _box3(img * w[..., None])
        c = _box3(w[..., None])[..., 0]
        new = ~done & (c > 0)
        if not new.any():
            break
        img[new] = s[new] / c[new][:, None]
        done |= new
    return img, done


def _box3(a):
    """Sum over each texel's 3 x 3 neighbourhood (zero outside the image) of a (H,W,C)."""
    p = np.pad(a, ((1, 1), (1, 1), (0, 0)))
    r = p[:, :-2] + p[:, 1:-1] + p[:, 2:]
    return r[:-2] + r[1:-1] + r[2:]


def texel_radiosity(result, texels, poly_face, progress=None, poly_reflectance=None, poly_emission=None,
                    contents="RADIANCE", textures=None, cache=COARSE, stats=None):
    """(image (H,W,3) float32 W/m^2, filled (H,W) bool): what each covered texel shows on the side
    its normals point to (contents, core.outputs.shading: B, or "LIGHT" H; Blender radiance: divide
    by pi; textures: the mesh's shading.MeshTextures, whose UV layers the texels were rasterised
    with as attributes (texture_attributes): a textured polygon's sub-samples reflect the image's
    colour there), from the irradiance at every sub-sample (Result.irradiance_at, gathered on the
    coarse lattice of texel_cache.adaptive_irradiance with cells of side `cache` sub-samples and
    where the light asks, interpolated in between; cache=1 gathers every sub-sample; stats: a dict
    given gets sub_samples and gathered, their counts), reduced by resolve(): the mean over the
    texel, every part of it counted, as a Cycles texture bake filters it. Sub-samples under a contact read the pocket, those inside
    another object what the gather finds there (dark): no covered texel takes light from its
    neighbours. Texels whose 3 x 3 neighbourhood mixes regions (region_labels: open, in contact,
    enclosed) weigh each region by its share of the texel, measured at the FINE points; a region
    that none of the texel's sub-samples lies in is gathered at one point of it. filled is False
    outside the islands only: dilate() fills those. poly_face (n_polys,) maps mesh polygons to core
    faces (-1: none; such polygons' sub-samples are gathered with Result.irradiance_at as free
    points and use poly_reflectance / poly_emission (n_polys,3), as core/outputs/corners.py does).
    Texels should be rasterised with inset=texel_inset(result.scene). Sub-samples in a contact,
    inside an object, outside their island or on overlapping islands are always gathered. The
    values are shown GATHER_BATCH sub-samples at a time. progress(fraction, message) returning
    False cancels (Cancelled)."""
    scene = result.scene
    W, H, N, S = texels.width, texels.height, len(texels), texels.samples ** 2
    if texels.inset < 0.5 * texel_inset(scene):
        warnings.warn("texels rasterised with inset below texel_inset(scene): points on creases and contact "
                      "lines may start rays inside other surfaces", RadiosityWarning, stacklevel=2)
    poly_face = np.asarray(poly_face, dtype=np.int64)
    if (poly_face >= scene.n_faces).any():
        raise InvalidScene("texel_radiosity: poly_face refers to a face the scene does not have")
    if (poly_face < 0).any() and (poly_reflectance is None or poly_emission is None):
        raise InvalidScene("texel_radiosity: polygons without a core face need poly_reflectance and poly_emission")
    if poly_reflectance is not None:
        poly_reflectance, poly_emission = (np.asarray(a, dtype=np.float64) for a in (poly_reflectance, poly_emission))
    shade = _Shade(result, poly_face, poly_reflectance, poly_emission, check_contents(contents), textures)
    if textures is not None and texels.attributes is None:
        raise InvalidScene("texel_radiosity: textured texels need their UVs (rasterize(attributes=texture_attributes))")
    prog = Progress(progress)
    # 1. the region of every sub-sample, and where regions meet, their shares of each texel
    labels = np.empty(N * S, dtype=np.int8)
    points, normals, polys = texels.points.reshape(-1, 3), texels.normals.reshape(-1, 3), texels.poly.reshape(-1)
    for sl in slices(N * S, LABEL_BATCH):
        prog(0.01 * sl.start / max(N * S, 1), "texel regions")
        labels[sl] = region_labels(result, points[sl], normals[sl], poly_face[polys[sl]])
    labels = labels.reshape(N, S)
    rows_mixed = _mixed(texels, labels)
    shares = np.zeros((0, LABELS))
    extra = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)))
    if rows_mixed.size and texels.mesh is not None:
        shares, (er, el, ex, en, ep, eu, eh) = _fine_shares(result, texels, poly_face, rows_mixed, labels,
                                                            prog.sub(0.01, 0.03))
        if len(er):
            extra = (er, el, shade(ex, en, ep, None if eu is None else (eu, eh), prog.sub(0.03, 0.05)))
    else:
        rows_mixed = rows_mixed[:0]
    # 2. the irradiance at every sub-sample: gathered where the light asks (texel_cache), else
    # interpolated; then what each shows, and each texel's value
    eligible = (labels.ravel() == OPEN) & texels.inside.ravel() & ~np.repeat(texels.overlap, S)

    def gather(rows, progress):
        return shade.irradiance(points[rows], normals[rows], polys[rows], progress)

    H_all, gathered = adaptive_irradiance(gather, texels, eligible, prog.sub(0.05, 0.97), coarse=cache)
    if stats is not None:
        stats.update(sub_samples=N * S, gathered=int(gathered.sum()))
    image = np.zeros((H * W, 3), dtype=np.float32)
    filled = np.zeros(H * W, dtype=bool)
    for sl in slices(N, GATHER_BATCH // S):
        sub = texels.select(sl)
        rows = slice(sl.start * S, sl.stop * S)
        B = shade.show(H_all[rows], sub.normals.reshape(-1, 3), sub.poly.ravel(), _texture_inputs(sub))
        local = np.full((len(sub), LABELS), np.nan)                # the shares measured in this chunk
        lo, hi = np.searchsorted(rows_mixed, [sl.start, sl.stop])
        local[rows_mixed[lo:hi] - sl.start] = shares[lo:hi]
        mine = (extra[0] >= sl.start) & (extra[0] < sl.stop)
        value = resolve(B.reshape(-1, S, 3), sub, labels[sl], local,
                        (extra[0][mine] - sl.start, extra[1][mine], extra[2][mine]))
        image[sub.texel] = value
        filled[sub.texel] = True
    prog(1.0, "texels gathered")
    return image.reshape(H, W, 3), filled.reshape(H, W)


def texture_attributes(textures):
    """(L, 2K) per-corner attributes to rasterise a mesh with for its MeshTextures (K UV layers),
    or None without textures."""
    if textures is None:
        return None
    return np.concatenate(list(textures.uv), axis=1)


def _texture_inputs(texels):
    """(uv (m,2K), half (m,2K)): the sub-samples' texture UVs and footprints (Texels.attributes,
    .footprint), one row per sub-sample, or None."""
    if texels.attributes is None:
        return None
    k = texels.attributes.shape[2]
    return texels.attributes.reshape(-1, k), texels.footprint.reshape(-1, k)


class _Shade:
    """shade(x, n, poly, tex, progress) -> (m,3) W/m^2 shown at points x (m,3) with normals n (m,3)
    on polygons poly (m,) (tex: their texture UVs and footprints, _texture_inputs, or None:
    a textured polygon's points reflect the texture's mean over their footprint): the gather on their
    core faces (Result.irradiance_at with the face: the side from the normal, its material), or for
    polygons without one the free gather and the polygon's material; then shading.shown."""

    def __init__(self, result, poly_face, poly_reflectance, poly_emission, contents, textures):
        self.result, self.poly_face, self.contents, self.textures = result, poly_face, contents, textures
        self.poly_reflectance, self.poly_emission = poly_reflectance, poly_emission

    def __call__(self, x, n, poly, tex, progress):
        return self.show(self.irradiance(x, n, poly, progress)[0], n, poly, tex)

    def irradiance(self, x, n, poly, progress):
        """(H (m,3) W/m^2, valid (m,), scale (m,) m, error (m,): Gather.irradiance(return_details))
        at the points (polygons without a core face: free points, face -1). Where a point's shading
        normal is tilted from its face (corners.behind_planes), H takes away the light from behind
        the face (Result.light_behind), as a Cycles bake does and the corners do."""
        f = self.poly_face[poly]
        H, valid, scale, error = self.result.irradiance_at(x, n, f, progress=progress, return_details=True)
        g, _ = behind_planes(n, self.result.scene.face_normal[np.maximum(f, 0)])
        t = np.flatnonzero((f >= 0) & np.any(g != 0, axis=1))
        if t.size:
            H[t] = np.maximum(H[t] - self.result.light_behind(x[t], n[t], g[t], f[t]), 0.0)
        return H, valid, scale, error

    def show(self, H, n, poly, tex):
        """(m,3) W/m^2 that points with normals n on polygons poly show under irradiance H (m,3)."""
        scene = self.result.scene
        f = self.poly_face[poly]
        E, R = np.zeros((len(H), 3)), np.zeros((len(H), 3))
        k = np.flatnonzero(f >= 0)
        if k.size:
            side = (np.einsum("ij,ij->i", n[k], scene.face_normal[f[k]]) < 0).astype(np.int64)
            E[k], R[k] = scene.side_emission(f[k], side), scene.side_reflectance(f[k], side)
        k = np.flatnonzero(f < 0)
        if k.size:
            E[k], R[k] = self.poly_emission[poly[k]], self.poly_reflectance[poly[k]]
        point = None
        if self.textures is not None and tex is not None:
            uv, half = (a.reshape(len(H), -1, 2).transpose(1, 0, 2) for a in tex)
            point = self.textures.reflectance(poly, uv, half)
        return shown(self.contents, H, E, R, point)


def _mixed(texels, labels):
    """Rows (M,) of the texels whose 3 x 3 neighbourhood of texels holds used sub-samples of two or
    more regions: where a region's border may cross the texel."""
    W, H = texels.width, texels.height
    bits = np.bitwise_or.reduce(np.where(_used(texels), np.left_shift(1, labels.astype(np.uint8)), 0).astype(np.uint8),
                                axis=1)
    img = np.zeros(H * W, dtype=np.uint8)
    img[texels.texel] = bits
    p = np.pad(img.reshape(H, W), 1)
    grown = np.zeros((H, W), dtype=np.uint8)
    for dj in range(3):
        for di in range(3):
            grown |= p[dj:dj + H, di:di + W]
    g = grown.ravel()[texels.texel]
    return np.flatnonzero(g & (g - 1))


def _fine_shares(result, texels, poly_face, rows, labels, progress):
    """For the texels `rows` (M,): (shares (M,LABELS) of their island area in each region, from
    the FINE points of each texel (NaN rows: none inside the island), extra): extra = (rows (E,),
    labels (E,), points (E,3), normals (E,3), polygons (E,), texture UVs and footprints (E,k) or
    None), for each region that a texel's fine
    points find and none of its used sub-samples lies in, the fine point of it nearest their
    centroid (to be gathered)."""
    used = _used(texels)
    have = np.stack([(used[rows] & (labels[rows] == c)).any(axis=1) for c in range(LABELS)], axis=1)
    shares = np.full((len(rows), LABELS), np.nan)
    found = []
    wanted = texels.texel[rows]                                          # (sorted: rows and texel ascend)
    for fine in place_only(texels.mesh, FINE, texels.inset, wanted, FINE_BATCH):
        at = np.searchsorted(wanted, fine.texel)                         # each fine texel's place in rows
        q, s = np.nonzero(fine.inside)
        x, n, p = fine.points[q, s], fine.normals[q, s], fine.poly[q, s].astype(np.int64)
        lab = region_labels(result, x, n, poly_face[p]).astype(np.int64)
        cnt = np.zeros((len(fine), LABELS))
        np.add.at(cnt, (q, lab), 1.0)
        total = cnt.sum(axis=1)
        ok = total > 0
        shares[at[ok]] = cnt[ok] / total[ok, None]
        lack = (cnt > 0) & ~have[at]
        sel = np.flatnonzero(lack[q, lab])
        if sel.size:
            key, inv = np.unique(q[sel] * LABELS + lab[sel], return_inverse=True)
            inv = inv.ravel()
            centre = np.stack([np.bincount(inv, weights=x[sel, c]) for c in range(3)], axis=1)
            centre /= np.bincount(inv)[:, None]
            d2 = ((x[sel] - centre[inv]) ** 2).sum(axis=1)
            order = np.lexsort((d2, inv))
            pick = sel[order[np.searchsorted(inv[order], np.arange(len(key)))]]
            uv, half = (None, None) if fine.attributes is None else (fine.attributes[q, s][pick],
                                                                     fine.footprint[q, s][pick])
            found.append((rows[at[key // LABELS]], key % LABELS, x[pick], n[pick], p[pick], uv, half))
        progress(min(1.0, (at[-1] + 1) / len(rows)) if len(at) else 1.0, "texel regions")
    if not found:
        return shares, (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)),
                        np.zeros(0, np.int64), None, None)
    return shares, tuple(None if z[0] is None else np.concatenate(z) for z in zip(*found))
