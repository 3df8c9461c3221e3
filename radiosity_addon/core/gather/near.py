"""NearRadiosity: the radiosity across an element side where the final gather reads it up close."""
import numpy as np

from ..discretize.patchset import side_normals
from ..light.estimators import light_irradiance
from ..util.sampling import cosine_world


class NearRadiosity:
    """The radiosity across an element side, for the near field. Next to a crease or a contact the
    light changes within a patch (a floor beside a box is lit up to the box, part of its patch lies
    under it, and the box hides part of the sky from the floor at its foot); a corner there sees that
    floor at zero distance and must read it where it is (Gather._near_radiosity: at the points its
    rays hit). At such a point y of a side with reflectance rho:

        B(y) = B_patch + rho (D(y) - D_patch) + rho pi L_sky (V(y) - V_patch) + rho (I(y) - I_patch)

    D: the irradiance from lights and small emitters, computed at y (light_irradiance) and averaged
    over the patch in the solve (direct_patch (P,3)); V: the share of the sky seen, from `sky_rays`
    cosine rays at y and, for the patch, from its form-factor rays (patch_sky (P,), the escaped
    share); I: the light of the other surfaces, the mean of what the same rays bring (hit_value
    (E,2,3): a side's radiosity less the emission that D holds; escaped rays bring nothing) and, for
    the patch, the solve's (patch_indirect (P,3)). Under a ball resting on a table the table's
    patch is lit by the room above; at the ball's foot the ball hides that room, and the table
    there reflects only the light from under the ball. Without patch_indirect the other surfaces'
    light stays the patch's. The rays at y are few, so each read is noisy; the gather reads a side
    at up to MAX_READS points a pass and counts their spread in its error estimate, so a point
    whose near reads disagree gets more of them."""

    def __init__(self, scene, elements, layout, side_radiosity, lights, emitters, direct_patch, rays, samples=4,
                 sky=None, patch_sky=None, sky_rays=0, patch_indirect=None, hit_value=None):
        self.scene, self.elements, self.layout = scene, elements, layout
        self.side_radiosity = side_radiosity
        self.lights, self.rays, self.samples = lights, rays, samples
        self.emitters = [em.merged()[0] for em in emitters]
        self.direct_patch = direct_patch
        self.sky, self.patch_sky = sky, patch_sky
        self.use_sky = sky is not None and patch_sky is not None
        self.patch_indirect, self.hit_value = patch_indirect, hit_value
        self.use_indirect = patch_indirect is not None and hit_value is not None
        self.sky_rays = int(sky_rays) if self.use_sky or self.use_indirect else 0
        self.normal = side_normals(elements)

    def at(self, e, s, y, rng, hemisphere=None):
        """(radiosity (m,3) at the points y (m,3) of element sides (e, s) (m,), rays cast).
        hemisphere: (m,) bool, the points where the sky share and the other surfaces' light are read
        (None: all); elsewhere they are the patch's."""
        if not (self.lights or self.emitters or self.sky_rays):
            return self.side_radiosity[e, s].copy(), 0
        n = self.normal[e, s]
        D, _, cast = light_irradiance(y, n, y + self.rays.eps * n, self.lights, self.emitters, self.rays,
                                      rng, self.samples)
        p = self.layout.side_patch[e, s]
        rho = self.scene.side_reflectance(self.elements.face[e], s)
        ok = p >= 0
        pp = np.maximum(p, 0)
        change = D - np.where(ok[:, None], self.direct_patch[pp], 0.0)
        h = np.arange(len(e)) if hemisphere is None else np.flatnonzero(hemisphere)
        if self.sky_rays and h.size:
            V, ind, c = self._hemisphere(y[h], n[h], rng)
            cast += c
            okh, ph = ok[h], pp[h]
            if self.use_sky:
                change[h] += (np.pi * (V - np.where(okh, self.patch_sky[ph], 0.0)))[:, None] * self.sky[None]
            if self.use_indirect:
                change[h] += np.where(okh[:, None], ind - self.patch_indirect[ph], 0.0)
        return np.maximum(self.side_radiosity[e, s] + rho * change, 0.0), cast

    def _hemisphere(self, y, n, rng):
        """((m,) share of `sky_rays` cosine rays at surface points y (normals n) that escape, (m,3)
        W/m^2 the mean hit_value they bring (zeros without hit_value), rays cast). Origins as the
        gather's (ElementRays.lift: wedges lift less; settle_crossed: rays from a floor point at a
        wall's foot may start behind the wall). Rays reaching the back of one-sided faces are left
        out."""
        m = len(y)
        o, off = self.rays.lift(y, n)
        d = cosine_world(n, self.sky_rays, rng)
        q = np.repeat(np.arange(m), d.shape[1])
        d = d.reshape(-1, 3)
        oq, offq = np.take(o, q, axis=0), np.take(off, q)
        he, hs, _, hl = self.rays.first_hit(oq, d, offq)
        cast = len(q) + self.rays.settle_crossed(y, n, q, oq, d, offq, he, hs, hl)
        counted = np.maximum(np.bincount(q[~hl], minlength=m), 1)
        out = np.bincount(q[(he < 0) & ~hl], minlength=m)
        brought = np.zeros((m, 3))
        if self.use_indirect:
            hit = (he >= 0) & ~hl
            v = self.hit_value[he[hit], hs[hit]]
            brought = np.stack([np.bincount(q[hit], weights=v[:, c], minlength=m) for c in range(3)], axis=1)
        return out / counted, brought / counted[:, None], cast
