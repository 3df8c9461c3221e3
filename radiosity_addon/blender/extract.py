"""Blender scene -> core Scene.

Units: Blender units are taken as metres, as Cycles does (the scene's unit scale is ignored); the
world space of the evaluated, modified meshes is used as is. Colours are linear RGB (Blender's scene-linear space).
- reflectance: Principled BSDF Base Color x (1 - Metallic) x (1 - Transmission), Diffuse BSDF Color,
  material.diffuse_color without nodes, an Image Texture on a colour input -> its mean linear colour,
  and on the Base Color of a UV-mapped mesh -> its mean over each face's UV area.
- emission (exitance, W/m^2) = pi x radiance; Cycles' Emission / Principled emission of colour C and
  strength S has radiance S*C.
- lights: point/spot power P W -> PointLight(P*colour, radius) (intensity P/(4 pi); "Normalize"
  off: P r^2 for radius r, P/pi for radius 0, as Cycles does; a sphere, or with "Soft Falloff" a
  disc facing each point, as Cycles); sun strength S W/m^2 -> SunLight(S*colour, angle)
  travelling along the lamp's -Z; area light of power P and area A -> AreaLight(exitance P/A*colour)
  ("Normalize" on; off: P*colour); world Background colour*strength -> Sky(radiance).
  Every light power is multiplied by 2^exposure and by the blackbody colour when "Temperature" is on.
Two-sided mode marks every face two-sided (Scene(two_sided=...): it receives, reflects and emits on
both sides, as in Cycles); for the pairwise form factors, which need one-sided faces, every face
is passed twice instead (as is and reversed). Per mesh, the corners' world positions and shading
normals (Blender's corner normals: flat, smooth, sharp edges, custom normals) are kept for the
final gather at the corners (core.corners).
"""
import math
from dataclasses import dataclass, field

import bpy
import numpy as np
from mathutils import Vector

from ..core import AreaLight, PointLight, Scene, Sky, SunLight
from ..core.corners import CornerMesh
from ..core.scene import PLANARITY_TOLERANCE
from .compat import node_tree

#: Cycles' colour of a surface without a material.
DEFAULT_REFLECTANCE = (0.8, 0.8, 0.8)
MAX_REFLECTANCE = 0.999
#: Faces smaller than this fraction of their object's size squared are skipped as degenerate.
DEGENERATE_AREA = 1e-12


class ExtractError(Exception):
    """The Blender scene cannot be baked; the message is for the user."""


@dataclass
class MeshPart:
    """One visible mesh's polygons in the core scene."""
    obj: bpy.types.Object        # original object (None for an instance: takes part, not written)
    n_polys: int
    poly_offset: int             # first global polygon index
    corner_pos: np.ndarray       # (L,3) world position of every face corner of the evaluated mesh
    corner_vert: np.ndarray      # (L,) vertex index per corner
    corner_edge: np.ndarray      # (L,) edge index per corner
    loop_start: np.ndarray       # (n_polys,)
    loop_total: np.ndarray       # (n_polys,)
    poly_normal: np.ndarray      # (n_polys,3) world space
    poly_area: np.ndarray        # (n_polys,) m^2, world space
    material_index: np.ndarray   # (n_polys,)
    sharp_edge: np.ndarray       # (E,) bool
    matches_original: bool       # evaluated topology == obj.data topology
    corner_normal: np.ndarray = None   # (L,3) world-space unit shading normal of every corner
    poly_face: np.ndarray = None       # (n_polys,) core face of each polygon (its front), -1 if skipped
    poly_reflectance: np.ndarray = None    # (n_polys,3)
    poly_emission: np.ndarray = None       # (n_polys,3) W/m^2
    original: CornerMesh = None    # the original mesh's corners when modifiers changed the topology
    corner_target: np.ndarray = None   # (L,3) centre of the loop triangle each corner is baked on
    skipped: int = 0             # degenerate polygons left out

    def corner_mesh(self):
        """The core.corners.CornerMesh of this mesh's corners (the original mesh's when modifiers
        changed its topology: those corners are free points of the gather)."""
        if not self.matches_original:
            return self.original
        poly_of = np.repeat(np.arange(self.n_polys), self.loop_total)
        centroid = np.stack([np.bincount(poly_of, weights=self.corner_pos[:, k], minlength=self.n_polys)
                             for k in range(3)], axis=1) / np.maximum(self.loop_total, 1)[:, None]
        return CornerMesh(self.corner_vert, poly_of, self.corner_pos, self.corner_normal, centroid,
                          self.poly_face, self.poly_reflectance, self.poly_emission, self.corner_target)


