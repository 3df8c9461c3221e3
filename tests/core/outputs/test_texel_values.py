"""Texel values (core.outputs.texel_values) against truth: dilation, resolve's means and region shares,
and real bakes against a closed-form form factor, a lamp's exact shadow and contacts."""
import numpy as np
import pytest

from radiosity_addon.core import Cancelled, PointLight, RadiosityWarning, Sky, SunLight, bake
from radiosity_addon.core.outputs.texel_values import (CONTACT, ENCLOSED, LABELS, OPEN, dilate, resolve,
                                                       texel_radiosity)
from radiosity_addon.core.outputs.texel_cache import TOLERANCE
from radiosity_addon.core.outputs.texels import texel_inset
from tests.support.builders import SceneBuilder, raster, rect_uv, uv_mesh, uv_quads
from tests.support.closed_forms import point_to_parallel_rectangle, segment_hits_box

UNIT = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]


def _floor_texels(scene, W):
    """Bake the scene (patches of 0.25 m) and gather face 0's W x W lightmap (UVs 0.02-0.98): the
    result, its texels and their red values; every covered texel filled."""
    result = bake(scene, patch_size=0.25)
    mesh = uv_mesh(scene, [0], [rect_uv(4, 0.02, 0.02, 0.98, 0.98)])
    tx = raster(mesh, W, W, inset=texel_inset(scene))
    img, filled = texel_radiosity(result, tx, mesh["poly_face"])
    i, j = tx.ij
    assert filled[j, i].all()
    return result, tx, img[j, i, 0].astype(float)


