"""Connected regions of a scene: faces joined through shared vertices (one mesh piece each)."""
import numpy as np


def regions(scene):
    """(F,) label of each face's connected region (faces sharing a vertex); computed once per
    scene (its faces do not change)."""
    cached = getattr(scene, "_regions", None)
    if cached is None or len(cached) != scene.n_faces:
        cached = scene._regions = _regions(scene)
    return cached


def _regions(scene):
    sizes = np.array([len(f) for f in scene.faces])
    face_of = np.repeat(np.arange(scene.n_faces), sizes)
    verts = np.concatenate(scene.faces)
    label = np.arange(scene.n_faces)
    while True:                    # min-label propagation through the vertices, with pointer jumping
        vmin = np.full(len(scene.vertices), scene.n_faces)
        np.minimum.at(vmin, verts, label[face_of])
        new = label.copy()
        np.minimum.at(new, face_of, vmin[verts])
        new = new[new]
        if np.array_equal(new, label):
            break
        label = new
    return label