@dataclass
class Extracted:
    scene: Scene
    parts: list                       # MeshPart per visible mesh
    targets: list                     # the MeshParts to write (selected meshes)
    face_poly: np.ndarray             # (F,) global polygon index of each core face
    face_side: np.ndarray             # (F,) 0 = the side the normal points to, 1 = the back side
    two_sided: bool                   # both sides baked (natively, or as duplicated faces)
    one_sided_area: float             # m^2, each polygon counted once
    reports: list = field(default_factory=list)


# --------------------------------------------------------------------------- materials
def _srgb_to_linear(c):
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def image_mean(image):
    """Mean linear RGB of an image (8-bit sRGB images are linearised per pixel)."""
    n = image.size[0] * image.size[1]
    if n == 0:
        return None
    px = np.empty(n * image.channels, dtype=np.float32)
    image.pixels.foreach_get(px)
    rgb = px.reshape(n, image.channels)[:, :3].astype(np.float64)
    if not image.is_float and image.colorspace_settings.name.lower().startswith("srgb"):
        rgb = _srgb_to_linear(rgb)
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


def base_color_image(mat):
    """The Image Texture driving the Base Color (Principled) or Color (Diffuse) of the shader on a
    material's output, or None. Its per-face average replaces the image mean in extract()."""
    tree = getattr(mat, "node_tree", None) if mat is not None else None
    if tree is None:
        return None
    outs = [n for n in tree.nodes if n.type == "OUTPUT_MATERIAL" and n.target in ("ALL", "CYCLES")]
    out = next((n for n in outs if n.is_active_output), outs[0] if outs else None)
    if out is None or not out.inputs["Surface"].is_linked:
        return None
    shader = out.inputs["Surface"].links[0].from_node
    name = {"BSDF_PRINCIPLED": "Base Color", "BSDF_DIFFUSE": "Color"}.get(shader.type)
    sock = shader.inputs[name] if name else None
    if sock is None or not sock.is_linked:
        return None
    node = sock.links[0].from_node
    if node.type != "TEX_IMAGE" or node.image is None or node.inputs["Vector"].is_linked:
        return None
    return node.image if node.image.size[0] * node.image.size[1] > 0 else None


def _image_texels(image):
    """(H, W, 3) linear RGB texels of an image."""
    w, h = image.size
    px = np.empty(w * h * image.channels, dtype=np.float32)
    image.pixels.foreach_get(px)
    rgb = px.reshape(h, w, image.channels)[..., :3].astype(np.float64)
    if not image.is_float and image.colorspace_settings.name.lower().startswith("srgb"):
        rgb = _srgb_to_linear(rgb)
    return rgb


#: Barycentric sample points per triangle of a face's UV fan: the centroid and six around it, all strictly
#: inside (a point on an edge would read the neighbouring texel).
_BARY = np.array([[1, 1, 1], [4, 1, 1], [1, 4, 1], [1, 1, 4], [1, 3, 3], [3, 1, 3], [3, 3, 1]], float)
_BARY /= _BARY.sum(axis=1, keepdims=True)


