"""The final gather at points (Result.irradiance_at / radiosity_at, core.gather) against truth:
closed-form form factors, point and sphere lamps with exact shadows, the sun's disc, the sky, and the
furnace identity at every point of closed scenes with contacts, crevices and intersecting objects."""
import numpy as np
import pytest

from radiosity_addon.core import InvalidScene, PointLight, Sky, SunLight, bake
from tests.support.builders import SceneBuilder, furnace_scene, points_on_face, random_face_points
from tests.support.closed_forms import (point_to_parallel_rectangle, point_to_polygons, segment_hits_box,
                                        wall_foot_errors, wall_foot_from_floor)


def _floor_points(n, rng, lo=0.0, hi=4.0):
    p = np.zeros((n, 3))
    p[:, :2] = lo + (hi - lo) * rng.random((n, 2))
    return p


UP = np.array([0.0, 0.0, 1.0])


def _emitter_over_floor(x0, x1, y0, y1, h, floor=4.0):
    b = SceneBuilder()
    b.face([(0, 0, 0), (floor, 0, 0), (floor, floor, 0), (0, floor, 0)], rho=0.0)
    b.face([(x0, y0, h), (x0, y1, h), (x1, y1, h), (x1, y0, h)], rho=0.0, emission=1.0)
    return b.scene()


@pytest.mark.parametrize("patch_size", [2.0, 0.5])
def test_small_emitter_gives_the_differential_area_form_factor(patch_size):
    """A 0.6 m emitter 1 m above a black floor (2% of the area: a 'small' emitter, computed exactly):
    H(x) = F(dA_x -> square), at coarse and fine patches alike."""
    scene = _emitter_over_floor(1.0, 1.6, 1.5, 2.1, 1.0)
    result = bake(scene, patch_size=patch_size)
    x = _floor_points(300, np.random.default_rng(0))
    H = result.irradiance_at(x, np.tile(UP, (len(x), 1)), faces=np.zeros(len(x), int))
    truth = point_to_parallel_rectangle(1.0 - x[:, 0], 1.6 - x[:, 0], 1.5 - x[:, 1], 2.1 - x[:, 1], 1.0)
    np.testing.assert_allclose(H[:, 0], truth, rtol=1e-9, atol=1e-12)


def test_large_emitter_through_near_field_and_rays():
    """A 4 m emitter 1 m above the floor (half of all area: read by rays and, near the point, by the
    exact kernel): within 2% of F(dA -> square) at every point, 0.5% rms with the adaptive
    gather's target at 0.02 (an error estimate about 3x the real noise); mean error below 0.3%."""
    scene = _emitter_over_floor(0.0, 4.0, 0.0, 4.0, 1.0)
    result = bake(scene, patch_size=0.25, gather_error=0.02)
    x = _floor_points(300, np.random.default_rng(1), 0.1, 3.9)
    H = result.irradiance_at(x, np.tile(UP, (len(x), 1)), faces=np.zeros(len(x), int))
    truth = point_to_parallel_rectangle(-x[:, 0], 4 - x[:, 0], -x[:, 1], 4 - x[:, 1], 1.0)
    err = H[:, 0] / truth - 1
    assert np.abs(err).max() < 0.02
    assert np.sqrt((err ** 2).mean()) < 0.005
    assert abs(err.mean()) < 0.003


def _box_on_floor(light):
    """Black floor 2 x 2 m (a 4 x 4 grid) with a black box [0.4,0.8]^2 x [0,0.4] standing on it
    (its bottom face coincides with the floor)."""
    b = SceneBuilder()
    b.grid(0, 2, 0, 2, 0.0, 4, rho=0.0)
    box = b.box((0.4, 0.4, 0.0), (0.8, 0.8, 0.4), rho=0.0)
    return b.scene([light]), box


