"""Light sources whose direct light is computed at the receiving patches (not through form factors).

Units (all colours are linear RGB triples):
- PointLight.power: radiant power in W, emitted uniformly over the sphere (intensity P/(4 pi) W/sr).
  Irradiance on a facing surface at distance d: P / (4 pi d^2). A spot cone only masks that
  intensity (as in Blender/Cycles): it does not concentrate it. With a radius r > 0 the light is a
  uniformly bright sphere of radiance P / (4 pi^2 r^2) (Cycles' sphere lamp): the same irradiance
  where the whole sphere is above the horizon, soft shadows, and the spot mask applied per direction.
  sphere=False makes it a disc of that radius and radiance turned towards each receiving point
  (Cycles' "soft falloff", Blender's default): the same far away, softer where surfaces pass
  close to the lamp.
- SunLight.irradiance: W/m^2 on a surface facing the sun; direction is the way the light travels.
  With an angle a > 0 (full angular diameter, radians) the sun is a disc of uniform radiance
  S / (pi sin^2(a/2)) (Cycles' sun), which gives S on a facing surface and soft shadows.
- AreaLight.exitance: W/m^2 leaving the light's front side (the CCW side of its corners); a
  Lambertian emitter, so irradiance = exitance * F(dA -> light). It neither blocks nor reflects.
- Sky.radiance: uniform W/(m^2 sr) from every direction that escapes the scene; an unoccluded
  surface receives pi * radiance.
Every light casts shadows: rays from the receiving point to the light test occlusion.
"""
from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidScene


def _rgb(value, name, light):
    a = np.asarray(value, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(3, float(a))
    if a.shape != (3,) or not np.isfinite(a).all() or (a < 0).any():
        raise InvalidScene(f"{light}: {name} must be a finite RGB triple >= 0, got {value!r}")
    return a


def _vec(value, name, light, unit=False):
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (3,) or not np.isfinite(a).all():
        raise InvalidScene(f"{light}: {name} must be a finite 3-vector, got {value!r}")
    if unit:
        n = np.linalg.norm(a)
        if n == 0:
            raise InvalidScene(f"{light}: {name} must not be the zero vector")
        a = a / n
    return a


def _length(value, name, light):
    try:
        a = float(value)
    except (TypeError, ValueError):
        raise InvalidScene(f"{light}: {name} must be a number >= 0, got {value!r}") from None
    if not (np.isfinite(a) and a >= 0):
        raise InvalidScene(f"{light}: {name} must be a finite number >= 0, got {value!r}")
    return a


@dataclass
class PointLight:
    """Point or spot light. spot_angle: full cone angle in radians (None = omnidirectional);
    spot_blend in [0,1] softens the cone edge as Blender's Spot Blend does; radius in metres;
    sphere: a sphere (True) or a disc facing each receiver (False) when radius > 0."""
    position: np.ndarray
    power: np.ndarray
    spot_direction: np.ndarray = None
    spot_angle: float = None
    spot_blend: float = 0.0
    radius: float = 0.0
    sphere: bool = True

    def __post_init__(self):
        self.position = _vec(self.position, "position", "PointLight")
        self.power = _rgb(self.power, "power", "PointLight")
        self.radius = _length(self.radius, "radius", "PointLight")
        if self.spot_angle is not None:
            if self.spot_direction is None:
                raise InvalidScene("PointLight: a spot_angle needs a spot_direction")
            self.spot_direction = _vec(self.spot_direction, "spot_direction", "PointLight", unit=True)
            if not 0 < float(self.spot_angle) <= np.pi:
                raise InvalidScene(f"PointLight: spot_angle must be in (0, pi], got {self.spot_angle}")
            if not 0 <= float(self.spot_blend) <= 1:
                raise InvalidScene(f"PointLight: spot_blend must be in [0, 1], got {self.spot_blend}")

    def is_nonzero(self):
        return bool(self.power.any())

    def spot_factor(self, to_point):
        """Cycles' spot mask for unit directions (N,3) from the light to the receiving points."""
        if self.spot_angle is None:
            return np.ones(len(to_point))
        cos_half = np.cos(0.5 * float(self.spot_angle))
        t = to_point @ self.spot_direction
        if self.spot_blend <= 0:
            return (t > cos_half).astype(np.float64)
        x = np.clip((t - cos_half) / ((1.0 - cos_half) * float(self.spot_blend)), 0.0, 1.0)
        return x * x * (3.0 - 2.0 * x)


@dataclass
class SunLight:
    """Distant light: parallel rays travelling along `direction`, irradiance in W/m^2."""
    direction: np.ndarray
    irradiance: np.ndarray
    angle: float = 0.0

    def __post_init__(self):
        self.direction = _vec(self.direction, "direction", "SunLight", unit=True)
        self.irradiance = _rgb(self.irradiance, "irradiance", "SunLight")
        self.angle = _length(self.angle, "angle", "SunLight")
        if self.angle >= np.pi:
            raise InvalidScene(f"SunLight: angle must be below pi radians, got {self.angle}")

    def is_nonzero(self):
        return bool(self.irradiance.any())


@dataclass
class AreaLight:
    """Planar convex polygon light (k,3) emitting `exitance` W/m^2 from its CCW (front) side."""
    corners: np.ndarray
    exitance: np.ndarray
    normal: np.ndarray = field(init=False)
    area: float = field(init=False)

    def __post_init__(self):
        c = np.asarray(self.corners, dtype=np.float64)
        if c.ndim != 2 or c.shape[1] != 3 or len(c) < 3 or not np.isfinite(c).all():
            raise InvalidScene(f"AreaLight: corners must be a finite (k,3) array with k >= 3, got {c.shape}")
        self.corners = c
        self.exitance = _rgb(self.exitance, "exitance", "AreaLight")
        nvec = np.cross(c, np.roll(c, -1, axis=0)).sum(axis=0)
        self.area = 0.5 * float(np.linalg.norm(nvec))
        if self.area <= 0:
            raise InvalidScene("AreaLight: corners span no area")
        self.normal = nvec / (2 * self.area)

    def is_nonzero(self):
        return bool(self.exitance.any())


@dataclass
class Sky:
    """Uniform sky of `radiance` W/(m^2 sr) seen through every unoccluded direction."""
    radiance: np.ndarray

    def __post_init__(self):
        self.radiance = _rgb(self.radiance, "radiance", "Sky")

    def is_nonzero(self):
        return bool(self.radiance.any())


LIGHT_TYPES = (PointLight, SunLight, AreaLight, Sky)


def validate_lights(lights):
    lights = list(lights or ())
    for k, light in enumerate(lights):
        if not isinstance(light, LIGHT_TYPES):
            raise InvalidScene(f"light {k} is a {type(light).__name__}; expected one of "
                               + ", ".join(t.__name__ for t in LIGHT_TYPES))
    if sum(isinstance(light, Sky) for light in lights) > 1:
        raise InvalidScene("at most one Sky per scene")
    return lights