def face_texture_means(texels, uv, loop_start, loop_total, polys):
    """Mean texel colour (len(polys),3) over each polygon's UV area: 7 points per fan triangle,
    weighted by the triangle's UV area, nearest texel, repeat wrapping (the Image Texture default)."""
    n = loop_total[polys] - 2
    tri_poly = np.repeat(np.arange(len(polys)), n)
    k = np.arange(len(tri_poly)) - np.repeat(np.cumsum(n) - n, n) + 1
    first = loop_start[polys][tri_poly]
    a, b, c = uv[first], uv[first + k], uv[first + k + 1]
    w = 0.5 * np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    pts = _BARY[None, :, :1] * a[:, None] + _BARY[None, :, 1:2] * b[:, None] + _BARY[None, :, 2:] * c[:, None]
    h, wd = texels.shape[:2]
    col = texels[(np.floor(pts[..., 1] * h).astype(np.int64) % h),
                 (np.floor(pts[..., 0] * wd).astype(np.int64) % wd)].mean(axis=1)       # (T,3)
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
    inp = node.inputs
    if node.type == "BSDF_PRINCIPLED":
        rho = _socket_color(inp["Base Color"], notes)
        rho = rho * (1 - _socket_value(inp["Metallic"], notes)) * (1 - _socket_value(inp["Transmission Weight"], notes))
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


# --------------------------------------------------------------------------- lights and world
def _light_colour(light):
    # exposure, temperature and normalize appeared after Blender 4.2: absent means 0 / off / on
    c = np.array(light.color[:3], dtype=np.float64) * 2.0 ** getattr(light, "exposure", 0.0)
    if getattr(light, "use_temperature", False):
        c = c * np.array(light.temperature_color[:3])
    return c


def _area_polygon(light, matrix):
    """World corners of an area light, counter-clockwise seen from its emitting side (local -Z)."""
    sx = light.size
    sy = light.size if light.shape in ("SQUARE", "DISK") else light.size_y
    if light.shape in ("DISK", "ELLIPSE"):
        n = 32   # a 32-gon of the ellipse's area (radii scaled by sqrt(pi/(n/2 sin(2pi/n))))
        k = math.sqrt(math.pi / (0.5 * n * math.sin(2 * math.pi / n)))
        t = -2 * math.pi * np.arange(n) / n            # clockwise seen from +Z = CCW seen from -Z
        local = [(0.5 * sx * k * math.cos(a), 0.5 * sy * k * math.sin(a)) for a in t]
    else:
        local = [(-sx / 2, -sy / 2), (-sx / 2, sy / 2), (sx / 2, sy / 2), (sx / 2, -sy / 2)]
    corners = np.array([tuple(matrix @ Vector((x, y, 0.0))) for x, y in local])
    return corners[::-1] if matrix.to_3x3().determinant() < 0 else corners   # mirrored: keep emitting to -Z


def convert_light(obj, notes):
    """A core light for a Blender lamp object (None for a lamp that gives no light)."""
    light = obj.data
    m = obj.matrix_world
    power = light.energy * _light_colour(light)
    if light.type in ("POINT", "SPOT"):
        radius = float(light.shadow_soft_size)
        # Blender 4.0+: "Soft Falloff" (the default) makes Cycles use a disc facing each point
        sphere = not getattr(light, "use_soft_falloff", False)
        if not getattr(light, "normalize", True):
            # measured against Cycles 5.0: without Normalize a sphere lamp of radius r has intensity
            # P r^2 per steradian (its radiance is P/pi), a radius-0 lamp P/pi; normalized: P/(4 pi)
            r = light.shadow_soft_size
            power = power * (4 * math.pi * r * r if r > 0 else 4.0)
        pos = np.array(m.translation)
        if light.type == "SPOT":
            if light.use_square:
                notes.add(f"spot light '{obj.name}': the square cone is treated as round")
            direction = np.array((m.to_3x3() @ Vector((0, 0, -1))).normalized())
            return PointLight(pos, power, spot_direction=direction, spot_angle=light.spot_size,
                              spot_blend=light.spot_blend, radius=radius, sphere=sphere)
        return PointLight(pos, power, radius=radius, sphere=sphere)
    if light.type == "SUN":
        direction = np.array((m.to_3x3() @ Vector((0, 0, -1))).normalized())
        return SunLight(direction, power, angle=float(light.angle))
    if light.type == "AREA":
        corners = _area_polygon(light, m)
        area = 0.5 * np.linalg.norm(np.cross(corners, np.roll(corners, -1, axis=0)).sum(axis=0))
        if area <= 0:
            notes.add(f"area light '{obj.name}' has no area: skipped")
            return None
        if light.spread < math.pi - 1e-3:
            notes.add(f"area light '{obj.name}': spread is ignored (full 180 degrees)")
        exitance = power / area if getattr(light, "normalize", True) else power
        return AreaLight(corners, exitance)
    return None