def test_point_lamp_with_exact_shadow_and_contact():
    """P / (4 pi) cos / d^2 on the floor where the lamp is seen, exactly 0 in the box's shadow and
    under the box (contact: the floor there touches the box's bottom)."""
    lamp = np.array([1.5, 1.3, 1.0])
    P = 40.0
    scene, _ = _box_on_floor(PointLight(lamp, (P, P, P)))
    result = bake(scene, patch_size=0.5)
    rng = np.random.default_rng(2)
    x = _floor_points(2000, rng, 0.0, 2.0)
    lo, hi = np.array([0.4, 0.4, 0.0]), np.array([0.8, 0.8, 0.4])
    shadow = segment_hits_box(x, np.broadcast_to(lamp, x.shape), lo, hi)
    under = ((x[:, :2] > 0.4) & (x[:, :2] < 0.8)).all(axis=1)
    # stay 2 mm away from the shadow's and the footprint's edges
    jitter = [segment_hits_box(x + np.array(d), np.broadcast_to(lamp, x.shape), lo, hi)
              for d in ([2e-3, 0, 0], [-2e-3, 0, 0], [0, 2e-3, 0], [0, -2e-3, 0])]
    clear = np.all([j == shadow for j in jitter], axis=0) & ~(np.abs(x[:, :2] - 0.4).min(axis=1) < 2e-3) \
        & ~(np.abs(x[:, :2] - 0.8).min(axis=1) < 2e-3)
    x, shadow, under = x[clear], shadow[clear], under[clear]
    faces = _floor_face(scene, x)
    H = result.irradiance_at(x, np.tile(UP, (len(x), 1)), faces=faces)[:, 0]
    d = lamp - x
    r2 = (d * d).sum(axis=1)
    truth = P / (4 * np.pi) * d[:, 2] / r2 ** 1.5
    lit = ~shadow & ~under
    assert lit.sum() > 500 and (shadow & ~under).sum() > 50 and under.sum() > 50
    np.testing.assert_allclose(H[lit], truth[lit], rtol=1e-9)
    assert (H[shadow | under] == 0).all()


