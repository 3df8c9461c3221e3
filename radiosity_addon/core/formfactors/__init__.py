"""Form-factor methods, by the value of bake(form_factors=...):

- "auto" (= "montecarlo"): cosine-weighted rays from stratified sample points of patches made of
  clustered element sides, each ray crediting the patch it reaches first (clustered.py); also the
  rays the hierarchical transport links from.
- "analytic": exact point-to-polygon contour integral (kernel.py) with adaptive receiver quadrature
  (pairs.py); no occlusion (exact for convex enclosures and unobstructed configurations).
- "raycast": the same kernel times visibility estimated by rays between the patches (analytic.py).
- "hemicube": Cohen & Greenberg's hemicube at the patch centroid, rays through pixel centres
  (hemicube.py).
The three pairwise methods need one convex patch per element of a uniform subdivision; their dense
transport comes from pairwise.compute_transport.
"""
METHODS = ("analytic", "raycast", "hemicube", "montecarlo")
NEEDS_RAYS = {"raycast", "hemicube", "montecarlo"}
