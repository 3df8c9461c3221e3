"""What shown points show (core.outputs.shading): the image textures' filtering as Blender's Image
Texture node does it, light-only contents, and texture detail at corners and in texels against the
closed-form form factor of a small emitter. Textures store their texels as float32 (1e-6 relative)."""
import numpy as np
import pytest

from radiosity_addon.core import InvalidScene, bake
from radiosity_addon.core.outputs.corners import corner_radiosity
from radiosity_addon.core.outputs.shading import MeshTextures, Texture, shown, srgb_to_linear
from radiosity_addon.core.outputs.texel_values import texel_radiosity, texture_attributes
from radiosity_addon.core.outputs.texels import texel_inset
from tests.support.builders import SceneBuilder, corner_mesh, raster, rect_uv, uv_mesh
from tests.support.closed_forms import point_to_parallel_rectangle

RNG = np.random.default_rng(7)
PIXELS = RNG.random((3, 4, 3))            # H = 3 rows, W = 4 columns


def _centre(i, j, W=4, H=3):
    return np.array([[(i + 0.5) / W, (j + 0.5) / H]])


def test_a_texture_reads_its_texels_at_their_centres_and_blends_linearly_between_them():
    linear, closest = Texture(PIXELS), Texture(PIXELS, interpolation="Closest")
    for i in range(4):
        for j in range(3):
            np.testing.assert_allclose(linear.colour(_centre(i, j))[0], PIXELS[j, i], rtol=1e-6)
            np.testing.assert_allclose(closest.colour(_centre(i, j) + 0.1 / 4)[0], PIXELS[j, i], rtol=1e-6)
    between = np.array([[2.0 / 4, 1.5 / 3]])           # half way between the centres of (1,1) and (2,1)
    np.testing.assert_allclose(linear.colour(between)[0], 0.5 * (PIXELS[1, 1] + PIXELS[1, 2]), rtol=1e-6)
    # 1.25 texel centres across from (1,0) and 0.75 up: weights 3/4, 1/4 along u and 1/4, 3/4 along v
    quarter = np.array([[1.75 / 4, 1.25 / 3]])
    expect = 0.25 * (0.75 * PIXELS[0, 1] + 0.25 * PIXELS[0, 2]) + 0.75 * (0.75 * PIXELS[1, 1] + 0.25 * PIXELS[1, 2])
    np.testing.assert_allclose(linear.colour(quarter)[0], expect, rtol=1e-6)
    # the material's factor scales the colour into a reflectance
    np.testing.assert_allclose(Texture(PIXELS, scale=(0.5, 0.2, 1.0)).reflectance(between)[0],
                               linear.colour(between)[0] * (0.5, 0.2, 1.0), rtol=1e-6)


def test_extensions_wrap_clamp_clip_and_mirror_outside_the_image():
    uv = RNG.random((50, 2))
    repeat = Texture(PIXELS)
    np.testing.assert_allclose(repeat.colour(uv + (1.0, -2.0)), repeat.colour(uv), atol=1e-6)
    extend = Texture(PIXELS, extension="EXTEND", interpolation="Closest")
    np.testing.assert_allclose(extend.colour(np.array([[-0.4, 1.7]]))[0], PIXELS[2, 0])
    np.testing.assert_allclose(extend.colour(np.array([[5.0, 0.5]]))[0], PIXELS[1, 3])
    clip = Texture(PIXELS, extension="CLIP")
    assert (clip.colour(np.array([[-0.01, 0.5], [0.5, 1.2]])) == 0).all()
    assert (clip.colour(_centre(1, 1)) > 0).all()
    mirror = Texture(PIXELS, extension="MIRROR", interpolation="Closest")
    np.testing.assert_allclose(mirror.colour(-uv[:, :1] * (1, 0) + uv * (0, 1)), mirror.colour(uv), atol=1e-6)
    np.testing.assert_allclose(mirror.colour(np.array([[1.1, 0.5]]))[0], PIXELS[1, 3])


def test_a_mapping_transform_and_srgb_images_are_read_as_cycles_reads_them():
    uv = RNG.random((40, 2))
    # a Mapping node (Point) scaling by 2 and moving by (0.1, 0.3): the image at 2 uv + (0.1, 0.3)
    mapped = Texture(PIXELS, transform=[[2, 0, 0.1], [0, 2, 0.3]])
    np.testing.assert_allclose(mapped.colour(uv), Texture(PIXELS).colour(2 * uv + (0.1, 0.3)), atol=1e-6)
    # an 8-bit sRGB image is filtered in its encoding, then made linear: half way between black
    # and white reads srgb_to_linear(0.5) = 0.214, not 0.5
    bw = np.array([[[0.0] * 3, [1.0] * 3]])
    np.testing.assert_allclose(Texture(bw, srgb=True).colour(np.array([[0.5, 0.5]]))[0], 0.21404, atol=1e-5)
    np.testing.assert_allclose(srgb_to_linear([0.0, 0.04045, 1.0]), [0.0, 0.04045 / 12.92, 1.0], atol=1e-6)
    with pytest.raises(InvalidScene):
        Texture(PIXELS, extension="WRAP")
    with pytest.raises(InvalidScene):
        Texture(np.zeros((0, 3, 3)))