def _floor_face(scene, x):
    """Face of the 4 x 4 floor grid (0.5 m cells, faces 0..15) under each point."""
    i = np.clip((x[:, 0] // 0.5).astype(int), 0, 3)
    j = np.clip((x[:, 1] // 0.5).astype(int), 0, 3)
    return j * 4 + i


def test_box_top_and_sides_read_the_lamp_and_the_contact_is_dark_in_a_furnace_too():
    """Points on the box's bottom face touch the floor: dark under a lamp. In a furnace (everything
    emits E and reflects rho) the same pocket reads B = E / (1 - rho), like every other point."""
    scene, box = _box_on_floor(PointLight((1.5, 1.3, 1.0), (40, 40, 40)))
    result = bake(scene, patch_size=0.5)
    x = points_on_face(scene, box["bottom"], 50, np.random.default_rng(3), margin=0.05)
    n = np.tile(-UP, (len(x), 1))
    assert (result.irradiance_at(x, n, faces=np.full(len(x), box["bottom"])) == 0).all()
    b = SceneBuilder()
    b.box((0, 0, 0), (2, 2, 2), rho=0.5, emission=1.0, outward=False)
    b.box((0.4, 0.4, 0.0), (0.8, 0.8, 0.4), rho=0.5, emission=1.0)
    furnace = bake(b.scene(), patch_size=0.3)
    B = furnace.radiosity_at(x, n, faces=np.full(len(x), 6 + 0))          # the box's bottom (face 6)
    np.testing.assert_allclose(B, 2.0, rtol=1e-9)


def test_furnace_at_every_point():
    """The furnace identity B = E / (1 - rho) at 3000 random points of every face (both sides of the
    two-sided plate), within 1%; points inside the other box are reported invalid. The solve loses
    no light either: every patch reads 2 within 0.1%, except patches wholly inside an object,
    which read only their emission."""
    scene = furnace_scene()
    result = bake(scene, patch_size=0.25, solver="conjugate_gradient", tolerance=1e-7)
    inside = result.patch_visible_area == 0
    inside &= result._state.hidden.contact == 0
    np.testing.assert_allclose(result.radiosity[~inside], 2.0, rtol=1e-3)
    np.testing.assert_allclose(result.radiosity[inside], 1.0)
    x, n, f = random_face_points(scene, 3000, np.random.default_rng(4))
    B, valid = result.radiosity_at(x, n, f, return_valid=True)
    assert valid.mean() > 0.9
    np.testing.assert_allclose(B[valid], 2.0, rtol=0.01)
    assert np.abs(B[valid] / 2 - 1).mean() < 2e-3


def test_sphere_lamp_equals_a_point_where_it_is_wholly_above_the_horizon():
    """A sphere lamp of radius 0.1 m 1 m above a black floor: P cos / (4 pi d^2) like a point lamp
    (exact for a uniform sphere above the horizon; the samples err by (r/d)^2 at most)."""
    lamp = np.array([1.0, 1.0, 1.0])
    scene = _emitter_over_floor(5, 5.1, 5, 5.1, 1.0, floor=2.0)       # no emitter in the way
    scene = type(scene)(scene.vertices, scene.faces, scene.reflectance, 0.0,
                        [PointLight(lamp, (10, 10, 10), radius=0.1)])
    result = bake(scene, patch_size=1.0)
    x = _floor_points(200, np.random.default_rng(5), 0.0, 2.0)
    H = result.irradiance_at(x, np.tile(UP, (len(x), 1)), faces=np.zeros(len(x), int))[:, 0]
    d = lamp - x
    truth = 10 / (4 * np.pi) * d[:, 2] / (d * d).sum(axis=1) ** 1.5
    np.testing.assert_allclose(H, truth, rtol=0.01)
    assert np.abs(H / truth - 1).mean() < 2e-3


@pytest.mark.parametrize("samples,tol", [(64, 0.06), (256, 0.025)])
def test_sun_disc_penumbra_matches_the_circular_segment(samples, tol):
    """Sun straight down with a 5 degree disc; a black plate 1 m up covers y < 0. Under its edge the
    visible part of the disc is a circular segment: H / S = 1 - segment / disc (small-angle). The
    disc's samples err by about samples^-3/4 in the penumbra (stratified samples, straight edge)."""
    b = SceneBuilder()
    b.face([(-2, -2, 0), (2, -2, 0), (2, 2, 0), (-2, 2, 0)], rho=0.0)
    b.face([(-3, -3, 1), (-3, 0, 1), (3, 0, 1), (3, -3, 1)], rho=0.0)     # faces down, covers y < 0
    angle = np.radians(5.0)
    scene = b.scene([SunLight((0, 0, -1), (3, 3, 3), angle=angle)])
    result = bake(scene, patch_size=1.0, gather_light_samples=samples)
    y = np.linspace(-0.06, 0.06, 61)
    x = np.stack([np.zeros_like(y), y, np.zeros_like(y)], axis=1)
    H = result.irradiance_at(x, np.tile(UP, (len(x), 1)), faces=np.zeros(len(x), int))[:, 0] / 3
    r = 0.5 * angle
    phi = np.clip(np.arctan(y / 1.0), -r, r)            # edge direction's tilt from the disc's centre
    blocked = (r * r * np.arccos(phi / r) - phi * np.sqrt(r * r - phi * phi)) / (np.pi * r * r)
    np.testing.assert_allclose(H, 1 - blocked, atol=tol)
    assert H[0] == 0 and H[-1] == pytest.approx(1.0, rel=1e-4)


def test_sky_under_a_table_top():
    """Uniform sky over a black ground; a black two-sided table top 0.5 m up. Open ground reads
    pi L; under the top, pi L (1 - F(dA -> top)): the top is near, so its form factor is exact."""
    b = SceneBuilder()
    b.face([(-3, -3, 0), (3, -3, 0), (3, 3, 0), (-3, 3, 0)], rho=0.0)
    b.face([(0, 0, 0.5), (1, 0, 0.5), (1, 1, 0.5), (0, 1, 0.5)], rho=0.0, two_sided=True)
    L = 0.7
    scene = b.scene([Sky((L, L, L))])
    result = bake(scene, patch_size=1.0)
    rng = np.random.default_rng(6)
    x = np.zeros((100, 3))
    x[:, :2] = 0.1 + 0.8 * rng.random((100, 2))
    H = result.irradiance_at(x, np.tile(UP, (len(x), 1)), faces=np.zeros(len(x), int))[:, 0]
    F = point_to_parallel_rectangle(-x[:, 0], 1 - x[:, 0], -x[:, 1], 1 - x[:, 1], 0.5)
    np.testing.assert_allclose(H, np.pi * L * (1 - F), rtol=1e-6)
    # a call's own first-pass rays (the add-on's unshown sides): fewer rays, the near top as exact
    g = result.gatherer()
    before = g.rays_cast
    H64 = result.irradiance_at(x, np.tile(UP, (len(x), 1)), faces=np.zeros(len(x), int), rays=64,
                               target_error=np.inf)[:, 0]
    np.testing.assert_allclose(H64, np.pi * L * (1 - F), rtol=1e-6)
    assert g.rays_cast - before < 100 * 64 * 3
    # the top is far here: the gather's rays estimate its share (0.06% of the hemisphere), which
    # one ray of the ~530 more or less changes by 0.19%
    far = result.irradiance_at([[2.9, 2.9, 0.0]], [UP], faces=[0])[0, 0]
    F_far = point_to_parallel_rectangle(-2.9, -1.9, -2.9, -1.9, 0.5)
    assert far == pytest.approx(np.pi * L * (1 - F_far), abs=np.pi * L * 2.0 / 512)


def test_sky_at_the_foot_of_a_wall_reads_the_floor_where_it_is():
    """Uniform sky L over a floor (rho 0.5); a black wall 1 m high stands on it. A floor point at
    distance t from the wall sees the wall with F(t) = (1 - t / sqrt(t^2 + 1)) / 2, so its radiosity
    B(t) = rho pi L (1 - F(t)) falls to half at the wall's foot. A wall point at height h sees the
    sky above its horizon (pi L / 2) and the floor below, weighted by the kernel t h / (2 (t^2 + h^2)^1.5):
    near the foot it reads the floor within a few h of the wall, inside one patch. The gather reads
    that floor where its rays hit it (the share of the sky it sees is read there), so the irradiance
    holds within 1% on average at every height; the patch's mean reads 3.7% to 5.9% too bright here."""
    rho, L = 0.5, 1.0
    b = SceneBuilder()
    b.face([(-20, 0, 0), (20, 0, 0), (20, 20, 0), (-20, 20, 0)], rho=rho)
    b.face([(-20, 0, 0), (-20, 0, 1), (20, 0, 1), (20, 0, 0)], rho=0.0)           # normal +y
    result = bake(b.scene([Sky((L, L, L))]))

    def floor_b(t):
        return rho * np.pi * L * (1 - 0.5 * (1 - t / np.sqrt(t * t + 1)))
    errors = wall_foot_errors(result, 1, lambda h: np.pi * L / 2 + wall_foot_from_floor(floor_b, h),
                              (0.005, 0.02, 0.05))
    for h, err in errors.items():
        assert abs(err.mean()) < 0.01, (h, err.mean())
        assert np.sqrt((err ** 2).mean()) < 0.03, (h, err)


def test_a_small_glowing_sphere_of_many_faces_reaches_every_point_on_average():
    """A UV sphere of 288 faces (r 0.1 m, exitance 100) glowing 2 m over the floor of a black room:
    too many pieces for a lamp, so only the gather's rays find it, about 1.6 of the first pass's 768
    from a floor point. A point whose rays all miss it reads 0 with no variance, and was never
    gathered again: 53 of 400 floor points read 0 and the mean was 12% low. The solve predicts
    what one ray may bring from such bright surfaces (Result._ray_variance), so every point here
    is gathered again: none reads 0 and the mean is within 5% of the exact form factor (Lambert's
    contour integral over the facets facing the point; measured -1.7%, 23% rms per point)."""
    M, r, c = 100.0, 0.1, np.array([2.0, 2.0, 2.0])
    b = SceneBuilder()
    b.box((0, 0, 0), (4, 4, 3), rho=0.0, outward=False)
    bulb = b.uv_sphere(c, r, segments=24, rings=12, rho=0.0, emission=M)
    result = bake(b.scene())
    assert not result.gatherer().emitters                          # no lamp: read by rays
    x = np.zeros((400, 3))
    x[:, :2] = 2.0 + np.random.default_rng(1).uniform(-1.2, 1.2, (400, 2))
    V = np.array(b.V)
    polys = np.array([V[b.F[f] + b.F[f][-1:] * (4 - len(b.F[f]))] for f in bulb])      # triangles padded
    normals = np.cross(polys[:, 1] - polys[:, 0], polys[:, 2] - polys[:, 0])
    truth = np.array([M * point_to_polygons(p, UP, polys[(normals * (p - polys[:, 0])).sum(1) > 0]).sum()
                      for p in x])
    H = result.irradiance_at(x, np.tile(UP, (400, 1)), faces=np.zeros(400, int))[:, 0]
    assert (H > 0).all()
    assert abs(H.mean() / truth.mean() - 1) < 0.05


def test_same_seed_same_values_and_bad_input_is_refused():
    scene = _emitter_over_floor(0.0, 4.0, 0.0, 4.0, 1.0)
    result = bake(scene, patch_size=0.5)
    x = _floor_points(50, np.random.default_rng(7))
    n = np.tile(UP, (len(x), 1))
    a = result.irradiance_at(x, n)
    assert np.array_equal(a, result.irradiance_at(x, n))
    with pytest.raises(InvalidScene, match="shape"):
        result.irradiance_at(x[:, :2], n)
    with pytest.raises(InvalidScene, match="zero vector"):
        result.irradiance_at(x, np.zeros_like(x))
    with pytest.raises(InvalidScene, match="face index"):
        result.irradiance_at(x, n, faces=np.full(len(x), 99))
    with pytest.raises(InvalidScene, match="face of every point"):
        result.radiosity_at(x, n, faces=None)


def _lying_cylinder(b, centre_yz, radius, x0, x1, sides, rho=0.5, emission=1.0):
    """A closed polygonal cylinder along x resting on one of its vertex lines (its lowest vertices at
    z = centre_z - radius): the faces either side rise from the floor at 180 / sides degrees."""
    cy, cz = centre_yz
    a = -np.pi / 2 + 2 * np.pi * np.arange(sides) / sides
    ring = np.stack([cy + radius * np.cos(a), cz + radius * np.sin(a)], axis=1)
    for k in range(sides):
        (y0, z0), (y1, z1) = ring[k], ring[(k + 1) % sides]
        b.face([(x0, y0, z0), (x0, y1, z1), (x1, y1, z1), (x1, y0, z0)], rho, emission)
    b.face([(x1, y, z) for y, z in ring], rho, emission)
    b.face([(x0, y, z) for y, z in ring[::-1]], rho, emission)


def test_furnace_along_a_wedge_contact():
    """A 24-sided cylinder lying on the floor of a furnace room (every face emits 1 and reflects 0.5):
    its lowest faces rise from the floor at 7.5 degrees, so for about 1 mm either side of the contact
    line the floor and the cylinder are closer than the rays' lift. Lifted the full eps, those points
    started their rays under the floor (or inside the cylinder) and lost them: the cylinder's bottom
    patches read up to 36% low (measured before the fix), and points beside the contact after them. Every patch and every point
    read B = 2."""
    b = SceneBuilder()
    b.grid(0, 2, 0, 2, 0.0, 8, rho=0.5, emission=1.0)
    b.box((0, 0, 0), (2, 2, 2), rho=0.5, emission=1.0, outward=False, skip=("bottom",))
    _lying_cylinder(b, (1.0, 0.25), 0.25, 0.3, 1.7, 24)
    scene = b.scene()
    result = bake(scene, patch_size=0.2, solver="conjugate_gradient", tolerance=1e-7)
    open_ = result.patch_visible_area > 0
    np.testing.assert_allclose(result.radiosity[open_], 2.0, rtol=2e-3)
    rng = np.random.default_rng(7)
    k = 400
    s = rng.uniform(-0.004, 0.004, k)                 # across the contact line, within 4 mm
    x = np.stack([rng.uniform(0.4, 1.6, k), 1.0 + s, np.zeros(k)], axis=1)
    n = np.tile(UP, (k, 1))
    B = result.radiosity_at(x, n, faces=(np.clip((x[:, 1] // 0.25).astype(int), 0, 7) * 8
                                         + np.clip((x[:, 0] // 0.25).astype(int), 0, 7)))
    np.testing.assert_allclose(B, 2.0, rtol=0.01)
    assert np.abs(B / 2 - 1).mean() < 3e-3
    # the cylinder's two lowest faces (sides 0 and 23), within 4 mm of the contact line
    for f in (69, 69 + 23):
        c = scene.vertices[scene.faces[f]]
        low = np.argsort(c[:, 2])
        foot, top = c[low[:2]], c[low[2:]]                 # the two corners on the floor, the others
        foot, top = foot[np.argsort(foot[:, 0])], top[np.argsort(top[:, 0])]
        t = rng.uniform(0.0, 0.004 / np.linalg.norm(top[0] - foot[0]), k)[:, None]
        u = rng.uniform(0.1, 0.9, k)[:, None]
        x = (1 - t) * ((1 - u) * foot[0] + u * foot[1]) + t * ((1 - u) * top[0] + u * top[1])
        n = np.tile(scene.face_normal[f], (k, 1))
        B = result.radiosity_at(x, n, faces=np.full(k, f))
        np.testing.assert_allclose(B, 2.0, rtol=0.01)
