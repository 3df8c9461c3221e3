"""Materials -> reflectance and emission: the shader walk (material_properties), the Base Color's
image and its per-face mean over the UVs (base_color_image, face_texture_means), image means, sRGB.

Colours are linear RGB (Blender's scene-linear space).
- reflectance: Principled BSDF Base Color x (1 - Metallic) x (1 - Transmission), Diffuse BSDF Color,
  material.diffuse_color without nodes, an Image Texture on a colour input -> its mean linear colour,
  and on the Base Color of a UV-mapped mesh -> its mean over each face's UV area.
- emission (exitance, W/m^2) = pi x radiance; Cycles' Emission / Principled emission of colour C and
  strength S has radiance S*C.
"""
import math
from dataclasses import dataclass, field

import numpy as np

from ...core.outputs.shading import srgb_to_linear
from ..compat import DEFAULT_SURFACE_PRINCIPLED, node_tree

#: ID property of the nodes apply_to_materials inserts (blender/output/materials.py TAG)
BAKED_LIGHT_KEY = "radiosity_baked_light"
#: Cycles' share of a Principled BSDF's light that its specular layer takes, at normal incidence
#: (what a bake sees: its view is along the normal), over F0, against Roughness 0, 1/16, ... 1:
#: measured in Cycles 5.0 (Diffuse bakes of a plane under a white sky; IOR 1.5, level 0.5; the
#: same within 1% for IOR 1.33 to 3, independent of the light's direction and of Specular Tint)
SPECULAR_ALBEDO = np.array([1.0, 1.0, 0.9999, 0.9992, 0.9973, 0.9926, 0.9828, 0.9647, 0.9346, 0.8897,
                            0.8290, 0.7543, 0.6700, 0.5820, 0.4958, 0.4158, 0.3447])


def principled_diffuse(roughness, ior, level=0.5):
    """The share of a Principled BSDF's Base Color that reaches its diffuse lobe in Cycles (4.0+):
    1 - F0 x SPECULAR_ALBEDO(roughness), F0 = ((ior - 1) / (ior + 1))^2 x 2 x Specular IOR Level
    (the dielectric layer over the diffuse one takes the rest). IOR 1.5, roughness 0.5: 0.963."""
    f0 = min(1.0, ((ior - 1.0) / (ior + 1.0)) ** 2 * 2.0 * max(level, 0.0)) if ior > 0 else 0.0
    g = float(np.interp(np.clip(roughness, 0.0, 1.0), np.linspace(0.0, 1.0, len(SPECULAR_ALBEDO)), SPECULAR_ALBEDO))
    return 1.0 - f0 * g


#: the Base Color of Cycles' surface for meshes without a material (a default Principled BSDF)
DEFAULT_BASE_COLOR = (0.8, 0.8, 0.8)
#: Cycles' diffuse reflectance of a surface without a material: that Principled BSDF's diffuse share
#: (Blender 4.2: a Diffuse BSDF of 0.8; compat.DEFAULT_SURFACE_PRINCIPLED)
DEFAULT_REFLECTANCE = tuple(c * (principled_diffuse(0.5, 1.5) if DEFAULT_SURFACE_PRINCIPLED else 1.0)
                            for c in DEFAULT_BASE_COLOR)


def image_mean(image):
    """Mean linear RGB of an image (8-bit sRGB images are linearised per pixel)."""
    n = image.size[0] * image.size[1]
    if n == 0:
        return None
    px = np.empty(n * image.channels, dtype=np.float32)
    image.pixels.foreach_get(px)
    rgb = px.reshape(n, image.channels)[:, :3].astype(np.float64)
    if not image.is_float and image.colorspace_settings.name.lower().startswith("srgb"):
        rgb = srgb_to_linear(rgb)
    return rgb.mean(axis=0)


