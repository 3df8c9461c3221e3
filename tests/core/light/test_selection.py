"""Which emitting surfaces are sampled like lights (core/light/selection.py), against closed forms."""
import numpy as np
import pytest

from radiosity_addon.core import Scene, bake
from radiosity_addon.core.discretize.clusters import cluster
from radiosity_addon.core.discretize.elements import make_elements
from radiosity_addon.core.light.selection import LIGHT_AREA, bright_emitters
from tests.support.builders import SceneBuilder
from tests.support.closed_forms import point_to_parallel_rectangle, point_to_polygons


def _grid(V, F, x0, y0, x1, y1, z, n, down=False):
    """An n x n grid of quads over [x0,x1] x [y0,y1] at height z, facing +z (or -z)."""
    base = len(V)
    xs, ys = np.linspace(x0, x1, n + 1), np.linspace(y0, y1, n + 1)
    V.extend((x, y, z) for y in ys for x in xs)
    for j in range(n):
        for i in range(n):
            a = base + j * (n + 1) + i
            q = [a, a + 1, a + n + 2, a + n + 1]
            F.append(q[::-1] if down else q)


def _panel_over_floor(floor_grid=8, panel_grid=1, exitance=10.0, height=0.8, side=0.6, floor=2.0):
    """A black emitting square panel (side m, facing down) `height` m over a grey floor (floor x floor
    m, 8% of the scene's area for the defaults), nothing else: the floor's irradiance is exactly
    exitance x the point-to-rectangle form factor (no light comes back from the black panel)."""
    V, F = [], []
    _grid(V, F, -floor / 2, -floor / 2, floor / 2, floor / 2, 0.0, floor_grid)
    n_floor = len(F)
    _grid(V, F, -side / 2, -side / 2, side / 2, side / 2, height, panel_grid, down=True)
    n_panel = len(F) - n_floor
    rho = [[0.5] * 3] * n_floor + [[0.0] * 3] * n_panel
    emit = [[0.0] * 3] * n_floor + [[exitance] * 3] * n_panel
    return Scene(np.array(V, float), F, rho, emit)


@pytest.mark.parametrize("floor_grid, panel_grid", [(1, 1), (8, 4)])
def test_a_large_emitter_lights_the_floor_as_its_closed_form(floor_grid, panel_grid):
    """A 0.6 m panel 0.8 m over a 2 m floor is 8% of the scene's area, more than LIGHT_AREA: it is
    still sampled like a light (its exitance is far above the scene's mean), so the floor's
    irradiance at 200 points is its exact form factor times the exitance. Read by the gather's rays
    it was 2.2% rms and 9% at worst off."""
    M, h, s, L = 10.0, 0.8, 0.6, 2.0
    scene = _panel_over_floor(floor_grid, panel_grid, M, h, s, L)
    assert s * s / (s * s + L * L) > LIGHT_AREA
    res = bake(scene)
    xy = np.random.default_rng(0).uniform(-0.95 * L / 2, 0.95 * L / 2, (200, 2))
    H = res.irradiance_at(np.column_stack([xy, np.zeros(200)]), np.tile([0.0, 0.0, 1.0], (200, 1)))
    exact = np.array([M * point_to_parallel_rectangle(-s / 2 - x, s / 2 - x, -s / 2 - y, s / 2 - y, h) for x, y in xy])
    rel = H / exact[:, None] - 1
    assert np.sqrt(np.mean(rel ** 2)) < 0.002
    assert np.abs(rel).max() < 0.01
    # the solve's patches see it too: the floor's mean radiosity is rho times its mean irradiance
    floor = res.patches.normal[:, 2] > 0.5
    mean_H = (res.irradiance[floor, 0] * res.patches.area[floor]).sum() / res.patches.area[floor].sum()
    xs = np.linspace(-L / 2, L / 2, 101)
    xm = 0.5 * (xs[1:] + xs[:-1])
    grid = np.array([[point_to_parallel_rectangle(-s / 2 - x, s / 2 - x, -s / 2 - y, s / 2 - y, h) for x in xm]
                     for y in xm])
    assert mean_H == pytest.approx(M * grid.mean(), rel=0.01)


def test_emission_spread_over_the_scene_stays_in_the_form_factors():
    """Every surface glowing alike (a furnace): no emitter is brighter than the scene's mean, so none
    large is taken for a light (their exact columns would cost rays for nothing); a small one is."""
    V, F = [], []
    _grid(V, F, 0, 0, 1, 1, 0.0, 4)
    _grid(V, F, 0.4, 0.4, 0.6, 0.6, 0.5, 1, down=True)
    n = len(F)
    scene = Scene(np.array(V, float), F, np.full((n, 3), 0.5), np.full((n, 3), 1.0))
    elements = make_elements(scene, 0.1)
    patches = cluster(scene, elements, 0.1)
    emitters, is_light = bright_emitters(scene, elements, patches)
    small = patches.face >= 16
    assert len(emitters) == 1 and is_light[small].all() and not is_light[~small].any()


