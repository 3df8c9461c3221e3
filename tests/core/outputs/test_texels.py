"""Lightmap texels (core.outputs.texels) against truth: exact coverage, points on the mesh, clamped
border samples on shared edges (no step across seams), overlapping islands, a large texture."""
import numpy as np

from radiosity_addon.core.outputs.texel_values import dilate, resolve
from radiosity_addon.core.outputs.texels import rasterize
from tests.support.builders import SceneBuilder, raster, rect_uv, uv_mesh, uv_quads

def _cross2(p, q):
    """z of the cross product of 2-D vectors (numpy 2 refuses 2-D np.cross)."""
    return p[..., 0] * q[..., 1] - p[..., 1] * q[..., 0]


TILTED = [(0, 0, 0), (1, 0, 0.3), (1, 1, 0.5), (0, 1, 0.2)]          # planar: z = 0.3 x + 0.2 y
UNIT = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]


def _rect_overlap(rect, W, H):
    """(H,W) exact area fraction of each texel inside the UV rectangle (u0, v0, u1, v1)."""
    u0, v0, u1, v1 = rect
    i, j = np.arange(W), np.arange(H)
    ox = np.clip(np.minimum(u1 * W, i + 1) - np.maximum(u0 * W, i), 0, None)
    oy = np.clip(np.minimum(v1 * H, j + 1) - np.maximum(v0 * H, j), 0, None)
    return oy[:, None] * ox[None, :]


def _image(tx, values, fill=0.0):
    img = np.full((tx.height * tx.width,) + values.shape[1:], fill, dtype=values.dtype)
    img[tx.texel] = values
    return img.reshape((tx.height, tx.width) + values.shape[1:])


# ---------------------------------------------------------------------------------- rasterising
def test_coverage_of_a_quad_is_exact_per_texel():
    """A quad (two triangles) on the UV rectangle [0.13,0.71] x [0.22,0.87] of a 37 x 23 image:
    each texel's coverage is its exact overlap with the rectangle, the covered texels are exactly
    those that overlap it, and coverage times texel area sums to the rectangle's area."""
    rect = (0.13, 0.22, 0.71, 0.87)
    _, mesh = uv_quads((TILTED, rect))
    tx = raster(mesh, 37, 23)
    truth = _rect_overlap(rect, 37, 23)
    cov = _image(tx, tx.coverage)
    np.testing.assert_allclose(cov, truth, atol=1e-12)
    covered = np.zeros(37 * 23, bool)
    covered[tx.texel] = True
    assert (covered.reshape(23, 37) == (truth > 0)).all()
    assert abs(tx.coverage.sum() / (37 * 23) - 0.58 * 0.65) < 1e-9
    assert tx.overlaps == 0 and (np.diff(tx.texel) > 0).all()
    i, j = tx.ij
    np.testing.assert_array_equal(j * 37 + i, tx.texel)


