"""Colour conventions shared by the core: linear RGB, Rec. 709 primaries."""
import numpy as np

#: Rec. 709 luminance weights: the error estimates of sampled light are measured on luminance.
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
