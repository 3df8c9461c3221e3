"""Tiny picture helpers for the core demo: a pinhole camera ray-cast of patch colours, PNG output.

No imaging library is needed: PNG is written with zlib. Colours are linear radiance (B/pi)
times `exposure`, clipped and encoded as sRGB.
"""
import struct
import zlib

import numpy as np

from radiosity_addon.core.rays.backends import make_tracer


def render_patches(result, eye, target, up=(0, 1, 0), fov_deg=39.3, width=256, height=256,
                   backend="auto"):
    """Linear radiance image (H,W,3) of a Result seen through a pinhole camera (flat patches)."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    fwd = target - eye
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, fwd)
    t = np.tan(np.radians(fov_deg) / 2)
    xs = ((np.arange(width) + 0.5) / width * 2 - 1) * t * width / height
    ys = (1 - (np.arange(height) + 0.5) / height * 2) * t
    X, Y = np.meshgrid(xs, ys)
    d = fwd + X[..., None] * right - 0 + Y[..., None] * true_up
    d = (d / np.linalg.norm(d, axis=-1, keepdims=True)).reshape(-1, 3)
    tris, owner = result.patches.triangles()
    prim, _ = make_tracer(tris, backend).intersect(np.broadcast_to(eye, d.shape), d)
    img = np.zeros((len(d), 3))
    hit = prim >= 0
    patch = owner[prim[hit]]
    front = np.einsum("ij,ij->i", d[hit], result.patches.normal[patch]) < 0
    img[np.flatnonzero(hit)[front]] = result.radiosity[patch[front]] / np.pi
    return img.reshape(height, width, 3)


def to_srgb8(linear, exposure=1.0):
    x = np.clip(np.asarray(linear) * exposure, 0, 1)
    s = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    return (s * 255 + 0.5).astype(np.uint8)


def write_png(path, rgb8):
    """Write an (H,W,3) uint8 array as a PNG file."""
    h, w, _ = rgb8.shape
    raw = b"".join(b"\x00" + rgb8[y].tobytes() for y in range(h))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
    with open(path, "wb") as fh:
        fh.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                 + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