def _socket_color(socket, notes):
    """Linear RGB of a colour input: its value, or what a linked RGB / Image Texture node gives."""
    if socket.is_linked:
        node = socket.links[0].from_node
        if node.type == "TEX_IMAGE" and node.image is not None:
            mean = image_mean(node.image)
            if mean is not None:
                return mean
        if node.type == "RGB":
            return np.array(node.outputs[0].default_value[:3], dtype=np.float64)
        notes.add(f"a '{node.name}' node drives '{socket.name}': its unlinked value is used")
    return np.array(socket.default_value[:3], dtype=np.float64)


@dataclass
class TextureSpec:
    """An Image Texture on the Base Color (Principled) or Color (Diffuse): the image, the UV map it
    reads ("" = the mesh's render UV map, what Cycles uses without a UV Map node), the Mapping
    node's affine map from UV to image coordinates (2,3), interpolation and extension."""
    image: object
    uv_map: str = ""
    transform: np.ndarray = field(default_factory=lambda: np.eye(2, 3))
    interpolation: str = "Linear"
    extension: str = "REPEAT"


def _surface_shader(mat):
    tree = getattr(mat, "node_tree", None) if mat is not None else None
    if tree is None:
        return None
    outs = [n for n in tree.nodes if n.type == "OUTPUT_MATERIAL" and n.target in ("ALL", "CYCLES")]
    out = next((n for n in outs if n.is_active_output), outs[0] if outs else None)
    if out is None or not out.inputs["Surface"].is_linked:
        return None
    node = out.inputs["Surface"].links[0].from_node
    while _baked_light(node):          # apply_to_materials' group: the material's own shader behind it
        shader = node.inputs.get("Shader")
        if shader is None or not shader.is_linked:
            return None
        node = shader.links[0].from_node
    return node


def _baked_light(node):
    """True for the node group bpy.ops.radiosity.apply_to_materials inserts before a material's
    output (blender/output/materials.py): a bake reads the shader behind it."""
    return node.type == "GROUP" and bool(node.get(BAKED_LIGHT_KEY))


def base_color_texture(mat, notes=None):
    """TextureSpec of the Image Texture driving the Base Color (Principled) or Color (Diffuse) of the
    shader on a material's output, or None (no such texture, or a vector input not understood: a
    UV Map node, a Texture Coordinate node's UV and Mapping nodes between them are)."""
    shader = _surface_shader(mat)
    name = {"BSDF_PRINCIPLED": "Base Color", "BSDF_DIFFUSE": "Color"}.get(getattr(shader, "type", None))
    sock = shader.inputs[name] if name else None
    if sock is None or not sock.is_linked:
        return None
    node = sock.links[0].from_node
    if node.type != "TEX_IMAGE" or node.image is None or node.image.size[0] * node.image.size[1] == 0:
        return None
    found = _vector(node.inputs["Vector"], notes)
    if found is None:
        return None
    uv_map, transform = found
    interpolation = node.interpolation if node.interpolation in ("Linear", "Closest") else "Linear"
    extension = node.extension if node.extension in ("REPEAT", "EXTEND", "CLIP", "MIRROR") else "REPEAT"
    return TextureSpec(node.image, uv_map, transform, interpolation, extension)


def _vector(socket, notes, depth=0):
    """(uv map name, (2,3) affine map) of what drives an Image Texture's Vector input, or None."""
    if not socket.is_linked:
        return "", np.eye(2, 3)
    link = socket.links[0]
    node = link.from_node
    if node.type == "UVMAP":
        return node.uv_map, np.eye(2, 3)
    if node.type == "TEX_COORD" and link.from_socket.name == "UV" and not node.from_instancer:
        return "", np.eye(2, 3)
    if node.type == "MAPPING" and depth < 8:
        inner = _vector(node.inputs["Vector"], notes, depth + 1)
        m = _mapping(node, notes)
        if inner is None or m is None:
            return None
        uv_map, t = inner
        return uv_map, m[:, :2] @ t + np.concatenate([np.zeros((2, 2)), m[:, 2:]], axis=1)
    if notes is not None:
        notes.add(f"an image's coordinates come from a '{node.name}' node: the image's mean colour is used")
    return None


