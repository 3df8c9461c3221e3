"""The adaptive texel gather (core.outputs.texel_cache): gathered where the light changes, interpolated
where it does not. Against functions whose value at every point is known (a stand-in gather), then a
real bake against its own gather at every point and against a closed-form form factor."""
import numpy as np

from radiosity_addon.core import bake
from radiosity_addon.core.outputs.texel_cache import SCALE_FRACTION, TOLERANCE, adaptive_irradiance
from radiosity_addon.core.outputs.texel_values import texel_radiosity
from radiosity_addon.core.outputs.texels import texel_inset
from tests.support.builders import SceneBuilder, raster, rect_uv, uv_mesh, uv_quads
from tests.support.closed_forms import point_to_parallel_rectangle

UNIT = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]


def _run(tx, f, scale=None, eligible=None):
    """adaptive_irradiance of a stand-in gather that returns f(points) (M,3), valid, scale(points)
    and no noise."""
    pts = tx.points.reshape(-1, 3)
    asked = []

    def gather(rows, progress):
        asked.append(rows)
        x = pts[rows]
        return (f(x), np.ones(len(rows), dtype=bool), np.full(len(rows), np.inf) if scale is None else scale(x),
                np.zeros(len(rows)))

    ok = np.ones(len(pts), dtype=bool) if eligible is None else eligible
    H, gathered = adaptive_irradiance(gather, tx, ok)
    rows = np.concatenate(asked)
    assert len(np.unique(rows)) == len(rows) == gathered.sum()        # no point is gathered twice
    return pts, H, gathered


def _unit_texels(W=64):
    _, mesh = uv_quads((UNIT, (0.0, 0.0, 1.0, 1.0)))
    return raster(mesh, W, W)


def test_smooth_light_is_gathered_on_the_coarse_lattice_and_interpolated_exactly_where_linear():
    """Light linear in position: gathered at about one point in 64 (away from the image's last row and
    column of cells, which lack a corner and are split), every other point reads it exactly; a smooth bump (a lamp's cos^3 / d^2 falloff) reads within the tolerance everywhere, with most
    points interpolated."""
    tx = _unit_texels()
    pts, H, gathered = _run(tx, lambda x: np.stack([1 + x[:, 0], 2 + x[:, 1], 1 + x[:, 0] + x[:, 1]], 1))
    truth = np.stack([1 + pts[:, 0], 2 + pts[:, 1], 1 + pts[:, 0] + pts[:, 1]], 1)
    np.testing.assert_allclose(H, truth, rtol=1e-12)
    inner = (pts[:, :2] < 112 / 128).all(axis=1)
    assert gathered[inner].mean() < 1.5 / 64

    def lamp(x):
        d2 = ((x - (0.4, 0.6, 0.5)) ** 2).sum(axis=1)
        return (0.5 ** 3 / d2 ** 1.5)[:, None] * np.ones(3)

    pts, H, gathered = _run(tx, lamp)
    rel = np.abs(H[:, 0] / lamp(pts)[:, 0] - 1)
    assert rel.max() <= TOLERANCE
    assert gathered.mean() < 0.5


def test_a_hard_shadow_edge_is_followed_to_every_point_and_read_exactly():
    """A step (a hard shadow's edge, at an angle): every cell the edge crosses has corners that
    disagree, so it is split down to the points; every point reads its own side's value exactly,
    and the points gathered lie along the edge (a small share of all)."""
    tx = _unit_texels()

    def step(x):
        lit = (x[:, 0] + 0.37 * x[:, 1]) < 0.61
        return np.where(lit[:, None], [2.0, 1.8, 1.5], [0.2, 0.2, 0.25])

    pts, H, gathered = _run(tx, step)
    np.testing.assert_allclose(H, step(pts), rtol=1e-12)
    assert gathered.mean() < 0.25
    distance = np.abs(pts[:, 0] + 0.37 * pts[:, 1] - 0.61) / np.hypot(1, 0.37)
    assert gathered[distance < 0.5 / 128].all()          # the points next to the edge (half a lattice step)


