"""Opaque lights (rays.element_rays): a lamp sphere and an area light's front absorb the rays
first_hit traces, at their exact distance; an area light's back, lights that are not opaque and
shadow rays let them through."""
import numpy as np

from radiosity_addon.core import AreaLight, PointLight
from radiosity_addon.core.discretize.elements import make_elements
from radiosity_addon.core.rays.element_rays import ElementRays
from tests.support.builders import SceneBuilder


def _floor_rays(lights):
    b = SceneBuilder()
    b.face([(-2, -2, 0), (2, -2, 0), (2, 2, 0), (-2, 2, 0)])              # a floor facing up
    scene = b.scene(lights=lights)
    return ElementRays(scene, make_elements(scene, 1.0))


def test_a_lamp_sphere_absorbs_the_rays_that_reach_it_first():
    lamp = PointLight((0, 0, 1.0), 100.0, radius=0.2, opaque=True)
    rays = _floor_rays([lamp])
    rng = np.random.default_rng(3)
    o = np.column_stack([rng.uniform(-1, 1, 200), rng.uniform(-1, 1, 200), np.full(200, 0.01)])
    d = lamp.position + rng.uniform(-0.4, 0.4, (200, 3)) - o          # towards the lamp, some past it
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    hit = rays.first_hit(o, d)
    # the exact ray-sphere distance where a ray passes within the radius, else nothing is hit
    oc = o - lamp.position
    b = (d * oc).sum(axis=1)
    disc = b * b - ((oc * oc).sum(axis=1) - 0.04)
    through = disc > 0
    assert 5 < through.sum() < 195
    np.testing.assert_allclose(hit.distance[through], -b[through] - np.sqrt(disc[through]), rtol=1e-9)
    assert (hit.lost[through] & (hit.element[through] == -1)).all()
    assert (~hit.lost[~through] & (hit.element[~through] == -1) & np.isinf(hit.distance[~through])).all()
    # the floor in front of the lamp is still hit, shadow rays pass, a lamp that is not opaque absorbs nothing
    down = rays.first_hit(np.array([[0.0, 0.0, 2.0]]), np.array([[0.0, 0.0, -1.0]]))
    assert down.lost[0] and abs(down.distance[0] - 0.8) < 1e-9
    assert rays.unblocked(np.array([[0.0, 0.0, 2.0]]), np.array([[0.0, 0.0, -1.0]]), np.array([1.5]))[0] == 1.0
    clear = _floor_rays([PointLight((0, 0, 1.0), 100.0, radius=0.2)]).first_hit(o, d)
    assert not clear.lost.any() and (clear.element == -1).all()


def test_an_area_light_absorbs_on_its_emitting_side_only():
    corners = [(-0.5, -0.5, 1.0), (-0.5, 0.5, 1.0), (0.5, 0.5, 1.0), (0.5, -0.5, 1.0)]   # emits down
    light = AreaLight(corners, 10.0, opaque=True)
    assert light.normal[2] < -0.99
    rays = _floor_rays([light])
    up = rays.first_hit(np.array([[0.1, 0.2, 0.01], [0.9, 0.0, 0.01]]), np.array([[0.0, 0.0, 1.0]] * 2))
    assert up.lost[0] and abs(up.distance[0] - 0.99) < 1e-9          # reaches its front
    assert not up.lost[1] and up.element[1] == -1                      # passes beside it
    down = rays.first_hit(np.array([[0.1, 0.2, 1.5]]), np.array([[0.0, 0.0, -1.0]]))
    assert not down.lost[0] and down.element[0] >= 0 and abs(down.distance[0] - 1.5) < 1e-5   # through its back
