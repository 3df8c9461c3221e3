"""Colour attributes: core corner values -> the baked meshes' FLOAT_COLOR attributes, and the render
colour attribute kept as it was.

Every attribute is FLOAT_COLOR in the CORNER domain and holds exitant radiance B/pi in
W/(m^2 sr) (linear RGB, alpha 1), i.e. what Cycles shows for that surface. Which values and which
side (`name`, `name_front`, `name_back`): core.outputs.sides.
"""
import numpy as np

from ...core.outputs.sides import chosen_sides, corner_values


def _set_attribute(mesh, name, rgb):
    attr = mesh.color_attributes.get(name)
    if attr is not None and (attr.data_type != "FLOAT_COLOR" or attr.domain != "CORNER"):
        mesh.color_attributes.remove(attr)
        attr = None
    if attr is None:
        mesh.color_attributes.new(name, "FLOAT_COLOR", "CORNER")
        attr = mesh.color_attributes[name]
    rgba = np.ones((len(rgb), 4), dtype=np.float32)
    rgba[:, :3] = rgb
    attr.data.foreach_set("color", rgba.ravel())
    return attr


def write_values(extracted, part, values, sides, name="Radiosity", both_sides=True):
    """Write `name` (the chosen side per polygon) and, two-sided, `name_front` / `name_back` on the
    part's mesh (original object's data). values: corner_values(); sides: chosen_sides()."""
    mesh = part.obj.data
    if part.matches_original:
        chosen = np.repeat(sides, part.loop_total)
    else:       # modifiers changed the topology: a corner baked on an evaluated polygon shows that
        # polygon's side; one left at its original vertex the side of the whole object, by area
        back = (part.poly_area * sides).sum() > 0.5 * part.poly_area.sum()
        chosen = np.full(len(mesh.loops), int(back))
        on = part.original_poly if part.original_poly is not None else np.full(len(mesh.loops), -1)
        chosen[on >= 0] = np.asarray(sides)[on[on >= 0]]
    main = values[0] if 1 not in values else np.where(chosen[:, None] == 1, values[1], values[0])
    _set_attribute(mesh, name, main)
    if extracted.two_sided and both_sides:
        _set_attribute(mesh, name + "_front", values[0])
        _set_attribute(mesh, name + "_back", values[1])
    mesh.color_attributes.active_color_name = name
    mesh.update()


def write_result(result, extracted, name="Radiosity", smooth_angle=0.5236, both_sides=True, mode="PATCH",
                 overrides=None):
    """Compute and write the attributes on every target mesh (main thread); returns the written
    object names. The bake itself computes the values in its worker (corner_values) and calls
    write_values; this one-call form serves the progressive preview (patch values)."""
    written, meshes = [], set()
    for part in extracted.targets:
        mesh = part.obj.data
        if mesh.name_full in meshes:      # linked duplicates: one attribute per mesh, the first wins
            continue
        meshes.add(mesh.name_full)
        values = corner_values(result, extracted, part, mode, smooth_angle)
        sides = chosen_sides(result, extracted, part, (overrides or {}).get(part.obj.name, "AUTO")) \
            if hasattr(result, "transport") else np.zeros(part.n_polys, dtype=np.int64)
        write_values(extracted, part, values, sides, name, both_sides)
        written.append(part.obj.name)
    return written


def render_colour_name(mesh):
    """Name of the mesh's render colour attribute (what Color Attribute nodes without a name read), or None."""
    attrs = mesh.color_attributes
    i = attrs.render_color_index
    return attrs[i].name if 0 <= i < len(attrs) else None


def set_render_colour(mesh, name):
    """Make `name` the render colour attribute again (a bake must not change what renders)."""
    attrs = mesh.color_attributes
    if name and name in attrs:
        attrs.render_color_index = attrs.find(name)

