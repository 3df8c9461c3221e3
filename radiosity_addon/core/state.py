"""BakeState: what a bake keeps between its stages and hands on to its Result: the settings of the
solve and the gather, the rays and contacts, and what the clustered form factors measured."""
from dataclasses import dataclass

import numpy as np

from .rays.element_rays import ElementRays
from .scene.contacts import Contacts

#: Contact tolerance in ray epsilons: face sides closer than this touch.
CONTACT_EPS = 4.0


@dataclass
class Hidden:
    """What the clustered form factors found closed off at each patch (P,): the share of its sample
    points open to the scene, the share touching another face, and the pocket's exact irradiance."""
    valid: np.ndarray
    contact: np.ndarray
    pocket: np.ndarray


@dataclass
class BakeState:
    """The bake's settings (see bake()) and its ray-tracing state."""
    eps: float                      # the scene's ray-origin offset, metres
    seed: int
    solver: str
    tolerance: float
    light_samples: int              # per patch, in the solve
    sky_rays: int
    clustered: bool                 # patches are clusters of element sides (form_factors "auto"/"montecarlo")
    max_iterations: int
    ray_backend: str
    preview: object                 # callable(B, patches) after every solver iteration, or None
    gather_rays: int                # final-gather rays per point at the first pass
    gather_light_samples: int       # samples per soft light per gathered point at the first pass
    gather_error: float
    rays: ElementRays = None
    contacts: Contacts = None
    samples: dict = None            # the clustered form factors' sample points: points, normals, valid
    escaped: np.ndarray = None      # (P,) share of each patch's hemisphere rays that reach the sky
    hidden: Hidden = None

    def ensure_rays(self, scene, elements):
        """Build the rays over `elements` and the scene's contacts."""
        self.rays = ElementRays(scene, elements, self.ray_backend)
        self.contacts = Contacts(scene, CONTACT_EPS * self.eps)
