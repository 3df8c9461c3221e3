"""The light of the other surfaces read where the near field looks (gather.near.NearRadiosity): a
wall's foot reads the floor beside it as the wall itself lights it, against the closed form; no ray
is spent on it where every surface sends the same."""
import numpy as np

from radiosity_addon.core import bake
from tests.support.builders import SceneBuilder
from tests.support.closed_forms import wall_foot_errors, wall_foot_from_floor


def _glowing_wall_scene(rho=0.5, wall=1.0, floor=0.25, height=2.0):
    """A floor (reflectance rho, emission `floor`) 40 x 20 m and a black wall 40 m long and `height`
    high along its edge y = 0, glowing `wall` toward +y; black world. The wall covers 9% of the
    area at under 4 times the mean exitance: no lamp, its light reaches the floor through the form
    factors (the light of the other surfaces)."""
    b = SceneBuilder()
    b.face([(-20, 0, 0), (20, 0, 0), (20, 20, 0), (-20, 20, 0)], rho=rho, emission=floor)
    b.face([(-20, 0, 0), (-20, 0, height), (20, 0, height), (20, 0, 0)], rho=0.0, emission=wall)   # normal +y
    return b.scene()


def test_the_foot_of_a_glowing_wall_reads_the_floor_it_lights():
    """The floor at distance t from the wall sees it with F(t) = (1 - t / sqrt(t^2 + h^2)) / 2, so it
    leaves B(t) = E_floor + rho M F(t): a quarter more at the wall's foot than a metre away, inside
    one patch. A wall point at height z sees only that floor, weighted by the kernel
    t z / (2 (t^2 + z^2)^1.5). Read at the patch's mean, the points from 5 to 50 mm up read 5.8% to
    7.3% too dark on average, 2% at 0.2 m (measured before this was built); read where the rays
    look, within 1% on average and 2.5% rms at every height (measured: 0.6% and 1.4% at worst)."""
    rho, M, E_f, h = 0.5, 1.0, 0.25, 2.0
    result = bake(_glowing_wall_scene(rho, M, E_f, h))
    assert not result.gatherer().emitters                      # the wall is no lamp

    def floor_b(t):
        return E_f + rho * M * 0.5 * (1 - t / np.sqrt(t * t + h * h))
    errors = wall_foot_errors(result, 1, lambda z: wall_foot_from_floor(floor_b, z), (0.005, 0.02, 0.05, 0.2))
    for z, err in errors.items():
        assert abs(err.mean()) < 0.01, (z, err.mean())
        assert np.sqrt((err ** 2).mean()) < 0.025, (z, err)


def test_no_field_where_every_surface_sends_the_same():
    """In a furnace (a closed room, every face emitting 1 and reflecting 0.5) every side leaves the
    same radiosity: the other surfaces' light is the same at every point, and no ray is spent on
    it. The furnace value B = 2 holds up to the floor's crease with a wall."""
    b = SceneBuilder()
    b.box((0, 0, 0), (3, 3, 3), rho=0.5, emission=1.0, outward=False)
    result = bake(b.scene(), patch_size=0.5)
    assert not result.gatherer().emitters                       # no wall small or bright: no lamps
    assert not result.gatherer().near_radiosity.use_indirect
    x = np.array([[d, 1.5, 0.0] for d in (0.001, 0.01, 0.1)])
    H = result.irradiance_at(x, np.tile([0.0, 0.0, 1.0], (3, 1)), faces=np.zeros(3, int))
    np.testing.assert_allclose(H, 2.0, rtol=0.01)