def _mapping(node, notes):
    """(2,3) affine map of a Mapping node on UVs (rotation about Z only), or None."""
    inp = node.inputs
    linked = [k for k in ("Location", "Rotation", "Scale") if k in inp and inp[k].is_linked]
    rot = np.array(inp["Rotation"].default_value[:]) if "Rotation" in inp else np.zeros(3)
    if linked or abs(rot[0]) > 1e-9 or abs(rot[1]) > 1e-9:
        if notes is not None:
            notes.add(f"Mapping node '{node.name}': only unlinked values and rotations about Z are read; "
                      "the image's mean colour is used")
        return None
    loc = np.array(inp["Location"].default_value[:2]) if "Location" in inp else np.zeros(2)
    scale = np.array(inp["Scale"].default_value[:2]) if "Scale" in inp else np.ones(2)
    c, s = math.cos(rot[2]), math.sin(rot[2])
    R = np.array([[c, -s], [s, c]])
    kind = node.vector_type
    if kind in ("POINT", "VECTOR"):          # out = T + R (S v)   (VECTOR: no translation)
        A, t = R @ np.diag(scale), (loc if kind == "POINT" else np.zeros(2))
    elif kind == "TEXTURE":                  # the inverse: out = S^-1 R^-1 (v - T)
        if (np.abs(scale) < 1e-12).any():
            return None
        A = np.diag(1.0 / scale) @ R.T
        t = -A @ loc
    else:
        return None
    return np.concatenate([A, t[:, None]], axis=1)


def _image_texels(image):
    """((H, W, 3) RGB texels of an image as stored, srgb): 8-bit sRGB images keep their encoding
    (Cycles filters them so, then makes them linear: core.outputs.shading.Texture)."""
    w, h = image.size
    px = np.empty(w * h * image.channels, dtype=np.float32)
    image.pixels.foreach_get(px)
    rgb = px.reshape(h, w, image.channels)[..., :3].astype(np.float32)
    if image.channels < 3:
        rgb = np.repeat(px.reshape(h, w, image.channels)[..., :1], 3, axis=2).astype(np.float32)
    return rgb, bool(not image.is_float and image.colorspace_settings.name.lower().startswith("srgb"))


#: Barycentric sample points per triangle of a face's UV fan: the centroid and six around it, all strictly
#: inside (a point on an edge would read the neighbouring texel).
_BARY = np.array([[1, 1, 1], [4, 1, 1], [1, 4, 1], [1, 1, 4], [1, 3, 3], [3, 1, 3], [3, 3, 1]], float)
_BARY /= _BARY.sum(axis=1, keepdims=True)


def face_texture_means(colour, uv, loop_start, loop_total, polys):
    """Mean colour (len(polys),3) over each polygon's UV area: 7 points per fan triangle, weighted
    by the triangle's UV area; colour(uv (m,2)) -> (m,3) reads the image as its node does
    (core.outputs.shading.Texture.colour: mapping, interpolation, extension)."""
    n = loop_total[polys] - 2
    tri_poly = np.repeat(np.arange(len(polys)), n)
    k = np.arange(len(tri_poly)) - np.repeat(np.cumsum(n) - n, n) + 1
    first = loop_start[polys][tri_poly]
    a, b, c = uv[first], uv[first + k], uv[first + k + 1]
    w = 0.5 * np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    pts = _BARY[None, :, :1] * a[:, None] + _BARY[None, :, 1:2] * b[:, None] + _BARY[None, :, 2:] * c[:, None]
    col = colour(pts.reshape(-1, 2)).reshape(len(pts), -1, 3).mean(axis=1)           # (T,3)
    w = np.where(w.sum() > 0, w, 1.0) + 1e-300
    num = np.stack([np.bincount(tri_poly, weights=col[:, j] * w, minlength=len(polys)) for j in range(3)], 1)
    return num / np.bincount(tri_poly, weights=w, minlength=len(polys))[:, None]