def world_sky(world, notes):
    """Sky radiance W/(m^2 sr) from the world's Background node (None when black or absent)."""
    if world is None:
        return None
    tree = node_tree(world)
    if tree is None:                     # Blender 4.2 with nodes off renders the world colour
        return Sky(np.array(world.color[:3]))
    outs = [n for n in tree.nodes if n.type == "OUTPUT_WORLD" and n.target in ("ALL", "CYCLES")]
    out = next((n for n in outs if n.is_active_output), outs[0] if outs else None)
    if out is None or not out.inputs["Surface"].is_linked:
        return None
    node = out.inputs["Surface"].links[0].from_node
    if node.type != "BACKGROUND":
        notes.add(f"world shader '{node.name}' is not a Background: the world gives no light")
        return None
    radiance = _socket_color(node.inputs["Color"], notes) * _socket_value(node.inputs["Strength"], notes)
    return Sky(radiance) if radiance.any() else None


# --------------------------------------------------------------------------- meshes
def _mesh_arrays(matrix, mesh):
    def get(coll, attr, n, dtype, width=1):
        a = np.empty(n * width, dtype=dtype)
        coll.foreach_get(attr, a)
        return a.reshape(n, width) if width > 1 else a

    m = np.array(matrix)
    co = get(mesh.vertices, "co", len(mesh.vertices), np.float64, 3)
    co = co @ m[:3, :3].T + m[:3, 3]
    npoly, nloop = len(mesh.polygons), len(mesh.loops)
    corner_vert = get(mesh.loops, "vertex_index", nloop, np.int64)
    corner_edge = get(mesh.loops, "edge_index", nloop, np.int64)
    loop_start = get(mesh.polygons, "loop_start", npoly, np.int64)
    loop_total = get(mesh.polygons, "loop_total", npoly, np.int64)
    material_index = get(mesh.polygons, "material_index", npoly, np.int64)
    sharp = np.zeros(len(mesh.edges), dtype=bool)
    attr = mesh.attributes.get("sharp_edge")
    if attr is not None and attr.domain == "EDGE" and len(sharp):
        attr.data.foreach_get("value", sharp)
    return co, corner_vert, corner_edge, loop_start, loop_total, material_index, sharp


def _loop_triangle_centres(mesh, co):
    """(L,3) centre of the first of Blender's loop triangles that holds each corner: a vertex
    colour bake evaluates a corner on that triangle, so the gather leans towards its centre."""
    mesh.calc_loop_triangles()
    tri = np.empty(3 * len(mesh.loop_triangles), dtype=np.int64)
    mesh.loop_triangles.foreach_get("loops", tri)
    tri = tri.reshape(-1, 3)
    cv = np.empty(len(mesh.loops), dtype=np.int64)
    mesh.loops.foreach_get("vertex_index", cv)
    centre = co[cv[tri]].mean(axis=1)
    out = np.zeros((len(mesh.loops), 3))
    order = np.arange(len(tri))[::-1]             # the first triangle holding a loop wins
    for k in range(3):
        out[tri[order, k]] = centre[order]
    return out


