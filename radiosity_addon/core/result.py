"""Result: what bake() returns. Per-patch quantities (linear RGB):
- radiosity B, W/m^2: light leaving a patch's side (exitance). Blender/Cycles radiance is B / pi.
- irradiance H, W/m^2: light arriving at that side; B = emission + reflectance * H.
- direct_irradiance: the part of H that comes straight from lights and the sky (emitting surfaces
  reach it through the form factors, exact ones for small emitters).
At any surface point: irradiance_at / radiosity_at, the final gather (core.gather); relight() solves
again for new light with the same form factors.
"""
import time
from dataclasses import replace

import numpy as np

from .discretize.patchset import PatchSet, face_side_means
from .errors import InvalidScene
from .gather.final import Gather
from .gather.near import NearRadiosity
from .light.selection import BRIGHT, bright_emitters, bright_for_gather
from .light.sources import Sky
from .progress import Progress
from .scene.scene import Scene
from .solution import light_and_solve
from .util.colour import LUMINANCE

#: Rays (a 4 x 4 stratified grid) at each point where a gather ray reads a near side
#: (gather.near.NearRadiosity): the share of the sky it sees and the light of the other surfaces are
#: read there, not averaged over the side's patch (0: only the direct light is read there). 9 rays
#: read the foot of a glowing wall (tests/core/gather/test_near.py) at 3-4% rms, 16 at 1.4%
NEAR_RAYS = 16
#: the other surfaces' light counts as the same everywhere (no correction at near points) when the
#: radiosities that rays can meet differ by at most this share of the largest
UNIFORM = 1e-3


