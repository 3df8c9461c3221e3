"""Where the light changes: a signature per element side, so that patches do not average across
shadow boundaries, contacts and crevices ("patches that follow the light").

light_signature() probes every element side at its centre, cheaply:
- its direct light (lights and small emitters, a few shadow samples), on a log scale in steps of
  DIRECT_STEP (a factor 2): lit and shadowed parts of a floor fall into different bins;
- how closed its surroundings are: the share of PROBE_RAYS cosine rays that hit something within
  the patch size, in quarters: the floor under a box, or a crevice, differs from the open floor;
- with a sky, the share of those rays that escape, in quarters.
clusters.cluster() then groups only element sides with the same signature, so a patch straddling a
box's footprint splits along it while a plain wall keeps its coarse patches.
"""
import numpy as np

from ..light.estimators import light_irradiance
from ..light.selection import bright_emitters
from ..light.sources import Sky
from ..util import threads
from ..util.colour import LUMINANCE
from ..util.sampling import cosine_world
from .patchset import existing_sides, side_normals, single

PROBE_RAYS = 16
DIRECT_STEP = 1.0        # log2 units: bins of a factor 2
DIRECT_RANGE = 8         # bins below the brightest side; darker sides share the darkest bin
BLOCK = 32768            # element sides per block (blocks run in threads)


def light_signature(scene, elements, rays, size, seed=0):
    """(E,2) int64 signature of every element side (-1 where a side does not exist)."""
    sides = existing_sides(scene, elements)
    e, s = sides[:, 0], sides[:, 1]
    x = elements.centroid[e]
    n = side_normals(elements)[e, s]
    o = x + rays.eps * n
    emitters, _ = bright_emitters(scene, elements, single(scene, elements))
    lights = [light for light in scene.lights if not isinstance(light, Sky)]
    sky = any(isinstance(light, Sky) for light in scene.lights)
    lum = np.zeros(len(e))
    close = np.zeros(len(e))
    escape = np.zeros(len(e))

    def probe(a, b):
        # each block its own stream (keyed by its start): the same signature in any thread order
        sl, rng = slice(a, b), np.random.default_rng([seed, 31, a])
        if lights or emitters:
            D, _, _ = light_irradiance(x[sl], n[sl], o[sl], lights, emitters, rays, rng, 4)
            lum[sl] = D @ LUMINANCE
        d = cosine_world(n[sl], PROBE_RAYS, rng)
        k = d.shape[1]
        he, _, t, _ = rays.first_hit(np.repeat(o[sl], k, axis=0), d.reshape(-1, 3))
        close[sl] = ((he >= 0) & (t < size)).reshape(-1, k).mean(axis=1)
        escape[sl] = (he < 0).reshape(-1, k).mean(axis=1)
    threads.block_map(probe, len(e), BLOCK)
    top = lum.max() if len(lum) else 0.0
    if top > 0:
        level = np.floor(np.log2(np.maximum(lum, 1e-300) / top) / DIRECT_STEP)
        direct_bin = np.clip(level + DIRECT_RANGE, 0, DIRECT_RANGE).astype(np.int64)
    else:
        direct_bin = np.zeros(len(e), dtype=np.int64)
    close_bin = np.minimum((close * 4).astype(np.int64), 3)
    escape_bin = np.minimum((escape * 4).astype(np.int64), 3) if sky else np.zeros(len(e), dtype=np.int64)
    out = np.full((len(elements), 2), -1, dtype=np.int64)
    out[e, s] = (direct_bin * 4 + close_bin) * 4 + escape_bin
    return out


def signature_parts(signature):
    """(direct bin, enclosure bin, sky bin) of signatures made by light_signature."""
    return signature // 16, (signature // 4) % 4, signature % 4