def test_points_near_what_they_see_and_ineligible_points_are_gathered():
    """Where the harmonic mean distance is small (a contact, a crevice) cells must be small against it:
    near a spot whose distance scale goes to 0, every point closer than the smallest half cell
    (2 lattice steps) may be to points that see that far (2 steps / SCALE_FRACTION) less its
    half-diagonal is gathered; so is every point not eligible for interpolation, whatever the
    light does."""
    tx = _unit_texels()
    spot = np.array([0.3, 0.7, 0.0])
    pts = tx.points.reshape(-1, 3)
    eligible = np.linalg.norm(pts - (0.7, 0.3, 0.0), axis=1) > 0.1       # a contact's footprint
    pts, H, gathered = _run(tx, lambda x: np.ones((len(x), 3)), scale=lambda x: np.linalg.norm(x - spot, axis=1),
                            eligible=eligible)
    step = 2 / 128
    near = np.linalg.norm(pts - spot, axis=1) < step / SCALE_FRACTION - step / np.sqrt(2)
    assert near.sum() > 20 and gathered[near].all()
    assert gathered[~eligible].all()
    assert gathered.mean() < 0.5


def test_cells_never_span_a_seam_between_islands():
    """Two quads 3 m apart in space whose UV islands touch: no cell interpolates across the seam, so
    each island reads only its own light (1 and 5 exactly)."""
    far = [(x + 3.0, y, z) for x, y, z in UNIT]
    _, mesh = uv_quads((UNIT, (0.0, 0.0, 0.5, 1.0)), (far, (0.5, 0.0, 1.0, 1.0)))
    tx = raster(mesh, 64, 64)
    pts, H, gathered = _run(tx, lambda x: np.where((x[:, 0] > 2)[:, None], 5.0, 1.0) * np.ones(3))
    np.testing.assert_allclose(H[:, 0], np.where(pts[:, 0] > 2, 5.0, 1.0), rtol=1e-12)
    assert gathered.mean() < 0.2


def test_bake_lightmap_adaptive_matches_its_own_gather_at_every_point_and_the_closed_form():
    """A grey floor under a small emitter square 0.6 m up (B = rho E F(dA -> square)): the adaptive
    lightmap against the gather at every
    sub-sample (cache=1), per texel, within 1% of the lit floor's peak, and against the closed form
    within TOLERANCE / 2 per texel and TOLERANCE / 10 rms; fewer than half the points are gathered."""
    E = 10.0
    b = SceneBuilder()
    b.face([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], rho=0.5)
    b.face([(-0.15, -0.15, 0.6), (-0.15, 0.15, 0.6), (0.15, 0.15, 0.6), (0.15, -0.15, 0.6)], rho=0.0, emission=E)
    scene = b.scene()
    result = bake(scene, patch_size=0.5)
    mesh = uv_mesh(scene, [0], [rect_uv(4, 0.0, 0.0, 1.0, 1.0)])
    tx = raster(mesh, 64, 64, inset=texel_inset(scene))
    stats = {}
    img, filled = texel_radiosity(result, tx, mesh["poly_face"], stats=stats)
    exact, _ = texel_radiosity(result, tx, mesh["poly_face"], cache=1)
    i, j = tx.ij
    a, e = img[j, i, 0].astype(float), exact[j, i, 0].astype(float)
    assert np.abs(a - e).max() <= 0.01 * e.max()
    x = tx.points
    F = point_to_parallel_rectangle(-0.15 - x[..., 0], 0.15 - x[..., 0], -0.15 - x[..., 1], 0.15 - x[..., 1], 0.6)
    truth = 0.5 * E * F.mean(axis=1)
    rel = a / truth - 1                    # corners predict midpoints within TOLERANCE: halves err ~1/4 of it
    assert np.abs(rel).max() <= TOLERANCE / 2 and np.sqrt((rel ** 2).mean()) <= TOLERANCE / 10
    assert stats["sub_samples"] == tx.points.shape[0] * tx.points.shape[1]
    assert stats["gathered"] < 0.5 * stats["sub_samples"]