def test_dilation_fills_margin_rings_only_and_keeps_filled_texels():
    """Filled texels never change; texels within `margin` rings (Chebyshev distance) of the filled
    ones get the mean of their filled 8-neighbours ring by ring; the rest stay background; NaNs in
    unfilled input never come out."""
    rng = np.random.default_rng(0)
    H, W = 30, 40
    jj, ii = np.mgrid[:H, :W]
    filled = (ii - 12) ** 2 + (jj - 14) ** 2 < 30
    img = rng.random((H, W, 3))
    img[~filled] = np.nan
    out, done = dilate(img, filled, 3, background=-1.0)
    assert not np.isnan(out).any()
    np.testing.assert_array_equal(out[filled], img[filled])
    fy, fx = np.nonzero(filled)
    cheb = np.min(np.maximum(np.abs(jj[..., None] - fy), np.abs(ii[..., None] - fx)), axis=2)
    assert (done == (cheb <= 3)).all()
    assert (out[cheb > 3] == -1.0).all()
    ring1 = np.argwhere(cheb == 1)
    for y, x in ring1[:: max(1, len(ring1) // 10)]:
        nb = [(y + a, x + b) for a in (-1, 0, 1) for b in (-1, 0, 1)
              if (a or b) and 0 <= y + a < H and 0 <= x + b < W and filled[y + a, x + b]]
        np.testing.assert_allclose(out[y, x], np.mean([img[q] for q in nb], axis=0), rtol=1e-12)
    # unreachable texels stay background, and a full image is returned unchanged
    assert dilate(img, filled, 0, 0.0)[0][~filled].max() == 0.0
    np.testing.assert_array_equal(dilate(img[filled][None], np.ones((1, filled.sum()), bool), 5)[0][0], img[filled])


def test_resolve_averages_the_texel_and_weighs_regions_by_their_shares():
    """Without regions a texel reads the mean of its sub-samples inside its island (clamped ones only
    where none is inside). With regions (labels) and their shares of the texel, it reads the sum of
    share x the mean of that region's sub-samples, whichever sub-samples fall where; a region with a
    share and no sub-sample takes the value gathered for it (extra), or without one leaves its share
    to the others; a row of NaN shares reads the plain mean."""
    _, mesh = uv_quads((UNIT, (0.13, 0.22, 0.71, 0.87)))
    tx = raster(mesh, 16, 16)
    N, S = tx.inside.shape
    rng = np.random.default_rng(1)
    values = rng.random((N, S, 2))
    plain = resolve(values, tx)
    for k in range(N):
        use = tx.inside[k] if tx.inside[k].any() else np.ones(S, bool)
        np.testing.assert_allclose(plain[k], values[k][use].mean(axis=0), rtol=1e-12)
    border = np.flatnonzero(tx.inside.any(axis=1) & ~tx.inside.all(axis=1))
    assert border.size > 10
    labels = rng.integers(0, LABELS, (N, S))
    shares = rng.dirichlet(np.ones(LABELS), N)
    shares[3] = np.nan
    full = np.flatnonzero(tx.inside.all(axis=1))
    k, m = full[0], full[1]
    labels[k] = [OPEN, OPEN, CONTACT, ENCLOSED]                 # every region has a sub-sample
    labels[m] = [OPEN, OPEN, CONTACT, CONTACT]                  # no sub-sample is enclosed
    value = resolve(values, tx, labels, shares)
    truth = sum(shares[k, c] * values[k][labels[k] == c].mean(axis=0) for c in range(LABELS))
    np.testing.assert_allclose(value[k], truth, rtol=1e-12)
    np.testing.assert_allclose(value[3], plain[3], rtol=1e-12)
    kept = shares[m, OPEN] * values[m, :2].mean(axis=0) + shares[m, CONTACT] * values[m, 2:].mean(axis=0)
    np.testing.assert_allclose(value[m], kept / (shares[m, OPEN] + shares[m, CONTACT]), rtol=1e-12)
    gathered = np.array([[5.0, 7.0]])
    value = resolve(values, tx, labels, shares, (np.array([m]), np.array([ENCLOSED]), gathered))
    np.testing.assert_allclose(value[m], kept + shares[m, ENCLOSED] * gathered[0], rtol=1e-12)
    np.testing.assert_allclose(value[k], truth, rtol=1e-12)


# ---------------------------------------------------------------------------------- real bakes
def test_texels_under_a_small_emitter_read_the_closed_form_form_factor():
    """A grey floor (rho 0.5) under a small black emitter square 0.6 m up: B = rho E F(dA -> square)
    at every texel, the mean of the closed form over the sub-samples resolve uses (all valid;
    inside ones where there are any); the emitter's texels read E. The same floor as polygons
    without a core face (free points, reflectance given) reads the same."""
    E = 10.0
    b = SceneBuilder()
    b.face([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], rho=0.5)
    b.face([(-0.15, -0.15, 0.6), (-0.15, 0.15, 0.6), (0.15, 0.15, 0.6), (0.15, -0.15, 0.6)], rho=0.0,
           emission=E)
    scene = b.scene()
    result = bake(scene, patch_size=0.5)
    mesh = uv_mesh(scene, [0, 1], [rect_uv(4, 0.03, 0.04, 0.61, 0.62), rect_uv(4, 0.7, 0.7, 0.95, 0.95)])
    tx = raster(mesh, 20, 20, inset=texel_inset(scene))
    img, filled = texel_radiosity(result, tx, mesh["poly_face"])
    assert img.dtype == np.float32 and img.shape == (20, 20, 3)
    x = tx.points
    F = point_to_parallel_rectangle(-0.15 - x[..., 0], 0.15 - x[..., 0], -0.15 - x[..., 1], 0.15 - x[..., 1], 0.6)
    use = np.where(tx.inside.any(axis=1)[:, None], tx.inside, True)
    truth = np.where(tx.poly[:, 0] == 0, 0.5 * E * (F * use).sum(axis=1) / use.sum(axis=1), E)
    i, j = tx.ij
    assert filled[j, i].all() and filled.sum() == len(tx)
    np.testing.assert_allclose(img[j, i, 0], truth, rtol=1e-5)
    free = texel_radiosity(result, tx, np.array([-1, 1]), poly_reflectance=np.full((2, 3), 0.5),
                           poly_emission=np.zeros((2, 3)))[0]
    floor = tx.poly[:, 0] == 0
    np.testing.assert_allclose(free[j, i, 0][floor], truth[floor], rtol=1e-5)
    with pytest.raises(Cancelled):
        texel_radiosity(result, tx, mesh["poly_face"], progress=lambda f, m: False)


def test_a_box_on_a_lit_floor_casts_exact_shadow_and_its_footprint_covers_its_share():
    """A box [0.53,0.97]^2 x [0,0.4] on a 2 m floor lit by a lamp to its +x side. Floor texels
    wholly under the box read 0 (the contact); a texel the footprint cuts reads its visible part
    times its visible share (the footprint's share reads the contact's 0: the texel's mean, as a
    Cycles texture bake takes it), at most the unoccluded value; no texel clear of the footprint and the
    shadow is darker than its unoccluded direct light (by more than the adaptive gather's
    interpolation may err: a quarter of texel_cache.TOLERANCE, where the lamp's falloff bends)."""
    lamp, P = np.array([1.9, 0.8, 1.0]), 40.0
    lo, hi = np.array([0.53, 0.53, 0.0]), np.array([0.97, 0.97, 0.4])
    rho = 0.5
    b = SceneBuilder()
    b.face([(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0)], rho=rho)
    b.box(lo, hi, rho=rho)
    scene = b.scene([PointLight(lamp, (P, P, P))])
    W = 24
    result, tx, v = _floor_texels(scene, W)
    i, j = tx.ij

    def floor_points(g):       # (N, len(g)^2, 3): the points (i + g, j + g) of every texel on the floor
        su, sv = np.broadcast_arrays((i[:, None, None] + g[None, :, None]) / W,
                                     (j[:, None, None] + g[None, None, :]) / W)
        return np.stack([(su - 0.02) / 0.96 * 2, (sv - 0.02) / 0.96 * 2, 0 * su], -1).reshape(len(tx), -1, 3)

    def beneath(X):
        return ((X[..., :2] > lo[:2]) & (X[..., :2] < hi[:2])).all(axis=-1)
    X = floor_points(np.linspace(0, 1, 9))                   # where each texel's square lies
    on_floor = ((X[..., :2] >= 0) & (X[..., :2] <= 2)).all(axis=-1)
    under = beneath(X)
    shade = segment_hits_box(X.reshape(-1, 3), np.broadcast_to(lamp, (X.size // 3, 3)), lo, hi).reshape(under.shape)
    wholly_under = under.all(axis=1)
    clear = ~(under | shade).any(axis=1) & on_floor.any(axis=1)
    assert wholly_under.sum() >= 9 and clear.sum() > 300
    assert (v[wholly_under] == 0).all()

    x = tx.points
    d = lamp - x
    direct = P / (4 * np.pi) * d[..., 2] / (d * d).sum(-1) ** 1.5               # unoccluded, W/m^2
    B = result.radiosity_at(x.reshape(-1, 3), tx.normals.reshape(-1, 3), np.zeros(x.size // 3, int))
    B = B[:, 0].reshape(x.shape[:2])
    open_ = ~beneath(x)
    use = tx.inside & open_
    k = np.flatnonzero(open_.any(axis=1) & ~open_.all(axis=1))        # sub-samples on both sides
    assert len(k) >= 16 and use[k].any(axis=1).all()
    lit_part = (B * use).sum(axis=1)[k] / use[k].sum(axis=1)
    visible = 1 - beneath(floor_points((np.arange(40) + 0.5) / 40)).mean(axis=1)[k]
    assert (visible > 0.05).all() and (visible < 0.95).all()
    np.testing.assert_allclose(v[k], visible * lit_part, rtol=0.02, atol=0.01 * lit_part.max())
    assert (v[k] > 0).all()
    unoccluded = rho * (direct * use).sum(axis=1)[k] / use[k].sum(axis=1)
    lit_side = ((i[k] + 0.5) / W - 0.02) / 0.96 * 2 > hi[0] - 0.1      # the footprint's lamp side
    assert lit_side.sum() >= 4
    assert (v[k][lit_side] >= 0.97 * visible[lit_side] * unoccluded[lit_side]).all()
    assert (v[k] <= 1.3 * unoccluded + 0.05 * unoccluded.max()).all()
    c = np.flatnonzero(clear)
    w = np.where(tx.inside[c].any(axis=1)[:, None], tx.inside[c], True)
    floor_direct = rho * (direct[c] * w).sum(axis=1) / w.sum(axis=1)
    assert (v[c] >= floor_direct * (1 - TOLERANCE / 4)).all()


def _convex_hits(p, d, planes):
    """(N,) True where the rays p + t d (t > 0) pass through the convex solid of `planes`
    ((normal (F,3), offset (F,)): inside where normal . x < offset)."""
    n, c = planes
    num, den = c[None] - p @ n.T, d @ n.T                        # normal . (p + t d) < offset
    with np.errstate(divide="ignore", invalid="ignore"):
        t = num / den
    enter = np.where(den < 0, t, -np.inf).max(axis=1)
    leave = np.where(den > 0, t, np.inf).min(axis=1)
    parallel_out = ((den == 0) & (num <= 0)).any(axis=1)
    return (leave > np.maximum(enter, 1e-9)) & ~parallel_out


def test_floor_texels_under_standing_sunk_and_intersecting_objects_read_their_share_of_the_dark():
    """A one-quad floor (rho 0.5) under a sun, with three black objects: a box standing on it (its
    bottom a contact), a box sunk 0.1 m into it and a faceted sphere intersecting it (the floor
    inside them is enclosed). Only the sun lights the floor, so the exact value of a floor point is
    rho S cos(theta) where the sun reaches it and 0 under the objects and in their shadows. Every
    covered texel is filled (none is left to the dilation, which would carry light under the
    objects); texels wholly under an object read 0; texels the footprints cut read the lit value
    times their lit share (the texel's mean, as a Cycles texture bake takes it; checked where the
    sun's shadow edge does not cross the texel's open part), within 4% of the lit value each and
    1.5% rms (2% and 1% measured: the shares' sampling); texels clear of objects and shadows read
    the sun's value."""
    rho, S = 0.5, 3.0
    sun = np.array([0.2, 0.12, -1.0]) / np.linalg.norm([0.2, 0.12, -1.0])
    lit = rho * S * -sun[2]
    b = SceneBuilder()
    b.face([(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0)], rho=rho)
    boxes = [(np.array([0.17, 0.23, 0.0]), np.array([0.79, 0.74, 0.3])),          # standing
             (np.array([1.13, 0.19, -0.1]), np.array([1.78, 0.66, 0.25]))]        # sunk
    for lo, hi in boxes:
        b.box(lo, hi, rho=0.0)
    centre, r = np.array([0.93, 1.37, 0.1]), 0.36
    ball = b.uv_sphere(centre, r, segments=24, rings=12, rho=0.0)
    scene = b.scene([SunLight(sun, (S, S, S))])
    W = 24
    result, tx, v = _floor_texels(scene, W)
    i, j = tx.ij

    nrm = scene.face_normal[ball]                  # the sphere as a convex solid: its faces' planes
    planes = (nrm, np.einsum("ij,ij->i", nrm, scene.vertices[[scene.faces[f][0] for f in ball]]))

    def where(g):
        """(dark, shadow) (N, len(g)^2) at the floor points (i + g, j + g) of every texel."""
        su, sv = np.broadcast_arrays((i[:, None, None] + g[None, :, None]) / W,
                                     (j[:, None, None] + g[None, None, :]) / W)
        X = np.stack([(su - 0.02) / 0.96 * 2, (sv - 0.02) / 0.96 * 2, 0 * su], -1).reshape(-1, 3)
        dark, shadow = np.zeros(len(X), bool), np.zeros(len(X), bool)
        near = np.flatnonzero(np.linalg.norm(X[:, :2] - centre[:2], axis=1) < r)      # (only those can be inside)
        dark[near] = (X[near] @ planes[0].T < planes[1]).all(axis=1)
        rel = centre - X
        near = np.flatnonzero(np.linalg.norm(rel - (rel @ -sun)[:, None] * -sun, axis=1) < r)   # rays passing by
        shadow[near] = _convex_hits(X[near], -sun, planes)
        for lo, hi in boxes:
            dark |= ((X[:, :2] > lo[:2]) & (X[:, :2] < hi[:2])).all(axis=1)
            shadow |= segment_hits_box(X, X - 10 * sun, lo, hi)
        return dark.reshape(len(tx), -1), (shadow & ~dark).reshape(len(tx), -1)
    dark, shadow = where((np.arange(24) + 0.5) / 24)
    truth = lit * (~dark & ~shadow).mean(axis=1)
    inner = tx.coverage == 1
    wholly = inner & dark.all(axis=1)
    assert wholly.sum() >= 30
    assert (v[wholly] == 0).all()
    # texels the footprints cut, whose open part is all in the sun or all in shadow
    cut = inner & dark.any(axis=1) & ~dark.all(axis=1)
    one_light = ~(shadow.any(axis=1) & (~dark & ~shadow).any(axis=1))
    k = np.flatnonzero(cut & one_light)
    assert len(k) >= 25 and (truth[k] > 0.3 * lit).sum() >= 15, (len(k), (truth[k] > 0.3 * lit).sum())
    err = (v[k] - truth[k]) / lit
    rms = np.sqrt((err ** 2).mean())
    assert np.abs(err).max() < 0.04 and rms < 0.015, (np.abs(err).max(), rms)
    # and the floor clear of everything (over the whole texel) reads the sun exactly
    dark, shadow = where(np.linspace(0, 1, 9))
    clear = inner & ~dark.any(axis=1) & ~shadow.any(axis=1)
    assert clear.sum() > 250
    np.testing.assert_allclose(v[clear], lit, rtol=1e-5)
def test_wall_texels_along_the_floor_and_at_corners_do_not_leak():
    """The box's four walls under a lamp and a sky: their border texels' clamped points lie on the
    floor (the walls' bottom edges) and on the box's vertical edges, which inset=texel_inset(scene)
    moves off the other surface. Every texel is filled, and the texels along the floor agree with
    a gather 2 mm higher (no sky leaking under the floor). Without the inset texel_radiosity
    warns."""
    lo, hi = np.array([0.53, 0.53, 0.0]), np.array([0.97, 0.97, 0.4])
    b = SceneBuilder()
    b.face([(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0)], rho=0.5)
    box = b.box(lo, hi, rho=0.5)
    scene = b.scene([PointLight((1.9, 0.8, 1.0), (40, 40, 40)), Sky((0.3, 0.3, 0.3))])
    result = bake(scene, patch_size=0.25, gather_error=0.02)
    faces = [box[k] for k in ("front", "back", "left", "right")]
    rects = [(0.02, 0.02, 0.48, 0.48), (0.52, 0.02, 0.98, 0.48), (0.02, 0.52, 0.48, 0.98), (0.52, 0.52, 0.98, 0.98)]
    mesh = uv_mesh(scene, faces, [rect_uv(4, *r) for r in rects])
    tx = raster(mesh, 32, 32, inset=texel_inset(scene))
    img, filled = texel_radiosity(result, tx, mesh["poly_face"])
    i, j = tx.ij
    assert filled[j, i].all()
    low = tx.points[..., 2].min(axis=1) < 1e-3
    assert low.sum() >= 40
    x = tx.points.reshape(-1, 3).copy()
    x[:, 2] = np.maximum(x[:, 2], 2e-3)
    ref = result.radiosity_at(x, tx.normals.reshape(-1, 3), mesh["poly_face"][tx.poly.ravel()])
    ref = resolve(ref.reshape(len(tx), -1, 3), tx)
    # both are gathers with their own noise: about 0.5-1% each, and up to 4% each in the texels
    # beside the box's vertical edges (the light changes steeply there; a point's noise depends on
    # the batch it is gathered in, so their difference reaches 8.5% in one texel); a leak under the
    # floor shows as 40% in every texel along it (see the inset check below)
    rel = np.abs(img[j, i, 0][low] / ref[low, 0] - 1)
    assert np.median(rel) < 0.01 and rel.max() < 0.1, (np.median(rel), rel.max())
    with pytest.warns(RadiosityWarning, match="inset"):
        texel_radiosity(result, raster(mesh, 4, 4), mesh["poly_face"])


def test_smooth_texels_take_no_light_from_behind_their_face():
    """An octahedron shaded smooth (vertex normals along the axes, interpolated across each face)
    under a uniform sky: each sub-sample reflects the sky over the directions in front of both its
    shading normal and its face, rho pi L (1 + n . n_face) / 2, as a Cycles texture bake does; a texel
    holds the mean of its sub-samples. Within 0.2% when every sub-sample is gathered (the share of a
    point's stratified rays that go behind its face into the solid is exact only on average); within
    the texel cache's tolerance with the default cache. Taking the light from behind their faces, the
    inner texels read up to 16% too bright."""
    c, r, rho = np.array([0.0, 0.0, 2.0]), 0.5, 0.8
    b = SceneBuilder()
    b.octahedron(c, r, rho=rho)
    scene = b.scene([Sky((1.0, 1.0, 1.0))])
    result = bake(scene, patch_size=0.25)
    boxes = [(0.25 * (k % 4) + 0.01, 0.5 * (k // 4) + 0.01, 0.25 * (k % 4) + 0.24, 0.5 * (k // 4) + 0.49)
             for k in range(8)]
    mesh = uv_mesh(scene, range(8), [rect_uv(3, *box) for box in boxes])
    mesh["corner_normal"] = (mesh["corner_pos"] - c) / r
    tx = raster(mesh, 64, 32, inset=texel_inset(scene))
    g = scene.face_normal[mesh["poly_face"][tx.poly]]                                  # (N,S,3)
    expected = rho * np.pi * (1 + np.einsum("nsj,nsj->ns", tx.normals.astype(float), g)) / 2
    inner = (tx.coverage > 0.999) & tx.inside.all(axis=1)
    i, j = tx.ij
    for cache, rtol in ((1, 2e-3), (None, 0.01)):
        img, _ = texel_radiosity(result, tx, mesh["poly_face"], **({} if cache is None else {"cache": cache}))
        np.testing.assert_allclose(img[j, i, 0][inner], expected.mean(axis=1)[inner], rtol=rtol)
    assert expected.min() < 0.8 * rho * np.pi                            # the test reaches the strong tilts