def _socket_value(socket, notes):
    if socket.is_linked:
        notes.add(f"'{socket.name}' is driven by a node: its unlinked value is used")
    return float(socket.default_value)


def _backfacing(socket):
    """True when `socket` is driven straight by a Geometry node's Backfacing output."""
    if not socket.is_linked:
        return False
    link = socket.links[0]
    return link.from_node.type == "NEW_GEOMETRY" and link.from_socket.name == "Backfacing"


def _shader(socket, notes, depth=0, back=False):
    """(reflectance RGB, emitted radiance RGB W/(m^2 sr)) of the shader linked to `socket`, seen
    from the front of a face or, back=True, from its back (a Mix Shader on Geometry > Backfacing)."""
    zero = np.zeros(3)
    if not socket.is_linked or depth > 16:
        return zero, zero
    node = socket.links[0].from_node
    if _baked_light(node):
        return _shader(node.inputs["Shader"], notes, depth + 1, back)
    inp = node.inputs
    if node.type == "BSDF_PRINCIPLED":
        rho = _socket_color(inp["Base Color"], notes)
        rho = rho * (1 - _socket_value(inp["Metallic"], notes)) * (1 - _socket_value(inp["Transmission Weight"], notes))
        rho = rho * principled_diffuse(_socket_value(inp["Roughness"], notes), _socket_value(inp["IOR"], notes),
                                       _socket_value(inp["Specular IOR Level"], notes))
        emit = _socket_color(inp["Emission Color"], notes) * _socket_value(inp["Emission Strength"], notes)
        return rho, emit
    if node.type == "BSDF_DIFFUSE":
        return _socket_color(inp["Color"], notes), zero
    if node.type == "EMISSION":
        return zero, _socket_color(inp["Color"], notes) * _socket_value(inp["Strength"], notes)
    if node.type == "ADD_SHADER":
        a, b = _shader(inp[0], notes, depth + 1, back), _shader(inp[1], notes, depth + 1, back)
        if a is None or b is None:
            return None
        return a[0] + b[0], a[1] + b[1]
    if node.type == "MIX_SHADER":
        if _backfacing(inp[0]):
            t = 1.0 if back else 0.0
        else:
            t = 0.5 if inp[0].is_linked else float(inp[0].default_value)
            if inp[0].is_linked:
                notes.add("a Mix Shader factor is driven by a node: 0.5 is used")
        a, b = _shader(inp[1], notes, depth + 1, back), _shader(inp[2], notes, depth + 1, back)
        if a is None or b is None:
            return None
        return (1 - t) * a[0] + t * b[0], (1 - t) * a[1] + t * b[1]
    notes.add(f"shader '{node.name}' ({node.type}) is not understood: its viewport colour is used")
    return None


def material_properties(mat, notes, back=False):
    """(reflectance, exitance W/m^2) of a material on the front of a face (back=True: its back,
    which differs where the material mixes on Geometry > Backfacing); `notes` collects the
    approximations made."""
    if mat is None:
        return np.array(DEFAULT_REFLECTANCE), np.zeros(3)
    tree = node_tree(mat)
    out = None
    if tree is not None:
        outputs = [n for n in tree.nodes if n.type == "OUTPUT_MATERIAL" and n.target in ("ALL", "CYCLES")]
        out = next((n for n in outputs if n.is_active_output), outputs[0] if outputs else None)
    found = _shader(out.inputs["Surface"], notes, back=back) if out is not None else None
    if found is None:
        return np.array(mat.diffuse_color[:3], dtype=np.float64), np.zeros(3)
    rho, radiance = found
    return rho, math.pi * radiance