def _box_polygons(lo, hi):
    """The six outward faces of an axis-aligned box, as SceneBuilder.box builds them."""
    b = SceneBuilder()
    b.box(lo, hi)
    return [np.array(b.V)[f] for f in b.F]


def _tube(b, lo, hi, segments, emission):
    """An emitting black box, one connected mesh (shared vertices), whose four long faces (along x)
    are each cut into `segments` quads, as a tessellated model's; its ends are one quad each."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    base = len(b.V)
    for x in np.linspace(x0, x1, segments + 1):
        b.V.extend([(x, y0, z0), (x, y1, z0), (x, y1, z1), (x, y0, z1)])
    polys = []
    for i in range(segments):
        r, t = base + 4 * i, base + 4 * i + 4
        polys += [[r + k, r + (k + 1) % 4, t + (k + 1) % 4, t + k] for k in range(4)]
    end = base + 4 * segments
    polys += [[base + 3, base + 2, base + 1, base], [end, end + 1, end + 2, end + 3]]
    for poly in polys:
        b.F.append(poly)
        b.rho.append([0.0] * 3)
        b.em.append([emission] * 3)
        b.two.append(False)


def test_a_box_shaped_lamp_is_a_light_face_by_face():
    """A neon tube: a 1.2 x 0.04 x 0.04 m emitting box of 122 quads 0.6 m over a black floor. Its
    area is far under LIGHT_AREA, but its faces lie in six planes, so the merged emitter had one
    polygon per element (more than MAX_POLYGONS) and the tube was left to the gather's rays: floor
    irradiance 22% rms off its closed form at 64 points, and 100% at worst (measured). Taken plane by plane
    (Emitter.planes) it is a light of six polygons: the irradiance is M times the sum of Lambert's
    form factors to the faces that face each point."""
    M, lo, hi = 20.0, (-0.6, -0.02, 0.58), (0.6, 0.02, 0.62)
    b = SceneBuilder()
    b.grid(-1.5, 1.5, -1.5, 1.5, 0.0, 6, rho=0.0)
    _tube(b, lo, hi, 30, M)
    scene = b.scene()
    res = bake(scene, patch_size=0.05)
    emitters, _ = bright_emitters(scene, res.elements, res.layout)
    assert len(emitters) == 6 and all(len(em.merged()[0].polygons) == 1 for em in emitters)
    xy = np.random.default_rng(1).uniform(-1.4, 1.4, (64, 2))
    x = np.column_stack([xy, np.zeros(len(xy))])
    n = np.tile([0.0, 0.0, 1.0], (len(x), 1))
    H = res.irradiance_at(x, n)
    faces = _box_polygons(lo, hi)
    normals = [np.cross(f[1] - f[0], f[2] - f[0]) for f in faces]
    exact = np.array([M * sum(point_to_polygons(p, n[0], [f])[0] for f, nf in zip(faces, normals) if nf @ (p - f[0]) > 0)
                      for p in x])
    rel = H[:, 0] / exact - 1
    assert np.sqrt(np.mean(rel ** 2)) < 0.01
    assert np.abs(rel).max() < 0.03


def test_a_lamp_against_a_wall_lights_nothing_behind_it():
    """The same tube with its back faces on a two-sided wall (a contact): the back emits into the
    contact only. Sampled as a light, its points lay in the wall's plane and lit the floor behind
    the wall; a ray from there reported the back instead of the wall (both at the same distance)
    and read its exitance. Behind the wall nothing is lit (black world, black wall back, nothing
    else there): the floor's irradiance is 0 (it was up to 0.038 W/m^2, half the front's mean)."""
    M = 20.0
    b = SceneBuilder()
    b.grid(-1.5, 1.5, -1.5, 1.5, 0.0, 6, rho=0.5)
    wall = [(-1.5, 1.0, 0.0), (1.5, 1.0, 0.0), (1.5, 1.0, 2.0), (-1.5, 1.0, 2.0)]
    b.face(wall, rho=0.0, two_sided=True)
    _tube(b, (-0.6, 0.96, 1.0), (0.6, 1.0, 1.04), 30, M)
    scene = b.scene()
    res = bake(scene, patch_size=0.05)
    behind = np.column_stack([np.random.default_rng(2).uniform(-1.4, 1.4, 32), np.random.default_rng(3).uniform(
        1.05, 1.45, 32), np.zeros(32)])
    up = np.tile([0.0, 0.0, 1.0], (32, 1))
    assert np.abs(res.irradiance_at(behind, up)).max() == 0.0
    # and the solve's patches (a patch of elements on both sides of the wall's foot may take a trace)
    floor = res.patches.face < 36
    behind_B = res.radiosity[floor & (res.patches.centroid[:, 1] > 1.0)]
    assert len(behind_B) and np.abs(behind_B).max() < 1e-3 * res.radiosity[floor].max()
