"""Crevice refinement (core.discretize.signature.refine_crevices): the elements of coarse faces that
face another surface closer than their own size are cut, and their patches stay that fine; a plain
crease, open surfaces and faces already finer than the patches are left as they were."""
import numpy as np

from radiosity_addon.core.discretize import signature
from radiosity_addon.core.discretize.clusters import cluster
from radiosity_addon.core.discretize.elements import make_elements
from radiosity_addon.core.rays.element_rays import ElementRays
from tests.support.builders import SceneBuilder


def _wall_and_floor(gap=None):
    """A 2 m floor (one quad, z = 0, up), a 2 m wall (one quad, y = 1, facing -y) and, with `gap`, a
    1 x 1 m plate standing `gap` m in front of the wall, facing it."""
    b = SceneBuilder()
    b.face([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)])
    b.face([(-1, 1, 0), (1, 1, 0), (1, 1, 2), (-1, 1, 2)])
    if gap is not None:
        y = 1.0 - gap
        b.face([(-0.5, y, 0), (-0.5, y, 1), (0.5, y, 1), (0.5, y, 0)])
    return b.scene()


def _refine(scene, size=0.1):
    els = make_elements(scene, size)
    return els, signature.refine_crevices(scene, els, lambda e: ElementRays(scene, e), seed=0)


def test_a_gap_is_cut_to_its_width():
    scene = _wall_and_floor(gap=0.03)
    before, (after, level, rays) = _refine(scene)
    assert len(rays.owner) > 0 and len(after) > len(before)
    cut = level.max(axis=1) > 0
    c = after.centroid[cut]
    # only the plate's side facing the wall and the wall behind it: inside the gap's footprint
    assert (c[:, 1] >= 0.97 - 1e-9).all() and (np.abs(c[:, 0]) < 0.55).all() and (c[:, 2] < 1.05).all()
    plate_back = (np.abs(after.centroid[:, 1] - 0.97) < 1e-9) & (np.abs(after.centroid[:, 0]) < 0.4) \
        & (after.centroid[:, 2] < 0.9)
    assert level[plate_back].max(axis=1).min() >= 1
    # the pieces tile their faces: the area is kept, faces stay in order
    assert np.isclose(after.area.sum(), before.area.sum())
    assert (np.diff(after.face) >= 0).all()
    assert (after.face_first[1:] >= after.face_first[:-1]).all()
    # and their patches stay as fine as they are
    patches = cluster(scene, after, 0.1, level=level)
    gap_patches = patches.side_patch[plate_back, 0]
    assert patches.area[gap_patches].max() <= 0.05 ** 2 * 1.01


def test_a_plain_crease_and_fine_faces_are_not_cut():
    scene = _wall_and_floor()
    before, (after, level, _) = _refine(scene)
    assert len(after) == len(before) and not level.any()
    # a gap between faces finer than the patches: left to the clustering, not cut
    scene = _wall_and_floor(gap=0.03)
    before, (after, level, _) = _refine(scene, size=3.0)
    assert not level.any()


def test_the_same_elements_in_every_run():
    scene = _wall_and_floor(gap=0.05)
    (_, (a, la, _)), (_, (b, lb, _)) = _refine(scene), _refine(scene)
    assert np.array_equal(a.corners, b.corners) and np.array_equal(la, lb)
