"""Corner values (core.outputs.corners): one gather per vertex and normal, moved off creases and contact
lines, checked on a furnace with every kind of contact and on a lit room's creases."""
from dataclasses import replace

import numpy as np

from radiosity_addon.core import PointLight, Sky, bake
from radiosity_addon.core.outputs.corners import corner_radiosity, gather_points, side_scores
from tests.support.builders import SceneBuilder, corner_mesh, furnace_scene
from tests.support.closed_forms import point_to_parallel_rectangle


def test_every_corner_of_a_furnace_reads_the_furnace_value():
    """B = E / (1 - rho) = 2 at every corner: on the floor grid around and under the standing box,
    on the box's bottom (a contact), on the intersecting boxes, on both sides of the plate 1 mm
    above the floor, at the room's creases. Corners inside the other box are moved out first."""
    scene = furnace_scene()
    result = bake(scene, patch_size=0.25, solver="conjugate_gradient", tolerance=1e-7)
    mesh = corner_mesh(scene)
    B, valid = corner_radiosity(result, mesh)
    assert valid.mean() > 0.95
    np.testing.assert_allclose(B[valid], 2.0, rtol=0.01)
    two = scene.two_sided[mesh.poly_face[mesh.corner_poly]]
    Bb, vb = corner_radiosity(result, mesh, flip=True)
    np.testing.assert_allclose(Bb[two & vb], 2.0, rtol=0.01)


def test_gather_points_leave_creases_and_share_vertices():
    """Corners that share a vertex and a normal share a point; a room's corner vertex gets one point
    per wall, each inside its wall and, moved 8 ray epsilons diagonally, off the other walls by
    8 / sqrt(2) of them."""
    b = SceneBuilder()
    b.box((0, 0, 0), (1, 1, 1), outward=False)
    scene = b.scene()
    mesh = corner_mesh(scene)
    key, x, n, poly, _, _ = gather_points(mesh, scene.ray_epsilon)
    assert len(x) == 24                        # 8 vertices x 3 walls: no two walls share a normal
    own = np.abs(np.einsum("ij,ij->i", x - scene.vertices[[scene.faces[f][0] for f in poly]], n))
    assert (own < 1e-12).all()
    off = np.sort(np.abs(np.concatenate([x, 1 - x], axis=1)), axis=1)[:, 1]     # 2nd nearest wall plane
    np.testing.assert_allclose(off, 8 / np.sqrt(2) * scene.ray_epsilon, rtol=1e-6)


def test_a_room_corner_reads_its_own_wall_not_the_other_one():
    """A closed white room lit by a lamp near one wall: at the room's corners, the gathered value on
    each wall agrees with a gather at a point 1 mm into that wall (the value there changes
    smoothly): the corner point neither starts inside the other walls nor reads them. Both are
    estimates, each with the noise of its near reads (the other walls' light read where the rays
    hit them, from 16 rays each): 1.2% rms apart, 3.3% at worst (0.6% and 1.8% when those walls
    were read at their patches' means; a corner reading the other wall's back differs by half)."""
    b = SceneBuilder()
    b.box((0, 0, 0), (2, 2, 2), rho=0.6, outward=False)
    scene = b.scene([PointLight((0.3, 1.0, 1.7), (50, 50, 50))])
    result = bake(scene, patch_size=0.25, gather_error=0.02)        # noise well below the 3% compared
    mesh = corner_mesh(scene)
    B, _ = corner_radiosity(result, mesh)
    c = mesh.poly_centroid[mesh.corner_poly]
    inward = mesh.corner_pos + 1e-3 * (c - mesh.corner_pos) / np.linalg.norm(c - mesh.corner_pos, axis=1,
                                                                               keepdims=True)
    ref = result.radiosity_at(inward, mesh.corner_normal, mesh.poly_face[mesh.corner_poly])
    np.testing.assert_allclose(B, ref, rtol=0.05)
    assert np.sqrt(np.mean((B / ref - 1) ** 2)) < 0.02


def test_side_scores_pick_the_side_that_sees_the_scene():
    """A two-sided ground with a box on it under the sky: the top sees another region (the box), the
    bottom sees only open sky."""
    b = SceneBuilder()
    g = b.grid(-2, 2, -2, 2, 0.0, 4, two_sided=True)
    b.box((-0.5, -0.5, 0), (0.5, 0.5, 1.0))
    scene = b.scene([Sky((1, 1, 1))])
    result = bake(scene, patch_size=0.5)
    s = side_scores(result)[g]
    assert (s[:, 0, 0] > s[:, 1, 0]).sum() >= 12       # top reaches the box more than the bottom does
    assert (s[:, 1, 1] == 0).all()                      # the bottom reaches nothing at all


def test_smooth_sphere_resting_on_the_floor_reads_the_furnace_value_at_its_pole():
    """A smooth UV sphere resting on a one-sided floor touches it at one vertex: the pole's corners lie
    in the floor's plane and face it, their faces meet the floor at an angle (not a face contact), and
    their rays, lifted along the tilted pole triangles, start just below the floor. They must read the
    floor (B = 2 in this furnace), not the void under it (B = E = 1)."""
    b = SceneBuilder()
    b.grid(0, 2, 0, 2, 0.0, 6, rho=0.5, emission=1.0)
    b.box((0, 0, 0), (2, 2, 2), rho=0.5, emission=1.0, outward=False, skip=("bottom",))
    sphere = b.uv_sphere((1.0, 1.0, 0.3), 0.3, 24, 12, rho=0.5, emission=1.0)
    scene = b.scene()
    result = bake(scene, patch_size=0.25, solver="conjugate_gradient", tolerance=1e-7)
    mesh = corner_mesh(scene, sphere, flat=False)
    B, valid = corner_radiosity(result, mesh)
    pole = mesh.corner_pos[:, 2] < 1e-9
    assert pole.sum() == 24 and valid.all()
    np.testing.assert_allclose(B, 2.0, rtol=0.01)


