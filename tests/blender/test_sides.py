"""The side a two-sided bake shows in `Radiosity` (core.outputs.sides.chosen_sides), and the side it
does not show.

Shown: the front, the side Blender and Cycles bake, unless the front sees none of the other objects
and the back, the inside of a closed shape, does (a room modelled with outward normals, furnished or
lit inside); the summary names every object shown from its back; Object.radiosity_side wins. Checked
against Cycles and closed forms: an open box (5 sides, not joined) in a room open at the front, a
room with outward normals and a box inside, a closed box alone in the sun, a plane over a ground, a
lamp shade alone.

Not shown: an object's inside shows its patch values (no gather), and they are right: a glowing
closed sphere (both sides emit radiance 0.1 and reflect 0.5) under a lamp, beside a floor, is a
furnace inside, exactly 0.2 at every inside corner, while the top of its outside reads more. (The
floor's underside faces nothing: it shows its patches too.)"""
import os
import sys

import bmesh
import bpy
import numpy as np

from tests.support.blender import attribute, corner_positions, cycles_bake, point_irradiance, select_only


ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "bench"))
import scenes  # noqa: E402


def _count_gathers(monkeypatch):
    """A list that gets the `flip` of every corner gather the bake's sides make from now on."""
    from radiosity_addon.core.outputs import sides
    gathered = []
    real = sides.corner_radiosity

    def counting(result, mesh, flip=False, **kw):
        gathered.append(flip)
        return real(result, mesh, flip=flip, **kw)
    monkeypatch.setattr(sides, "corner_radiosity", counting)
    return gathered


def test_inside_of_a_closed_sphere_shows_its_patches_and_reads_the_furnace_value(monkeypatch):
    import radiosity_addon
    scenes._start()
    glow = scenes.glowing_diffuse_material("glow", 0.5, 0.1)
    sphere = scenes._primitive(bpy.ops.mesh.primitive_uv_sphere_add, "sphere", glow, smooth=True,
                               segments=32, ring_count=16, radius=0.5, location=(0, 0, 1))
    floor = scenes.mesh_object("floor", [scenes.rect((-2, -2, 0), (4, 0, 0), (0, 4, 0), 0.25)],
                               scenes.diffuse_material("grey", (0.5, 0.5, 0.5)))
    scenes.lamp("lamp", "POINT", (0.5, 0.3, 3.0), 200.0)
    scenes.set_world()
    gathered = _count_gathers(monkeypatch)

    radiosity_addon.register()
    try:
        select_only(sphere, floor)
        assert bpy.context.scene.radiosity.two_sided
        assert bpy.ops.radiosity.bake() == {"FINISHED"}
        assert gathered == [False, False]          # the fronts; not the inside, not the floor's underside
        inside = attribute(sphere, "Radiosity_back")[:, :3]
        np.testing.assert_allclose(inside, 0.2, rtol=0.01)
        outside = attribute(sphere, "Radiosity")[:, :3]
        assert (outside >= 0.1).all() and outside.max() > 0.3       # its own glow, and the lamp on top
    finally:
        radiosity_addon.unregister()


RHO = 0.7


def _grey(name, rho=RHO):
    return scenes.diffuse_material(name, (rho, rho, rho))


def _bake(*objs, quality="PREVIEW"):
    """Bake the objects (PREVIEW: the side rule needs no finer patches; the values checked are
    direct light, exact either way); returns the summary."""
    bpy.context.scene.radiosity.quality = quality
    select_only(*objs)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    return bpy.context.scene.radiosity.last_summary


def _shows(obj, side):
    """`Radiosity` holds the `side` attribute ("front" / "back") at every corner."""
    np.testing.assert_array_equal(attribute(obj), attribute(obj, f"Radiosity_{side}"))


