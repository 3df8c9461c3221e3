"""The built extension zip: `make extension`, then in a fresh bpy process (own user resources folder)
install it with bpy.ops.extensions.package_install_files, enable, bake a sun-lit plane, disable."""
import glob
import os
import subprocess
import sys

import pytest

from conftest import ROOT

SCRIPT = r'''
import math, sys
import bpy, numpy as np
bpy.ops.wm.read_factory_settings(use_empty=True)
assert bpy.ops.extensions.package_install_files(filepath=sys.argv[-1], repo="user_default",
                                                enable_on_install=True) == {"FINISHED"}
module = "bl_ext.user_default.radiosity_addon"
assert module in bpy.context.preferences.addons, list(bpy.context.preferences.addons.keys())
import embreex
print("embreex from", embreex.__file__)
bpy.ops.mesh.primitive_plane_add(size=1.0)
plane = bpy.context.object
bpy.ops.object.light_add(type="SUN")
bpy.context.object.data.energy = 2.0
bpy.context.object.select_set(False)
plane.select_set(True)
assert bpy.ops.radiosity.bake() == {"FINISHED"}
a = plane.data.color_attributes["Radiosity"]
v = np.empty(len(a.data) * 4, dtype=np.float32)
a.data.foreach_get("color", v)
# no material: Cycles' default surface, reflectance 0.8
assert np.allclose(v.reshape(-1, 4)[:, :3], 0.8 * 2.0 / math.pi, rtol=1e-5), v
bpy.ops.preferences.addon_disable(module=module)
assert not hasattr(bpy.types.Scene, "radiosity")
print("EXTENSION OK")
'''


def test_extension_zip_installs_and_bakes(tmp_path):
    build = subprocess.run(["make", "-C", ROOT, "extension"], capture_output=True, text=True, timeout=300)
    if build.returncode != 0 and "pip download" in build.stdout + build.stderr and not glob.glob(
            os.path.join(ROOT, "wheels", "*.whl")):
        pytest.skip("embreex wheels could not be downloaded (no network?)")
    assert build.returncode == 0, build.stdout + build.stderr
    zips = glob.glob(os.path.join(ROOT, "dist", "radiosity_addon-*-linux_x64.zip"))
    assert len(zips) == 1, zips
    script = tmp_path / "install.py"
    script.write_text(SCRIPT)
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    r = subprocess.run([sys.executable, str(script), zips[0]], capture_output=True, text=True, timeout=300,
                       env=env, cwd=str(tmp_path))
    assert r.returncode == 0 and "EXTENSION OK" in r.stdout, r.stdout + r.stderr
    for name in ("windows_x64", "macos_arm64", "macos_x64"):
        assert glob.glob(os.path.join(ROOT, "dist", f"radiosity_addon-*-{name}.zip")), name
