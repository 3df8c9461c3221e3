"""scripts/bake_radiosity.py end to end (bpy as a Python module), including its error exits."""
import math
import os
import re
import subprocess
import sys

import bpy
import numpy as np
import pytest

from tests.support.blender import ROOT, attribute, diffuse_material, grid


SCRIPT = os.path.join(ROOT, "scripts", "bake_radiosity.py")


def _run(*args):
    return subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True, timeout=120)


@pytest.fixture
def blend(addon, tmp_path):
    """A saved scene: a 1 m plane (rho 0.5) under a sun of strength 2, plus a light-less copy."""
    grid("Plane", 1.0, 2, material=diffuse_material("grey", (0.5, 0.5, 0.5)))
    path = str(tmp_path / "dark.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.object.light_add(type="SUN")
    bpy.context.object.data.energy = 2.0
    path = str(tmp_path / "scene.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return path


def test_cli_bakes_and_saves(blend, tmp_path):
    out = str(tmp_path / "out.blend")
    r = _run(blend, "--patch-size", "0.2", "--solver", "jacobi", "--one-sided", "--output-blend", out)
    assert r.returncode == 0, r.stderr
    bpy.ops.wm.open_mainfile(filepath=out)
    np.testing.assert_allclose(attribute(bpy.data.objects["Plane"])[:, :3], 0.5 * 2 / math.pi, rtol=1e-6)
    assert "Radiosity_front" not in bpy.data.objects["Plane"].data.color_attributes      # one-sided
    assert bpy.context.view_layer.material_override is None                   # renders unchanged


def test_cli_render_preview(blend, tmp_path):
    out = str(tmp_path / "out.blend")
    r = _run(blend, "--patch-size", "0.5", "--render-preview", "--output-blend", out)
    assert r.returncode == 0, r.stderr
    bpy.ops.wm.open_mainfile(filepath=out)
    assert bpy.context.view_layer.material_override.name == "Radiosity Preview"


def test_cli_bakes_lightmaps(blend, tmp_path):
    """--output TEXTURE --lightmap-size 16 --exr-dir --no-adaptive-texels: the saved file holds the
    packed lightmap (gathered at every texel point), the directory its OpenEXR, and the plane no
    attribute."""
    out, exr = str(tmp_path / "out.blend"), tmp_path / "exr"
    r = _run(blend, "--quality", "PREVIEW", "--output", "TEXTURE", "--lightmap-size", "16", "--exr-dir", str(exr),
             "--no-adaptive-texels", "--output-blend", out)
    assert r.returncode == 0, r.stderr
    assert (exr / "Plane_Radiosity.exr").exists()
    bpy.ops.wm.open_mainfile(filepath=out)
    image = bpy.data.images["Plane Radiosity"]
    assert tuple(image.size) == (16, 16) and image.packed_file is not None
    px = np.empty(16 * 16 * 4, dtype=np.float32)
    image.pixels.foreach_get(px)
    np.testing.assert_allclose(px.reshape(-1, 4)[:, :3], 0.5 * 2.0 / math.pi, rtol=1e-4)
    assert "Radiosity" not in bpy.data.objects["Plane"].data.color_attributes
    assert not bpy.context.scene.radiosity.lightmap_adaptive
    gathered, shown = re.search(r"light gathered at ([\d,]+) of ([\d,]+) texel points",
                                bpy.context.scene.radiosity.last_summary).groups()
    assert gathered == shown


def test_cli_help():
    r = _run("--help")
    assert r.returncode == 0 and "--patch-size" in r.stdout and "--output-blend" in r.stdout
    assert "--lightmap-atlas" in r.stdout and "--no-adaptive-texels" in r.stdout


@pytest.mark.parametrize("args, code, message", [
    (["missing.blend"], 2, "no such file"),
    (["{blend}", "--objects", "Sun"], 1, "No mesh in the selection"),
    (["{blend}", "--objects", "Nope"], 2, "no object named Nope"),
    (["{dark}"], 1, "No light"),
    (["{blend}", "--solver", "magic"], 2, "invalid choice"),
])
def test_cli_error_exits(blend, args, code, message):
    dark = os.path.join(os.path.dirname(blend), "dark.blend")
    r = _run(*[a.format(blend=blend, dark=dark) for a in args])
    assert r.returncode == code, r.stdout + r.stderr
    assert message in r.stderr
    assert "Traceback" not in r.stderr