def test_a_box_reads_the_exact_mean_of_the_texels_it_covers():
    """Boxes wider than SAT_FOOTPRINT image texels read the area-weighted mean of the texels they
    cover (summed-area table): aligned to texels, across the image's edge (Repeat wraps, Mirror runs
    back, Clip counts black, Extend keeps the inside), and cutting texels in part; smaller boxes
    their filtered samples."""
    big = RNG.random((40, 60, 3))                                     # 40 rows, 60 columns
    tex = Texture(big)
    # columns 10..39, rows 8..31 exactly: their plain mean
    uv, half = np.array([[25 / 60, 20 / 40]]), np.array([[15 / 60, 12 / 40]])
    np.testing.assert_allclose(tex.box(uv, half)[0], big[8:32, 10:40].reshape(-1, 3).mean(axis=0), rtol=1e-6)
    # across the right edge: columns 50..59 and 0..9 (Repeat), or only 50..59 inside (Extend), or
    # those with the outside black (Clip)
    uv, half = np.array([[1.0, 0.5]]), np.array([[10 / 60, 20 / 40]])
    wrapped = np.concatenate([big[:, 50:], big[:, :10]], axis=1).reshape(-1, 3).mean(axis=0)
    np.testing.assert_allclose(tex.box(uv, half)[0], wrapped, rtol=1e-6)
    inside = big[:, 50:].reshape(-1, 3).mean(axis=0)
    np.testing.assert_allclose(Texture(big, extension="EXTEND").box(uv, half)[0], inside, rtol=1e-6)
    np.testing.assert_allclose(Texture(big, extension="CLIP").box(uv, half)[0], 0.5 * inside, rtol=1e-6)
    # Mirror: past the right edge the image runs back, so columns 50..59 twice
    np.testing.assert_allclose(Texture(big, extension="MIRROR").box(uv, half)[0], inside, rtol=1e-6)
    uv, half = np.array([[0.0, 0.0]]), np.array([[10 / 60, 10 / 40]])      # a corner: rows and columns 0..9 four times
    np.testing.assert_allclose(Texture(big, extension="MIRROR").box(uv, half)[0],
                               big[:10, :10].reshape(-1, 3).mean(axis=0), rtol=1e-6)
    # a box cutting texels: half of column 10 and of column 40 count
    uv, half = np.array([[25.5 / 60, 0.5]]), np.array([[15 / 60, 0.5]])
    w = np.ones(60)
    w[:10], w[41:], w[10], w[40] = 0, 0, 0.5, 0.5
    expect = (big * w[None, :, None]).sum(axis=(0, 1)) / (w.sum() * 40)
    np.testing.assert_allclose(tex.box(uv, half)[0], expect, rtol=1e-6)
    # a box under one texel reads the filtered colour at its centre
    uv = np.array([[0.3, 0.6]])
    np.testing.assert_allclose(tex.box(uv, np.array([[1e-4, 1e-4]]))[0], tex.colour(uv)[0], rtol=1e-9)


def test_shown_light_is_the_irradiance_radiance_the_exitance_with_the_texture_where_there_is_one():
    H = RNG.random((4, 3))
    E, R = RNG.random((4, 3)), 0.5 * RNG.random((4, 3))
    point = np.full((4, 3), np.nan)
    point[1] = (0.1, 0.2, 0.3)
    np.testing.assert_array_equal(shown("LIGHT", H, E, R, point), H)
    out = shown("RADIANCE", H, E, R, point)
    np.testing.assert_allclose(out[[0, 2, 3]], (E + R * H)[[0, 2, 3]])
    np.testing.assert_allclose(out[1], E[1] + (0.1, 0.2, 0.3) * H[1])


# ------------------------------------------------------------------------- against a closed form
E_EMIT = 10.0
CELLS = RNG.random((5, 5, 3))                 # a 5 x 5 image, read with Closest: one colour per cell
UV_FLOOR = (0.03, 0.04, 0.61, 0.62)           # the floor's UV rectangle


def _emitter_scene():
    """A grey floor 2 m square (rho 0.5, textured) under a small black emitter 0.6 m up."""
    b = SceneBuilder()
    b.face([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], rho=0.5)
    b.face([(-0.15, -0.15, 0.6), (-0.15, 0.15, 0.6), (0.15, 0.15, 0.6), (0.15, -0.15, 0.6)], rho=0.0,
           emission=E_EMIT)
    return b.scene()


