"""Rays: tracing backends (backends), rays against element sides (element_rays), hemisphere rays from
patches (hemisphere), the spatial index of near elements (spatial)."""
