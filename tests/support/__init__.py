"""What the tests, the benches and the demos share (not shipped in the add-on): closed_forms (the truth:
closed-form form factors, solid angles, exact occlusion), scenes (the Cornell box and closed enclosures),
builders (small core scenes: polygons, boxes, grids, the furnace room, corner and UV meshes) and
blender (scene builders and readers in real bpy, for tests/blender). test_closed_forms checks the
truth itself, without the engine."""
