"""Lamps and the world -> core lights: convert_light (point, spot, sun, area lamps), world_sky (the
world's Background), an area light's polygon.

- point/spot power P W -> PointLight(P*colour, radius) (intensity P/(4 pi); "Normalize"
  off: P r^2 for radius r, P/pi for radius 0, as Cycles does; a sphere, or with "Soft Falloff" a
  disc facing each point, as Cycles); sun strength S W/m^2 -> SunLight(S*colour, angle)
  travelling along the lamp's -Z; area light of power P and area A -> AreaLight(exitance P/A*colour)
  ("Normalize" on; off: P*colour); world Background colour*strength -> Sky(radiance).
  Every light power is multiplied by 2^exposure and by the blackbody colour when "Temperature" is on.
"""
import math

import numpy as np
from mathutils import Vector

from ...core import AreaLight, PointLight, Sky, SunLight
from ..compat import node_tree
from .materials import _socket_color, _socket_value


def _light_colour(light):
    # exposure, temperature and normalize appeared after Blender 4.2: absent means 0 / off / on
    c = np.array(light.color[:3], dtype=np.float64) * 2.0 ** getattr(light, "exposure", 0.0)
    if getattr(light, "use_temperature", False):
        c = c * np.array(light.temperature_color[:3])
    return c


def _area_polygon(light, matrix):
    """World corners of an area light, counter-clockwise seen from its emitting side (local -Z)."""
    sx = light.size
    sy = light.size if light.shape in ("SQUARE", "DISK") else light.size_y
    if light.shape in ("DISK", "ELLIPSE"):
        n = 32   # a 32-gon of the ellipse's area (radii scaled by sqrt(pi/(n/2 sin(2pi/n))))
        k = math.sqrt(math.pi / (0.5 * n * math.sin(2 * math.pi / n)))
        t = -2 * math.pi * np.arange(n) / n            # clockwise seen from +Z = CCW seen from -Z
        local = [(0.5 * sx * k * math.cos(a), 0.5 * sy * k * math.sin(a)) for a in t]
    else:
        local = [(-sx / 2, -sy / 2), (-sx / 2, sy / 2), (sx / 2, sy / 2), (sx / 2, -sy / 2)]
    corners = np.array([tuple(matrix @ Vector((x, y, 0.0))) for x, y in local])
    return corners[::-1] if matrix.to_3x3().determinant() < 0 else corners   # mirrored: keep emitting to -Z


def convert_light(obj, notes):
    """A core light for a Blender lamp object (None for a lamp that gives no light)."""
    light = obj.data
    m = obj.matrix_world
    power = light.energy * _light_colour(light)
    if light.type in ("POINT", "SPOT"):
        radius = float(light.shadow_soft_size)
        # Blender 4.0+: "Soft Falloff" (the default) makes Cycles use a disc facing each point
        sphere = not getattr(light, "use_soft_falloff", False)
        if not getattr(light, "normalize", True):
            # measured against Cycles 5.0: without Normalize a sphere lamp of radius r has intensity
            # P r^2 per steradian (its radiance is P/pi), a radius-0 lamp P/pi; normalized: P/(4 pi)
            r = light.shadow_soft_size
            power = power * (4 * math.pi * r * r if r > 0 else 4.0)
        pos = np.array(m.translation)
        if light.type == "SPOT":
            if light.use_square:
                notes.add(f"spot light '{obj.name}': the square cone is treated as round")
            direction = np.array((m.to_3x3() @ Vector((0, 0, -1))).normalized())
            return PointLight(pos, power, spot_direction=direction, spot_angle=light.spot_size,
                              spot_blend=light.spot_blend, radius=radius, sphere=sphere)
        return PointLight(pos, power, radius=radius, sphere=sphere)
    if light.type == "SUN":
        direction = np.array((m.to_3x3() @ Vector((0, 0, -1))).normalized())
        return SunLight(direction, power, angle=float(light.angle))
    if light.type == "AREA":
        corners = _area_polygon(light, m)
        area = 0.5 * np.linalg.norm(np.cross(corners, np.roll(corners, -1, axis=0)).sum(axis=0))
        if area <= 0:
            notes.add(f"area light '{obj.name}' has no area: skipped")
            return None
        if light.spread < math.pi - 1e-3:
            notes.add(f"area light '{obj.name}': spread is ignored (full 180 degrees)")
        exitance = power / area if getattr(light, "normalize", True) else power
        return AreaLight(corners, exitance)
    return None


def world_sky(world, notes):
    """Sky radiance W/(m^2 sr) from the world's Background node (None when black or absent)."""
    if world is None:
        return None
    tree = node_tree(world)
    if tree is None:                     # Blender 4.2 with nodes off renders the world colour
        return Sky(np.array(world.color[:3]))
    outs = [n for n in tree.nodes if n.type == "OUTPUT_WORLD" and n.target in ("ALL", "CYCLES")]
    out = next((n for n in outs if n.is_active_output), outs[0] if outs else None)
    if out is None or not out.inputs["Surface"].is_linked:
        return None
    node = out.inputs["Surface"].links[0].from_node
    if node.type != "BACKGROUND":
        notes.add(f"world shader '{node.name}' is not a Background: the world gives no light")
        return None
    radiance = _socket_color(node.inputs["Color"], notes) * _socket_value(node.inputs["Strength"], notes)
    return Sky(radiance) if radiance.any() else None