def _top_corners(obj):
    """Indices of the corners of the polygons facing +z at the object's highest point."""
    me = obj.data
    top = max(v.co.z for v in me.vertices)
    return np.array([c for p in me.polygons if p.normal.z > 0.999 and abs(p.center.z - top) < 1e-6
                     for c in range(p.loop_start, p.loop_start + p.loop_total)])


def test_inside_of_a_mesh_of_several_islands_shows_its_patches(monkeypatch):
    """Suzanne (Add > Monkey: a head and two eyes, three islands of one mesh) glowing as a furnace
    over a floor under a lamp: her inside sees her own eyes, not another object, so it is her
    inside (its patches are shown, no gather; it was gathered while the eyes counted as another
    object, 6-7 s per head in the furnished room), and reads the furnace value there."""
    import radiosity_addon
    scenes._start()
    glow = scenes.glowing_diffuse_material("glow", 0.5, 0.1)
    head = scenes._primitive(bpy.ops.mesh.primitive_monkey_add, "head", glow, smooth=True, subsurf_levels=1,
                             size=1.0, location=(0, 0, 1))
    floor = scenes.mesh_object("floor", [scenes.rect((-2, -2, 0), (4, 0, 0), (0, 4, 0), 0.25)],
                               scenes.diffuse_material("grey", (0.5, 0.5, 0.5)))
    scenes.lamp("lamp", "POINT", (0.5, -2.0, 3.0), 200.0)
    scenes.set_world()
    gathered = _count_gathers(monkeypatch)

    radiosity_addon.register()
    try:
        select_only(head, floor)
        assert bpy.ops.radiosity.bake() == {"FINISHED"}
        assert gathered == [False, False]          # the fronts; not her inside, not the floor's underside
        inside = attribute(head, "Radiosity_back")[:, :3]
        np.testing.assert_allclose(np.median(inside), 0.2, rtol=0.01)
    finally:
        radiosity_addon.unregister()

def test_open_box_in_a_room_shows_its_lit_outside_as_cycles_does(addon):
    """A box without a bottom (0.6 m, five 6 x 6 grids, normals outward, not joined: one island and
    one connected region each) on the floor of a 2 m room open at its front (a Cornell box), a point
    lamp above it. The inside of its top sees the other sides (other regions) with all of its light,
    the outside lets some escape through the opening: the old rule showed the dark inside (top
    corners 0.02 where Cycles reads 2.9). Now the top reads its lit outside: at least
    rho E_direct / pi at every corner (the inside gets no direct light), and Cycles' per-corner bake
    of the same side. (Welded into one mesh the open box showed its front before too: its inside
    then sees another region, the floor, with 20% of its light only.)"""
    lamp, P = (0.2, 0.1, 1.6), 100.0
    room = scenes.box_object("Room", (-1, -1, 0), (1, 1, 2), 0.25, _grey("walls", 0.6), inward=True,
                             holes={2: (0.0, 1.0, 0.0, 1.0)})
    sides = [scenes.rect(o, u, v, 0.1) for k, (o, u, v) in
             enumerate(scenes.box_rects((-0.3, -0.3, 0.0), (0.3, 0.3, 0.6))) if k != 0]   # no bottom
    box = scenes.mesh_object("OpenBox", sides, _grey("box"), weld=0)
    scenes.lamp("Lamp", "POINT", lamp, P)
    scenes.set_world()
    summary = _bake(box, room, quality="FINAL")
    assert "shown from the back" not in summary, summary
    _shows(box, "front")
    top = _top_corners(box)
    x = corner_positions(box)[top]
    direct = RHO * point_irradiance(lamp, P, x, np.tile((0, 0, 1), (len(x), 1))) / np.pi
    ours = attribute(box)[top, 0]
    inside = attribute(box, "Radiosity_back")[top, 0]
    assert (ours >= 0.99 * direct).all() and (inside < 0.1 * direct).all(), (ours.min(), inside.max())
    ref = cycles_bake(box, samples=64)[top, 0]
    print(f"open box top: ours {ours.mean():.4f}, Cycles {ref.mean():.4f}, inside {inside.mean():.4f}, "
          f"rho E_direct / pi {direct.mean():.4f}, rms {np.sqrt(np.mean((ours / ref - 1) ** 2)):.4f}")
    assert abs(ours.mean() / ref.mean() - 1) < 0.03
    assert np.sqrt(np.mean((ours / ref - 1) ** 2)) < 0.06