def _cell_colour(x):
    """The image colour (Closest) at floor points x (...,3) through the floor's UV rectangle."""
    u0, v0, u1, v1 = UV_FLOOR
    u = u0 + (x[..., 0] + 1) / 2 * (u1 - u0)
    v = v0 + (x[..., 1] + 1) / 2 * (v1 - v0)
    return CELLS[np.floor(v * 5).astype(int), np.floor(u * 5).astype(int)]


def _floor_light(x):
    """Irradiance (W/m^2) at floor points x (...,3) from the emitter: E F(dA -> square)."""
    return E_EMIT * point_to_parallel_rectangle(-0.15 - x[..., 0], 0.15 - x[..., 0], -0.15 - x[..., 1],
                                                0.15 - x[..., 1], 0.6)


def test_texels_show_the_texture_in_every_texel_and_light_only_the_irradiance():
    """Per texel: radiance = the mean over its sub-samples of scale x the image's colour there x the
    closed-form irradiance; light-only = the mean irradiance; the emitter's texels (no texture)
    keep their emission in radiance."""
    scene = _emitter_scene()
    result = bake(scene, patch_size=0.5)
    uv = [rect_uv(4, *UV_FLOOR), rect_uv(4, 0.7, 0.7, 0.95, 0.95)]
    mesh = uv_mesh(scene, [0, 1], uv)
    textures = MeshTextures([mesh["uv"]], [0, -1], [Texture(CELLS, scale=(1.0, 0.5, 0.8), interpolation="Closest")])
    tx = raster(mesh, 40, 40, inset=texel_inset(scene), attributes=texture_attributes(textures))
    # every sub-sample gathered (cache=1): the texture's colour on the exact irradiance
    img, filled = texel_radiosity(result, tx, mesh["poly_face"], textures=textures, cache=1)
    light, _ = texel_radiosity(result, tx, mesh["poly_face"], contents="LIGHT", textures=textures, cache=1)
    i, j = tx.ij
    floor = tx.poly[:, 0] == 0
    use = np.where(tx.inside.any(axis=1)[:, None], tx.inside, True)[floor]
    x = tx.points[floor]
    H = _floor_light(x)
    truth = (_cell_colour(x) * (1.0, 0.5, 0.8) * H[..., None] * use[..., None]).sum(axis=1) / use.sum(axis=1)[:, None]
    np.testing.assert_allclose(img[j, i][floor], truth, rtol=1e-5)
    np.testing.assert_allclose(light[j, i][floor], ((H * use).sum(axis=1) / use.sum(axis=1))[:, None] * np.ones(3),
                               rtol=1e-5)
    # the texture's detail is there: texels of one row differ as the cells do, far beyond the light's change
    assert np.ptp(img[j, i][floor][:, 0] / light[j, i][floor][:, 0]) > 0.5
    np.testing.assert_allclose(img[j, i][~floor], E_EMIT, rtol=1e-6)
    with pytest.raises(InvalidScene):      # textured texels without their UVs
        texel_radiosity(result, raster(mesh, 8, 8, inset=texel_inset(scene)), mesh["poly_face"], textures=textures)


def test_corners_reflect_the_texture_at_their_uv_and_light_only_is_the_irradiance():
    scene = _emitter_scene()
    result = bake(scene, patch_size=0.5)
    mesh = corner_mesh(scene)
    corner_uv = np.concatenate([rect_uv(4, *UV_FLOOR), rect_uv(4, 0.7, 0.7, 0.95, 0.95)]) + 1e-3
    plain, _ = corner_radiosity(result, mesh)
    light, _ = corner_radiosity(result, mesh, contents="LIGHT")
    mesh.textures = MeshTextures([corner_uv], [0, -1], [Texture(CELLS, interpolation="Closest")])
    textured, _ = corner_radiosity(result, mesh)
    floor = mesh.corner_poly == 0
    x = mesh.corner_pos[floor]
    np.testing.assert_allclose(light[floor, 0], _floor_light(x), rtol=2e-3)   # gathered just inside the corner
    np.testing.assert_allclose(plain[floor], 0.5 * light[floor], rtol=1e-12)
    colour = CELLS[np.floor(corner_uv[floor, 1] * 5).astype(int), np.floor(corner_uv[floor, 0] * 5).astype(int)]
    np.testing.assert_allclose(textured[floor], colour * light[floor], rtol=1e-6)
    # the emitter's corners: its emission in radiance, none of it in light-only
    np.testing.assert_allclose(textured[~floor], plain[~floor], rtol=1e-6)
    assert (plain[~floor] >= E_EMIT).all() and (light[~floor] < 0.5).all()
