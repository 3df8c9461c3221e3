"""Helpers shared by the core: arrays, colour, linear algebra, sampling and warps, threads."""