def _furnished_room_with_outward_normals():
    """A 2 m room made as an ordinary closed box (normals outward), a closed box inside, a lamp
    inside; black world: the room's outside sees nothing."""
    lamp, P = (0.2, 0.1, 1.6), 100.0
    room = scenes.box_object("Room", (-1, -1, 0), (1, 1, 2), 0.25, _grey("walls", 0.6))
    box = scenes.box_object("Box", (-0.6, -0.2, 0), (-0.2, 0.2, 0.4), 0.1, _grey("box"))
    scenes.lamp("Lamp", "POINT", lamp, P)
    scenes.set_world()
    return room, box, lamp, P


def test_room_with_outward_normals_shows_its_lit_inside_and_the_summary_names_it(addon):
    """The room's front (its outside) sees no other object, its back (the inside) sees the box: the
    walls show their back, lit (the ceiling's corners read at least rho E_direct / pi) and the
    summary names the room, and only the room; the box in it shows its front."""
    room, box, lamp, P = _furnished_room_with_outward_normals()
    summary = _bake(room, box)
    assert "; shown from the back (its normals point away from the scene): 'Room'" in summary, summary
    assert "'Box'" not in summary
    _shows(room, "back")
    _shows(box, "front")
    x = corner_positions(room)
    ceiling = np.flatnonzero((np.abs(x[:, 2] - 2) < 1e-6) & (np.abs(x[:, :2]) < 0.9).all(axis=1))
    direct = 0.6 * point_irradiance(lamp, P, x[ceiling], np.tile((0, 0, -1), (len(ceiling), 1))) / np.pi
    ours = attribute(room)[ceiling, 0]
    assert (ours >= 0.99 * direct).all(), (ours / direct).min()
    assert np.abs(attribute(room, "Radiosity_front")[:, :3]).max() < 1e-6          # the dark outside


def test_radiosity_side_front_and_back_win_over_the_automatic_choice(addon):
    """Object.radiosity_side: FRONT shows the room's dark outside, BACK the box's dark inside; the
    summary names the box as asked for, and no longer the room."""
    room, box, _, _ = _furnished_room_with_outward_normals()
    room.radiosity_side = "FRONT"
    box.radiosity_side = "BACK"
    summary = _bake(room, box)
    _shows(room, "front")
    _shows(box, "back")
    assert "normals point away" not in summary and "'Room'" not in summary, summary
    assert "; shown from the back as Radiosity Side asks: 'Box'" in summary, summary


def test_closed_box_alone_in_the_sun_shows_its_lit_outside(addon):
    """A closed box (normals outward) alone under a sun: neither side sees another object, and the
    old rule showed the side whose light reaches anything, the dark inside. The front is shown: the
    top reads rho S cos / pi exactly (nothing else in the scene)."""
    S, direction = 3.0, np.array((0.3, 0.2, -1.0))
    box = scenes.box_object("Box", (-0.5, -0.5, 0), (0.5, 0.5, 1), 0.25, _grey("box"))
    scenes.sun_lamp("Sun", tuple(direction), S, 0.0)
    scenes.set_world()
    summary = _bake(box)
    assert "shown from the back" not in summary, summary
    _shows(box, "front")
    cos = -direction[2] / np.linalg.norm(direction)
    np.testing.assert_allclose(attribute(box)[_top_corners(box), :3], RHO * S * cos / np.pi, rtol=1e-3)