class Result:
    """Output of bake(); see the module docstring for units. Re-solve with relight(); gather at any
    point with irradiance_at() / radiosity_at()."""

    def __init__(self, scene, elements, layout, patches, transport, state, solution):
        self.scene = scene
        self.elements = elements                  # convex pieces (discretize.elements.Elements)
        self.layout = layout                      # discretize.patchset.PatchSet: element sides -> patches
        self.patches = patches                    # the solve's patches (PatchSet; Elements for pairwise methods)
        self.transport = transport
        self._state = state                       # state.BakeState: settings, rays, contacts
        self.emission = solution.emission         # (P,3) W/m^2
        self.reflectance = solution.reflectance   # (P,3)
        self.direct_irradiance = solution.direct  # (P,3) W/m^2
        self.radiosity = solution.radiosity       # (P,3) W/m^2
        self.irradiance = solution.direct + transport.matvec(solution.radiosity)
        self.stats = solution.stats
        self.solve_info = solution.info
        self._gather = None

    @property
    def patch_face(self):
        return self.patches.face

    @property
    def patch_area(self):
        return self.patches.area

    @property
    def patch_visible_area(self):
        """(P,) m^2 of each patch that is open to the scene: its area less the parts buried inside
        objects or touching another face (clustered patches; the full area for pairwise ones)."""
        return self.transport.area

    def _face_mean(self, values, side=0):
        """Area-weighted mean of per-patch values over each face's elements on `side`."""
        return face_side_means(values, self.layout, self.scene.n_faces)[:, side]

    @property
    def face_radiosity(self):
        """(F,3) area-weighted mean of B over each face's front side."""
        return self._face_mean(self.radiosity)

    @property
    def face_irradiance(self):
        return self._face_mean(self.irradiance)

    @property
    def face_radiosity_back(self):
        """(F,3) the same for the back side of two-sided faces (0 for one-sided faces)."""
        return self._face_mean(self.radiosity, side=1)

    # ------------------------------------------------------------------ final gather
    def gatherer(self):
        """The Gather that irradiance_at uses (built once, on first use)."""
        if self._gather is None:
            state = self._state
            if state.rays is None:
                state.ensure_rays(self.scene, self.elements)
            lay = self.layout
            side_b = np.where((lay.side_patch >= 0)[..., None], self.radiosity[np.maximum(lay.side_patch, 0)], 0.0)
            emitters, is_light = bright_emitters(self.scene, self.elements, lay, state.contacts)
            # a lamp's side left out of its emitters lies in a contact (bright_emitters): dark to the
            # rays too, since one that reports it has met the other surface at the same distance
            member = is_light[lay.member_patch]
            e, s = lay.members[member, 0], lay.members[member, 1]
            lamp = np.zeros((len(self.elements.face), 2), dtype=bool)
            for em in emitters:
                lamp[em.sides[:, 0], em.sides[:, 1]] = True
            cover = ~lamp[e, s]
            side_b[e[cover], s[cover]] = 0.0
            emitters = bright_for_gather(emitters, lay, self.radiosity)
            sky = [l.radiance for l in self.scene.lights if isinstance(l, Sky)]
            patch_indirect, hit_value = self._indirect(emitters, side_b)
            near = NearRadiosity(self.scene, self.elements, lay, side_b,
                                 [l for l in self.scene.lights if not isinstance(l, Sky)], emitters,
                                 self._direct_without_sky(emitters), state.rays, sky=sky[0] if sky else None,
                                 patch_sky=state.escaped, sky_rays=NEAR_RAYS, patch_indirect=patch_indirect,
                                 hit_value=hit_value)
            has = (lay.side_patch >= 0)[..., None]
            reflected = np.maximum(side_b - np.where(has, self.emission[np.maximum(lay.side_patch, 0)], 0.0), 0.0)
            self._gather = Gather(self.scene, self.elements, state.rays, state.contacts, side_b,
                                  self.scene.lights, emitters, state.gather_rays, state.gather_light_samples,
                                  state.gather_error, near=near, ray_variance=self._ray_variance(emitters),
                                  reflected=reflected)
        return self._gather

    def _ray_variance(self, emitters):
        """(F,2) the variance of the luminance one gather ray brings on each face side from the
        surfaces far brighter than the scene's mean (_brighter), as the solve predicts it:
        sum_j F_j B_j^2 over those the side's patches see (the transport applied to B^2; lamps,
        which the gather computes apart, left out), averaged over the side; None where there are
        none. The adaptive gather takes the larger of this and its rays' own variance: where a small
        bright surface that is no lamp (a glowing bulb of many pieces) fills a tiny share of the
        hemisphere, most points' rays miss it, their own variance says nothing is wrong, and only
        the points whose rays hit it would be gathered again (the picture dark on average). Bright
        surfaces in view fill a fair share of it, and the rays see them anyway."""
        lum = self.radiosity @ LUMINANCE
        lum[_lamp_patches(emitters)] = 0.0
        bright = np.where(self._brighter(lum), lum, 0.0)
        if not bright.any():
            return None
        m = self.transport.matvec(np.stack([bright * bright, np.zeros_like(lum), np.zeros_like(lum)], axis=1))
        return face_side_means(m, self.layout, self.scene.n_faces)[..., 0]

    def _indirect(self, emitters, side_b):
        """(patch_indirect (P,3), hit_value (E,2,3)) for NearRadiosity: what a ray reaching an element
        side brings besides the lights and small emitters (side_b, the side's radiosity, less the
        lamps' emission, which the direct light holds, and less the emission of emitters too
        bright for a few rays to read, _brighter), and each patch's irradiance from it in the solve.
        (None, None) where every side brings the same (a furnace): the light of the other surfaces
        is then the same at every point."""
        lay = self.layout
        held = np.zeros_like(self.emission)
        cols = np.union1d(_lamp_patches(emitters), np.flatnonzero(self._brighter(self.emission @ LUMINANCE)))
        held[cols] = self.emission[cols]
        has = lay.side_patch >= 0
        hit_value = np.maximum(side_b - np.where(has[..., None], held[np.maximum(lay.side_patch, 0)], 0.0), 0.0)
        seen = hit_value[has]
        if not seen.size or np.ptp(seen, axis=0).max() <= UNIFORM * max(seen.max(), 1e-300):
            return None, None
        return self.transport.matvec(np.maximum(self.radiosity - held, 0.0)), hit_value

    def _brighter(self, lum):
        """(P,) bool: patches whose value lum (P,) exceeds BRIGHT times its area-weighted mean."""
        A = self.layout.area
        return lum > BRIGHT * float((A * lum).sum() / max(A.sum(), 1e-300))

    def _direct_without_sky(self, emitters):
        """(P,3) W/m^2 each patch received from lights and small emitters in the solve (no sky)."""
        D = self.direct_irradiance.copy()
        escaped = self._state.escaped
        for light in self.scene.lights:
            if isinstance(light, Sky) and escaped is not None:
                D -= (np.pi * escaped)[:, None] * light.radiance[None]
        cols = _lamp_patches(emitters)
        if cols.size:
            D += self.transport.columns(cols) @ self.emission[cols]
        return np.maximum(D, 0.0)

    def irradiance_at(self, points, normals, faces=None, return_valid=False, progress=None, target_error=None,
                      rays=None, return_details=False):
        """(N,3) W/m^2 arriving at the front (the side `normals` points to) of surface points (N,3),
        computed at each point: direct light with exact visibility, the final gather from the
        solution (core.gather). faces: (N,) face index of each point, or -1 / None for points on no
        face; with it, points touching another face face to face read that face's radiosity and the
        ray origin is lifted along the face's own normal. return_valid: also return (N,) bool, False
        for points that lie inside an object (most of their rays reach one-sided backs).
        target_error: the adaptive gather's target for this call (default: the bake's gather_error;
        inf: one pass of gather_rays rays). rays: this call's first-pass rays per point (default the
        bake's gather_rays). return_details: return (H, valid, scale, error): scale (N,) m, the
        harmonic mean distance to the surfaces each point's gather rays hit, error (N,) the estimated
        relative standard error of H (Gather.irradiance)."""
        x, n, f = _points(points, normals, faces, self.scene.n_faces)
        out = self.gatherer().irradiance(x, n, f, seed=self._state.seed, progress=progress,
                                         target_error=target_error, rays=rays, return_details=return_details)
        if return_details:
            return out
        return out if return_valid else out[0]

    def light_behind(self, points, normals, planes, faces=None):
        """(N,3) W/m^2 of irradiance_at's value at points (N,3) with unit normals (N,3) that arrives
        from behind unit planes (N,3) (planes . normals >= 0; the triangles the points lie on), which
        Cycles' diffuse surface leaves out where a smooth normal is tilted from its triangle's
        (Gather.light_behind): irradiance_at(...) - light_behind(...) is what Cycles bakes there."""
        x, n, f = _points(points, normals, faces, self.scene.n_faces)
        g = np.asarray(planes, dtype=np.float64)
        if g.shape != x.shape or not np.isfinite(g).all():
            raise InvalidScene(f"planes must be a finite ({len(x)},3) array like the points")
        return self.gatherer().light_behind(x, n, g, f, seed=self._state.seed)

    def radiosity_at(self, points, normals, faces, return_valid=False, progress=None, target_error=None,
                     rays=None):
        """(N,3) W/m^2 leaving surface points on faces (N,): the face's emission on that side plus its
        reflectance times irradiance_at (Blender radiance: divide by pi). target_error, rays: as for
        irradiance_at."""
        x, n, f = _points(points, normals, faces, self.scene.n_faces)
        if (f < 0).any():
            raise InvalidScene("radiosity_at needs the face of every point (a face index >= 0)")
        H, valid = self.irradiance_at(x, n, f, return_valid=True, progress=progress, target_error=target_error,
                                      rays=rays)
        side = (np.einsum("ij,ij->i", n, self.scene.face_normal[f]) < 0)
        side = side.astype(np.int64)
        B = self.scene.side_emission(f, side) + self.scene.side_reflectance(f, side) * H
        return (B, valid) if return_valid else B

    def relight(self, emission=None, lights=None, reflectance=None, solver=None, tolerance=None,
                progress=None, preview=None):
        """A new Result for new per-face emission, lights or reflectance, re-using the form factors.

        Arguments left as None keep this result's values."""
        scene = self.scene
        keep_back = reflectance is None and emission is None
        new_scene = Scene(scene.vertices, scene.faces,
                          scene.reflectance if reflectance is None else reflectance,
                          scene.emission if emission is None else emission,
                          scene.lights if lights is None else lights, two_sided=scene.two_sided,
                          back_reflectance=scene.back_reflectance if keep_back else None,
                          back_emission=scene.back_emission if keep_back else None)
        state = replace(self._state, preview=preview)
        if solver is not None:
            state.solver = solver
        if tolerance is not None:
            state.tolerance = tolerance
        layout = _relayout(new_scene, self.elements, self.layout)
        patches = layout if isinstance(self.patches, PatchSet) else self.patches
        solution = light_and_solve(new_scene, self.elements, layout, patches, self.transport, state,
                                   Progress(progress), dict(self.stats), time.perf_counter())
        return Result(new_scene, self.elements, layout, patches, self.transport, state, solution)