def corner_normals(matrix, mesh):
    """(L,3) world-space unit shading normals of a mesh's corners (Blender 4.1+ corner_normals:
    flat faces, smooth shading, sharp edges and custom normals), by the inverse transpose."""
    n = np.empty(3 * len(mesh.loops))
    mesh.corner_normals.foreach_get("vector", n)
    m = np.linalg.inv(np.array(matrix)[:3, :3]).T
    n = n.reshape(-1, 3) @ m.T
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def _polygon_geometry(corner_pos, loop_start, loop_total):
    """Newell normal (unit) and area of every polygon, vectorised over corners."""
    poly_of = np.repeat(np.arange(len(loop_start)), loop_total)
    nxt = np.arange(len(corner_pos)) + 1
    last = loop_start + loop_total - 1
    nxt[last] = loop_start
    cross = np.cross(corner_pos, corner_pos[nxt])
    nvec = np.stack([np.bincount(poly_of, weights=cross[:, k], minlength=len(loop_start)) for k in range(3)], 1)
    twice = np.linalg.norm(nvec, axis=1)
    normal = nvec / np.maximum(twice, 1e-300)[:, None]
    return normal, 0.5 * twice


def _core_faces(corner_pos, corner_vert, loop_start, loop_total, normal, ok):
    """Vertex-index lists for the core and the polygon each comes from. Polygons bent beyond the
    core's planarity tolerance are split into a triangle fan (one core face per triangle)."""
    poly_of = np.repeat(np.arange(len(loop_start)), loop_total)
    centre = np.stack([np.bincount(poly_of, weights=corner_pos[:, k]) for k in range(3)], 1) / loop_total[:, None]
    dev = np.abs(np.einsum("lk,lk->l", corner_pos - centre[poly_of], normal[poly_of]))
    lo, hi = corner_pos.min(axis=0), corner_pos.max(axis=0)
    dev_max = np.maximum.reduceat(dev, loop_start) if len(dev) else dev
    size = np.maximum.reduceat(np.linalg.norm(corner_pos - centre[poly_of], axis=1), loop_start)
    # half the core's tolerance (its "size" is the bounding box, this one the centre distance)
    bent = (loop_total > 3) & (dev_max > 0.5 * PLANARITY_TOLERANCE * np.maximum(size, 1e-12 * np.linalg.norm(hi - lo)))
    faces, owner = [], []
    for p in np.flatnonzero(ok):     # per-polygon loop: a list of index lists is what the core takes
        idx = corner_vert[loop_start[p]:loop_start[p] + loop_total[p]]
        if bent[p]:
            faces.extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
            owner.extend([p] * (len(idx) - 2))
        else:
            faces.append(idx)
            owner.append(p)
    return faces, np.array(owner, dtype=np.int64)