def test_two_sided_smooth_sphere_reads_its_outside_at_every_vertex():
    """A two-sided smooth UV sphere under a point lamp and a uniform sky L, nothing else: each lit
    corner reads rho (pi L + P cos / (4 pi d^2)) with its smooth normal (a convex surface sees
    nothing of itself, all of the sky). The
    corners' gather points sit on their vertices, in the planes of the neighbouring faces: those
    neighbours' backs (the dark inside) must not be taken for a surface the point rests on."""
    b = SceneBuilder()
    sphere = b.uv_sphere((0.0, 0.0, 0.0), 0.5, 24, 12, rho=0.5, two_sided=True)
    lamp, P = np.array([0.3, 0.2, 2.0]), 40.0
    result = bake(b.scene([PointLight(lamp, (P, P, P)), Sky((0.2, 0.2, 0.2))]), patch_size=0.2)
    mesh = corner_mesh(result.scene, sphere, flat=False)
    B, valid = corner_radiosity(result, mesh)
    d = lamp - mesh.corner_pos
    r = np.linalg.norm(d, axis=1)
    cos = np.einsum("ij,ij->i", d / r[:, None], mesh.corner_normal)
    lit = cos > 0.3
    assert lit.sum() > 100 and valid.all()
    np.testing.assert_allclose(B[lit, 0], 0.5 * (np.pi * 0.2 + P * cos[lit] / (4 * np.pi * r[lit] ** 2)), rtol=0.02)


def test_a_corner_normal_tilted_off_its_triangle_is_gathered_above_it():
    """A flat-shaded quad that is not planar (Suzanne's, at level 0) gives its corners the polygon's
    normal, a degree or so off the triangle each is baked on. Moved into the face within that
    normal's tangent plane, a corner's point sank under its triangle wherever the plane tilts down
    towards the face's centre (by up to 0.16 ray epsilons at the slope UNDER_TOL allowed, 0.02);
    its gather rays then started behind its own triangle and read its dark back: on Suzanne,
    corners that Cycles reads 0.2-0.5 read 0.0002. Here a black ceiling faces a glowing 20 m floor
    1 m below (exitance M, read by the gather's rays): every corner's irradiance is M times the
    point-to-rectangle form factor, whatever the tilt. (With the old tolerance the sunk points read
    9-21% low at slopes 0.012-0.018, measured.)"""
    M, h, L = 2.0, 1.0, 10.0
    b = SceneBuilder()
    b.grid(-L, L, -L, L, 0.0, 4, rho=0.0, emission=M)
    ceiling = b.grid(-1, 1, -1, 1, h, 4, rho=0.0, up=False)
    scene = b.scene()
    result = bake(scene, patch_size=0.5)
    mesh = corner_mesh(scene, ceiling)
    for slope in (0.006, 0.012, 0.018):
        for a in np.radians([0, 90, 200]):
            tilt = np.array([slope * np.cos(a), slope * np.sin(a), -1.0])
            n = np.tile(tilt / np.linalg.norm(tilt), (len(mesh.corner_pos), 1))
            m = replace(mesh, corner_normal=n, corner_face_normal=np.tile([0.0, 0.0, -1.0], (len(n), 1)))
            key, x, _, _, _, _ = gather_points(m, scene.ray_epsilon)
            assert (x[:, 2] <= h + 1e-12).all()                    # on or below the ceiling's plane
            H, _ = corner_radiosity(result, m, contents="LIGHT")
            exact = M * np.array([point_to_parallel_rectangle(-L - p[0], L - p[0], -L - p[1], L - p[1], h)
                                  for p in x[key]])
            np.testing.assert_allclose(H[:, 0], exact, rtol=0.01)     # the tilt and the rays: < 0.9%


def test_a_smooth_corner_takes_no_light_from_behind_its_triangle():
    """An octahedron shaded smooth (each corner's normal along its vertex's axis, 54.7 degrees from
    its triangle's) under a uniform sky, nothing else. Cycles' diffuse surface takes light only from
    directions in front of both the shading normal and the triangle, so each corner reflects the sky
    over that part of its hemisphere: B = rho pi L (1 + cos theta) / 2, 21% less than the whole sky
    (which the corners read before, 26.8% too bright). The convex shape sees nothing of itself there:
    every ray escapes, the value is exact."""
    c, r = np.array([0.0, 0.0, 2.0]), 0.5
    b = SceneBuilder()
    b.octahedron(c, r, rho=0.8)
    scene = b.scene([Sky((1.0, 1.0, 1.0))])
    result = bake(scene, patch_size=0.25)
    mesh = corner_mesh(scene)
    mesh = replace(mesh, corner_normal=(mesh.corner_pos - c) / r,
                   corner_face_normal=scene.face_normal[mesh.poly_face[mesh.corner_poly]])
    B, valid = corner_radiosity(result, mesh)
    assert valid.all()
    np.testing.assert_allclose(B, 0.8 * np.pi * (1 + 1 / np.sqrt(3)) / 2, rtol=1e-6)