def _lamp_patches(emitters):
    """The patches (sorted, unique) of light.emitters.Emitter groups."""
    return np.unique(np.concatenate([em.patch for em in emitters])) if emitters else np.zeros(0, dtype=np.int64)


def _points(points, normals, faces, n_faces):
    x = np.asarray(points, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3 or n.shape != x.shape:
        raise InvalidScene(f"points and normals must both have shape (N,3), got {x.shape} and {n.shape}")
    if not (np.isfinite(x).all() and np.isfinite(n).all()):
        raise InvalidScene("points and normals must be finite")
    length = np.linalg.norm(n, axis=1)
    if (length == 0).any():
        raise InvalidScene(f"normal {int(np.flatnonzero(length == 0)[0])} is the zero vector")
    if faces is None:
        f = np.full(len(x), -1, dtype=np.int64)
    else:
        f = np.asarray(faces, dtype=np.int64).reshape(-1)
        if f.shape != (len(x),) or (f >= n_faces).any() or (f < -1).any():
            raise InvalidScene(f"faces must hold one face index (or -1) per point, in -1..{n_faces - 1}")
    return x, n / length[:, None], f


def _relayout(scene, elements, layout):
    """The same grouping with the patch reflectance and emission of a new scene."""
    lay = PatchSet(**{k: getattr(layout, k) for k in layout.__dataclass_fields__})
    e, s = lay.members[:, 0], lay.members[:, 1]
    a = elements.area[e]
    mp = lay.member_patch
    f = elements.face[e]
    P = len(lay)
    for name, per_side in (("reflectance", scene.side_reflectance(f, s)), ("emission", scene.side_emission(f, s))):
        v = np.stack([np.bincount(mp, weights=a * per_side[:, c], minlength=P) for c in range(3)], axis=1)
        setattr(lay, name, v / lay.area[:, None])
    return lay


