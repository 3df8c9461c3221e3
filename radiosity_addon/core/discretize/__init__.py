"""Discretisation: faces into elements (elements, grid, uniform), element sides into the patches of the
solve (patchset, clusters), split along the light (signature)."""