class _Builder:
    """Accumulates the meshes' core faces; one add() per mesh (object or instance)."""

    def __init__(self, two_sided, notes, reports, duplicate=False):
        self.two_sided, self.notes, self.reports, self.duplicate = two_sided, notes, reports, duplicate
        self.parts, self.verts, self.faces, self.rho, self.emit, self.face_poly, self.face_side = \
            [], [], [], [], [], [], []
        self.rho_back, self.emit_back = [], []
        self.n_verts = self.n_polys = 0
        self.one_sided_area = 0.0

    def add(self, obj, label, ob_eval, matrix):
        """obj: the original object to write later (None for an instance, which only takes part)."""
        mesh = ob_eval.to_mesh()
        try:
            co, cvert, cedge, lstart, ltotal, mat_idx, sharp = _mesh_arrays(matrix, mesh)
            cnormal = corner_normals(matrix, mesh)
            ctarget = _loop_triangle_centres(mesh, co)
            matches = obj is not None and (len(mesh.polygons) == len(obj.data.polygons)
                                           and len(mesh.loops) == len(obj.data.loops))
            slots = [s.material for s in ob_eval.material_slots]
            mat_props = [material_properties(m, self.notes) for m in slots] or [material_properties(None, self.notes)]
            back_props = [material_properties(m, self.notes, back=True) for m in slots] or mat_props
            images = [base_color_image(m) for m in slots]
            uv = None
            if any(images) and mesh.uv_layers.active is not None:
                uv = np.empty(2 * len(mesh.loops), dtype=np.float64)
                mesh.uv_layers.active.data.foreach_get("uv", uv)
                uv = uv.reshape(-1, 2)
                texels = {id(im): _image_texels(im) for im in images if im is not None}
        finally:
            ob_eval.to_mesh_clear()
        corner_pos = co[cvert]
        normal, area = _polygon_geometry(corner_pos, lstart, ltotal)
        # a mirrored object (negative determinant) reverses the winding in world space; Blender and
        # Cycles keep its normals, so the front is then the clockwise side
        mirrored = np.linalg.det(np.array(matrix)[:3, :3]) < 0
        if mirrored:
            normal = -normal
        part = MeshPart(obj, len(lstart), self.n_polys, corner_pos, cvert, cedge, lstart, ltotal, normal, area,
                        mat_idx, sharp, matches, corner_normal=cnormal, corner_target=ctarget)
        self.parts.append(part)
        if len(lstart) == 0:
            return
        size = float(np.ptp(co, axis=0).max()) if len(co) else 0.0
        ok = area > DEGENERATE_AREA * max(size, 1e-6) ** 2
        part.skipped = int((~ok).sum())
        if part.skipped:
            self.reports.append(f"'{label}': skipped {part.skipped} degenerate face(s) (zero area)")
        mats = np.clip(mat_idx, 0, len(mat_props) - 1)
        r_obj = np.array([np.clip(r, 0.0, MAX_REFLECTANCE) for r, _ in mat_props])
        e_obj = np.array([np.maximum(e, 0.0) for _, e in mat_props])
        rb_obj = np.array([np.clip(r, 0.0, MAX_REFLECTANCE) for r, _ in back_props])
        eb_obj = np.array([np.maximum(e, 0.0) for _, e in back_props])
        if any((r >= 1).any() for r, _ in mat_props):
            self.notes.add(f"reflectance of a material on '{label}' clipped to {MAX_REFLECTANCE}")
        r_poly = r_obj[mats]
        if uv is not None:     # image textures on Base Color: their mean over each face's UV area
            for m, image in enumerate(images):
                sel = np.flatnonzero(mats == m) if image is not None else ()
                if len(sel):
                    mean = image_mean(image)
                    scale = np.divide(r_obj[m], mean, out=np.zeros(3), where=mean > 0)
                    face = face_texture_means(texels[id(image)], uv, lstart, ltotal, sel)
                    r_poly[sel] = np.clip(face * scale, 0.0, MAX_REFLECTANCE)
        elif any(images):
            self.notes.add(f"'{label}' has an image texture but no UV map: the image's mean colour is used")
        polys, gpoly = _core_faces(corner_pos, cvert + self.n_verts, lstart, ltotal, normal, ok)
        if mirrored:
            polys = [p[::-1] for p in polys]
        mats_f = mats[gpoly]
        part.poly_reflectance, part.poly_emission = r_poly, e_obj[mats]
        part.poly_face = np.full(len(lstart), -1, dtype=np.int64)
        first = np.unique(gpoly, return_index=True)[1]          # a bent polygon's first triangle
        part.poly_face[gpoly[first]] = len(self.faces) + first
        if obj is not None and not matches:
            part.original = _original_corners(obj, r_obj, e_obj)
        gpoly = gpoly + self.n_polys
        self.verts.append(co)
        # the back side: the material seen from behind, where it differs (Backfacing mixes)
        rb_poly = np.where((rb_obj != r_obj).any(axis=1)[mats][:, None], rb_obj[mats], r_poly)
        for side in ((0, 1) if self.duplicate and self.two_sided else (0,)):
            self.faces.extend(p if side == 0 else p[::-1] for p in polys)
            self.rho.append((r_poly if side == 0 else rb_poly)[gpoly - self.n_polys])
            self.emit.append((e_obj if side == 0 else eb_obj)[mats_f])
            if side == 0:
                self.rho_back.append(rb_poly[gpoly - self.n_polys])
                self.emit_back.append(eb_obj[mats_f])
            self.face_poly.append(gpoly)
            self.face_side.append(np.full(len(gpoly), side))
        self.one_sided_area += float(area[ok].sum())
        self.n_verts += len(co)
        self.n_polys += len(lstart)