def test_coverage_of_a_triangle_and_two_islands():
    """A triangle island and a quad island: coverage sums to their UV areas (1e-9); every texel
    whose centre lies inside a UV triangle is covered; each texel's coverage agrees with a
    64 x 64 point count."""
    b = SceneBuilder()
    b.face([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    b.face(UNIT)
    scene = b.scene()
    tri_uv = np.array([(0.05, 0.1), (0.55, 0.3), (0.2, 0.62)])
    rect = (0.6, 0.55, 0.93, 0.91)
    mesh = uv_mesh(scene, [0, 1], [tri_uv, rect_uv(4, *rect)])
    W = H = 24
    tx = raster(mesh, W, H)
    tri_area = 0.5 * abs(_cross2(tri_uv[1] - tri_uv[0], tri_uv[2] - tri_uv[0]))
    assert abs(tx.coverage.sum() / (W * H) - (tri_area + 0.33 * 0.36)) < 1e-9
    # point counts: 64 x 64 per texel
    k = 64
    g = (np.arange(W * k) + 0.5) / (W * k)
    U, V = np.meshgrid(g, g)                     # rows: v
    uv2 = np.stack([U, V], -1).reshape(-1, 2)
    inside = np.zeros(len(uv2), bool)
    for t in mesh["triangles"]:
        a, b_, c = mesh["uv"][t]
        d = _cross2(b_ - a, c - a)
        l1 = _cross2(uv2 - a, c - a) / d
        l2 = _cross2(b_ - a, uv2 - a) / d
        inside |= (l1 >= 0) & (l2 >= 0) & (l1 + l2 <= 1)
    est = inside.reshape(H, k, W, k).mean(axis=(1, 3))
    cov = _image(tx, tx.coverage)
    assert np.abs(cov - est).max() < 0.035
    centre = inside.reshape(H, k, W, k)[:, k // 2, :, k // 2]      # the point nearest each centre
    assert (cov[centre] > 0).all()
    assert tx.overlaps == 0


def test_sub_samples_lie_on_the_planar_mesh_and_sample_a_linear_function_at_the_clamped_centre():
    """A tilted planar quad: every sub-sample lies on its plane with its normal; a linear function
    of position, resolved, equals its value at the texel's centre clamped to the island, exactly on
    wholly covered texels and within the change over one texel elsewhere."""
    rect = (0.13, 0.22, 0.71, 0.87)
    W, H = 29, 31
    _, mesh = uv_quads((TILTED, rect))
    tx = raster(mesh, W, H, samples=3)
    p = tx.points.reshape(-1, 3)
    np.testing.assert_allclose(p[:, 2], 0.3 * p[:, 0] + 0.2 * p[:, 1], atol=1e-12)
    n = np.array([-0.3, -0.2, 1.0]) / np.linalg.norm([-0.3, -0.2, 1.0])
    np.testing.assert_allclose(tx.normals.reshape(-1, 3), np.broadcast_to(n, p.shape), atol=1e-12)
    assert (tx.poly == 0).all()
    a = np.array([0.7, -1.3, 2.1])
    value = resolve((tx.points @ a)[..., None], tx)
    i, j = tx.ij
    c = np.stack([(i + 0.5) / W, (j + 0.5) / H], axis=1)
    s = (np.clip(c, rect[:2], rect[2:]) - rect[:2]) / (np.array(rect[2:]) - rect[:2])     # quad parameters
    X = np.array(TILTED, float)
    x = X[0] + s[:, :1] * (X[1] - X[0]) + s[:, 1:] * (X[3] - X[0])          # a parallelogram: affine
    err = np.abs(value[:, 0] - x @ a)
    full = tx.coverage == 1
    assert full.sum() > 200 and err[full].max() < 1e-12
    texel_3d = np.linalg.norm((X[1] - X[0]) / (0.58 * W)) + np.linalg.norm((X[3] - X[0]) / (0.65 * H))
    assert err.max() <= np.linalg.norm(a) * texel_3d
    assert err[~full].max() > 1e-6           # border texels do differ from the unclamped centre


def _bilinear(img, uv):
    """Bilinear lookup (texel centres at (i+0.5)/W, row 0 at v = 0, clamped at the image edge)."""
    H, W = img.shape[:2]
    x, y = uv[:, 0] * W - 0.5, uv[:, 1] * H - 0.5
    i0, j0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = (x - i0)[:, None], (y - j0)[:, None]

    def at(i, j):
        return img[np.clip(j, 0, H - 1), np.clip(i, 0, W - 1)]
    return ((1 - fx) * (1 - fy) * at(i0, j0) + fx * (1 - fy) * at(i0 + 1, j0)
            + (1 - fx) * fy * at(i0, j0 + 1) + fx * fy * at(i0 + 1, j0 + 1))


def test_islands_sharing_an_edge_show_no_step_across_the_seam():
    """A floor and a wall share the edge x = 1, z = 0 but lie in separate UV islands (the floor's
    right side, the wall's bottom side). The clamped sub-samples of the border texels lie exactly on
    the shared edge and span it; a smooth function of position, resolved, dilated and looked up
    bilinearly at the edge from either island, steps by less than its change over one texel. With
    an inset, the clamped points move that far into their own face."""
    floor = (UNIT, (0.05, 0.1, 0.439, 0.489))          # right side 0.1 texel into its column
    wall = ([(1, 0, 0), (1, 1, 0), (1, 1, 1), (1, 0, 1)], (0.53, 0.31, 0.93, 0.71))      # bottom: 0.16 texel
    _, mesh = uv_quads(floor, wall)
    W = H = 64
    tx = raster(mesh, W, H)
    p, clamped = tx.points, ~tx.inside
    on_edge = clamped & (np.abs(p[..., 0] - 1) < 1e-12) & (np.abs(p[..., 2]) < 1e-12)
    for q in (0, 1):
        mine = on_edge & (tx.poly == q)
        assert mine.sum() >= 20
        y = p[..., 1][mine]
        assert y.min() < 0.02 and y.max() > 0.98

    def f(x):
        return np.sin(3 * x[..., 0]) + np.cos(2 * x[..., 1]) + 2 * x[..., 2] ** 2 + x[..., 2]
    value = resolve(f(p)[..., None], tx)
    img, _ = dilate(_image(tx, value), _image(tx, np.ones(len(tx), bool), False), 3)
    y = np.linspace(0.01, 0.99, 200)
    uv_floor = np.stack([np.full_like(y, 0.439), 0.1 + 0.389 * y], 1)
    uv_wall = np.stack([0.53 + 0.4 * y, np.full_like(y, 0.31)], 1)
    step = np.abs(_bilinear(img, uv_floor) - _bilinear(img, uv_wall))[:, 0]
    grad = np.sqrt((3 * np.cos(3)) ** 2 + (2 * np.sin(2 * y)) ** 2 + 1.0)   # |grad f| on the edge
    texel_3d = 1 / (0.389 * W)
    assert (step <= grad * texel_3d).all()
    assert step.mean() <= 0.25 * (grad * texel_3d).mean()
    inset = 1e-3
    ti = raster(mesh, W, H, inset=inset)
    q = ti.points[on_edge]
    off = np.where(ti.poly[on_edge] == 0, 1 - q[:, 0], q[:, 2])          # distance into the own face
    assert (off >= inset * (1 - 1e-9)).all() and (off < 2 * inset).all()


def test_overlapping_islands_are_reported():
    """Two quads at different places whose UV rectangles overlap on [0.4,0.6] x [0.1,0.6] of a
    20 x 20 image: the 4 x 10 texels there are reported; a copy of a quad at the same place with
    the same UVs is not an overlap, a copy facing the other way is."""
    A = (UNIT, (0.1, 0.1, 0.6, 0.6))
    B = ([(2, 0, 0), (3, 0, 0), (3, 1, 0), (2, 1, 0)], (0.4, 0.1, 0.9, 0.6))
    _, mesh = uv_quads(A, B)
    tx = raster(mesh, 20, 20)
    i, j = tx.ij
    assert tx.overlaps == 40
    assert ((i[tx.overlap] >= 8) & (i[tx.overlap] < 12) & (j[tx.overlap] >= 2) & (j[tx.overlap] < 12)).all()
    _, same = uv_quads(A, A)
    assert raster(same, 20, 20).overlaps == 0
    _, flipped = uv_quads(A, (UNIT[::-1], (0.1, 0.1, 0.6, 0.6)))
    assert raster(flipped, 20, 20).overlaps == 100


# ---------------------------------------------------------------------------------- dilate, resolve
def test_rasterising_a_1024_texture_of_20000_triangles():
    """10,000 quads (20,000 triangles), each its own UV island with a 2-texel margin, on a
    1024 x 1024 image: the covered area is exact, nothing overlaps, every sub-sample lies on its
    quad (no quadratic blow-up: pairs come from the triangles' texel boxes)."""
    n, W, m = 100, 1024, 2 / 1024
    I, J = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(n), indexing="ij"))
    q = len(I)
    base = np.stack([I, J], 1) / n
    offs = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    xy = base[:, None] + offs / n
    pos = np.concatenate([xy, np.zeros_like(xy[..., :1])], axis=2).reshape(-1, 3)
    uv = (base[:, None] + m + offs * (1 / n - 2 * m)).reshape(-1, 2)
    c = np.arange(4 * q).reshape(q, 4)
    tris = np.concatenate([c[:, [0, 1, 2]], c[:, [0, 2, 3]]])
    assert len(tris) == 20000
    tx = rasterize(uv, pos, np.tile([0, 0, 1.0], (4 * q, 1)), np.repeat(np.arange(q), 4), tris, W, W)
    assert abs(tx.coverage.sum() / W ** 2 - q * (1 / n - 2 * m) ** 2) < 1e-9
    assert tx.overlaps == 0 and len(tx) > 0.35 * W * W
    own = base[tx.poly]                                              # (N,S,2) the quad's lower corner
    assert ((tx.points[..., :2] >= own - 1e-12) & (tx.points[..., :2] <= own + 1 / n + 1e-12)).all()
