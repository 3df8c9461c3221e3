"""Contacts between faces (core.scene.contacts): exactly the footprint, and the fast boxes hold every
point the exact convex test accepts."""
import numpy as np
import pytest

from radiosity_addon.core.scene.contacts import Contacts, _accept_boxes, _ccw, _inside_convex, polygon_area
from tests.support.builders import SceneBuilder, furnace_scene


def test_contacts_cover_exactly_the_footprint():
    """A box standing on a 4 x 4 grid floor (bottom face on the floor): the contact pieces of the
    floor add up to the footprint's area, and those of the box's bottom too; a plate 1 mm up
    touches nothing; a sheet modelled as two back-to-back faces is not a contact."""
    b = SceneBuilder()
    b.grid(0, 2, 0, 2, 0.0, 4)
    box = b.box((0.3, 0.7, 0.0), (1.1, 1.2, 0.5))
    b.face([(1.3, 1.3, 1e-3), (1.8, 1.3, 1e-3), (1.8, 1.8, 1e-3), (1.3, 1.8, 1e-3)])
    sheet = [(0.2, 1.5, 0.6), (0.6, 1.5, 0.6), (0.6, 1.9, 0.6), (0.2, 1.9, 0.6)]
    b.face(sheet)
    b.face(sheet[::-1])
    scene = b.scene()
    c = Contacts(scene, 1e-5)
    area = np.abs(polygon_area(c.poly, c.count))
    on_floor = c.face < 16
    assert area[on_floor].sum() == pytest.approx(0.8 * 0.5, rel=1e-9)
    assert area[c.face == box["bottom"]].sum() == pytest.approx(0.8 * 0.5, rel=1e-9)
    assert set(c.face) <= set(range(16)) | {box["bottom"]}
    pf, _ = c.partner(np.array([[0.5, 1.0, 0.0], [1.5, 1.5, 0.0]]), np.array([4 * 2 + 1, 3 * 4 + 3]), np.zeros(2, int))
    assert pf[0] == box["bottom"] and pf[1] == -1


def test_contact_boxes_hold_every_point_the_convex_test_accepts():
    rng = np.random.default_rng(9)
    n, tol = 3000, 0.05
    # triangles and quads, many of them slivers with very sharp corners
    a = rng.random((n, 2))
    b = a + rng.normal(size=(n, 2))
    c = a + (b - a) * rng.random((n, 1)) + rng.normal(size=(n, 2)) * 10.0 ** rng.uniform(-4, 0, (n, 1))
    poly = np.zeros((n, 6, 2))
    poly[:, :3] = np.stack([a, b, c], axis=1)
    cnt = np.full(n, 3)
    poly = _ccw(poly, cnt)
    box = _accept_boxes(poly, cnt, tol)
    i = np.repeat(np.arange(n), 200)
    u, v = (poly[i, rng.integers(0, 3, len(i))] + rng.normal(size=(len(i), 2)) * 3 * tol).T
    ok = _inside_convex(poly[i], cnt[i], u, v, tol)
    inside_box = (u >= box[i, 0]) & (u <= box[i, 1]) & (v >= box[i, 2]) & (v <= box[i, 3])
    assert ok.sum() > 1000 and (inside_box | ~ok).all()


def test_covered_sides_are_the_element_sides_wholly_in_a_contact_in_any_chunking(monkeypatch):
    """The furnace scene's box stands on the floor: the box's bottom elements and the floor's
    elements wholly under it are covered, elements beside it are not; querying in chunks of a few
    (point, piece) pairs (COVER_PAIRS, which keeps a floor under a rug within memory) gives the same."""
    from radiosity_addon.core import bake
    from radiosity_addon.core.scene import contacts as C
    scene = furnace_scene()
    res = bake(scene, patch_size=0.1)
    el = res.elements
    e = np.repeat(np.arange(len(el.face)), 2)
    s = np.tile([0, 1], len(el.face))
    full = C.covered_sides(el, res._state.contacts, e, s)
    c = el.centroid[e]
    box_bottom = (np.abs(c[:, 2]) < 1e-9) & (c[:, 0] > 0.3) & (c[:, 0] < 0.8) & (c[:, 1] > 0.3) & (c[:, 1] < 0.8)
    lo, hi = el.corners[e].min(axis=1), el.corners[e].max(axis=1)
    under = box_bottom & (lo[:, 0] >= 0.3 - 1e-9) & (hi[:, 0] <= 0.8 + 1e-9) & (lo[:, 1] >= 0.3 - 1e-9) & (hi[:, 1] <= 0.8 + 1e-9)
    front = s == 0                                                      # (the faces here are one-sided)
    up = el.normal[e][:, 2]
    assert full[under & front & (up > 0.5)].all() and full[under & front & (up < -0.5)].all()  # floor, box bottom
    assert (under & front & (up > 0.5)).any() and (under & front & (up < -0.5)).any()
    beside = (np.abs(c[:, 2]) < 1e-9) & ((lo[:, 0] > 0.8 + 1e-9) | (hi[:, 0] < 0.3 - 1e-9))
    assert beside.any() and not full[beside].any()
    monkeypatch.setattr(C, "COVER_PAIRS", 7)
    assert np.array_equal(C.covered_sides(el, res._state.contacts, e, s), full)