def _original_corners(obj, r_obj, e_obj):
    """CornerMesh of an object's original mesh (world space) with its materials, for a mesh whose
    modifiers changed the topology: the attribute lives on these corners."""
    mesh = obj.data
    co, cvert, _, lstart, ltotal, mat_idx, _ = _mesh_arrays(obj.matrix_world, mesh)
    poly_of = np.repeat(np.arange(len(lstart)), ltotal)
    pos = co[cvert]
    centroid = np.stack([np.bincount(poly_of, weights=pos[:, k], minlength=len(lstart)) for k in range(3)],
                        axis=1) / np.maximum(ltotal, 1)[:, None]
    mats = np.clip(mat_idx, 0, len(r_obj) - 1)
    return CornerMesh(cvert, poly_of, pos, corner_normals(obj.matrix_world, mesh), centroid,
                      np.full(len(lstart), -1, dtype=np.int64), r_obj[mats], e_obj[mats])


def extract(context, targets, two_sided=True, depsgraph=None, duplicate_sides=False):
    """Build the core Scene from every visible mesh (objects and their instances, e.g. collection or
    geometry-nodes instances), lamp and the world of `context.scene`.

    targets: original mesh objects to write later (they must be visible). duplicate_sides: pass a
    two-sided bake's faces twice (for the pairwise form factors) instead of marking them two-sided.
    Raises ExtractError."""
    depsgraph = depsgraph or context.evaluated_depsgraph_get()
    view_layer = context.view_layer
    notes = set()
    reports = []
    meshes = [o for o in context.scene.objects if o.type == "MESH" and o.visible_get(view_layer=view_layer)]
    hidden = [o.name for o in targets if o not in meshes]
    if hidden:
        raise ExtractError(f"selected mesh(es) not visible: {', '.join(hidden)}")
    b = _Builder(two_sided, notes, reports, duplicate_sides)
    for obj in meshes:
        b.add(obj, obj.name, obj.evaluated_get(depsgraph), obj.matrix_world)
    n_instances = 0
    for inst in depsgraph.object_instances:      # instances are valid only during this iteration
        if (inst.is_instance and inst.object.type == "MESH" and inst.parent is not None
                and inst.parent.original.visible_get(view_layer=view_layer)):
            b.add(None, f"{inst.parent.name} instance", inst.object, inst.matrix_world.copy())
            n_instances += 1
    if n_instances:
        reports.append(f"{n_instances} instance(s) take part in the transport (they are not written)")
    if not b.faces:
        raise ExtractError("no visible mesh faces to bake")
    lights = []
    for obj in context.scene.objects:
        if obj.type == "LIGHT" and obj.visible_get(view_layer=view_layer):
            light = convert_light(obj, notes)
            if light is not None and light.is_nonzero():
                lights.append(light)
    sky = world_sky(context.scene.world, notes)
    if sky is not None:
        lights.append(sky)
    native = two_sided and not duplicate_sides
    scene = Scene(np.concatenate(b.verts), b.faces, np.concatenate(b.rho), np.concatenate(b.emit), lights,
                  two_sided=native, back_reflectance=np.concatenate(b.rho_back) if native else None,
                  back_emission=np.concatenate(b.emit_back) if native else None)
    reports.extend(sorted(notes))
    target_parts = [p for p in b.parts if p.obj is not None and p.obj in targets]
    return Extracted(scene, b.parts, target_parts, np.concatenate(b.face_poly), np.concatenate(b.face_side),
                     two_sided, b.one_sided_area, reports)