def test_plane_over_a_ground_shows_its_sunlit_top(addon):
    """An open shape whose front sees no other object but whose back is not enclosed keeps the side
    Blender bakes: a table-top plane (normal up) over a ground in the sun, whose back sees only the
    ground (the old rule showed the underside, about 0.27), reads rho S cos / pi on top (0.63)."""
    S, direction = 3.0, np.array((0.3, 0.2, -1.0))
    top = scenes.mesh_object("Top", [scenes.rect((-1, -0.6, 0.75), (2, 0, 0), (0, 1.2, 0), 0.2)], _grey("top"))
    ground = scenes.mesh_object("Ground", [scenes.rect((-4, -4, 0), (8, 0, 0), (0, 8, 0), 0.5)], _grey("ground", 0.5))
    scenes.sun_lamp("Sun", tuple(direction), S, 0.0)
    scenes.set_world()
    summary = _bake(top, ground)
    assert "shown from the back" not in summary, summary
    _shows(top, "front")
    cos = -direction[2] / np.linalg.norm(direction)
    np.testing.assert_allclose(attribute(top)[:, :3], RHO * S * cos / np.pi, rtol=1e-3)


def test_lamp_shade_alone_shows_its_outside(addon):
    """A lamp shade (an open cylinder, normals outward) alone with the lamp inside: its front sees
    nothing, its back is not enclosed (the light leaves through the openings): it shows its dark
    outside, as Cycles bakes it, not the lit inside (the old rule did)."""
    scenes.set_world()
    shade = scenes.cylinder_object("Shade", 0.25, 0.8, 1.2, (0, 0), 24, 4, _grey("shade"))
    bm = bmesh.new()
    bm.from_mesh(shade.data)
    bmesh.ops.delete(bm, geom=[f for f in bm.faces if abs(f.normal.z) > 0.9], context="FACES_ONLY")
    bm.to_mesh(shade.data)
    bm.free()
    scenes.lamp("Lamp", "POINT", (0, 0, 1.0), 60.0)
    summary = _bake(shade)
    assert "shown from the back" not in summary, summary
    _shows(shade, "front")
    assert np.abs(attribute(shade)[:, :3]).max() < 1e-6 < attribute(shade, "Radiosity_back")[:, 0].min()


def test_a_corner_whose_normal_points_behind_its_face_is_baked_from_behind_as_cycles_does(addon):
    """A closed cube in the sun and sky, two corners of its top face given custom normals that point
    behind the face (normal . face normal < 0, as a smooth normal does on a sharp fold): Cycles
    shades such a point from behind, inside the closed cube, and reads it black; so does the bake,
    while the other corners of the top face read the lit outside as Cycles does."""
    from tests.support.blender import cycles_diffuse_bake, grid, sun_and_sky
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(0, 0, 0.5))
    cube = bpy.context.object
    grid("Ground", 4.0, 3)
    sun_and_sky((0.4, 0.2, 0.0), 3.0, 0.05, (0.3, 0.35, 0.4))
    me = cube.data
    top = next(p for p in me.polygons if p.normal.z > 0.9)
    normals = [tuple(me.corner_normals[i].vector) for i in range(len(me.loops))]
    tilted = list(top.loop_indices)[:2]
    for i in tilted:
        normals[i] = (0.995, 0.0, -0.1)                   # just behind the top face: dot with (0,0,1) < 0
    me.normals_split_custom_set(normals)
    addon.show_in_viewport = False
    select_only(cube)
    assert bpy.ops.radiosity.bake() == {"FINISHED"}
    ours = attribute(cube, "Radiosity_front")[:, :3]
    ref = cycles_diffuse_bake(cube, samples=64)
    lit = [i for i in top.loop_indices if i not in tilted]
    assert (ref[tilted] < 1e-3).all() and (ours[tilted] < 1e-3).all()
    np.testing.assert_allclose(ours[lit], ref[lit], rtol=0.05)
    assert (ours[lit] > 0.3).all()
