"""The built extension zip, in the Blender of this test run (4.2, 5.0 or 5.2): `make extension` with this
bpy's own builder, then in a fresh bpy process (own user resources folder) install the linux zip with
bpy.ops.extensions.package_install_files, enable it, check that Blender installed the bundled embreex
wheel for its Python and that the add-on traces with it, bake a sun-lit plane, disable."""
import glob
import os
import subprocess
import sys
import zipfile

import pytest

from tests.support.blender import ROOT


SCRIPT = r'''
import glob, math, os, sys
import bpy, numpy as np
bpy.ops.wm.read_factory_settings(use_empty=True)
assert "embreex" not in sys.modules
assert bpy.ops.extensions.package_install_files(filepath=sys.argv[-1], repo="user_default",
                                                enable_on_install=True) == {"FINISHED"}
module = "bl_ext.user_default.radiosity_addon"
assert module in bpy.context.preferences.addons, list(bpy.context.preferences.addons.keys())
# Blender installs the zip's wheel for its own Python into the extensions' site-packages; put that
# ahead of the test environment's embreex so that the bundled one is the one imported
site = os.path.join(os.environ["BLENDER_USER_RESOURCES"], "extensions", ".local", "lib",
                    "python%d.%d" % sys.version_info[:2], "site-packages")
assert glob.glob(os.path.join(site, "embreex-4.4.0.post1.dist-info")), glob.glob(site + "/*")
sys.path.insert(0, site)
import embreex
assert embreex.__file__.startswith(site), embreex.__file__
import importlib
assert importlib.import_module(module + ".core.rays.backends").embree_available()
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
# no material: Cycles' default surface, from 5.0 on a Principled BSDF of Base Color 0.8 (roughness 0.5,
# IOR 1.5) whose specular coat leaves 1 - 0.04 x 0.9346 to the diffuse lobe; in 4.2 a Diffuse BSDF of 0.8
rho = 0.8 * (1 - 0.04 * 0.9346) if bpy.app.version >= (5, 0) else 0.8
assert np.allclose(v.reshape(-1, 4)[:, :3], rho * 2.0 / math.pi, rtol=1e-5), v
bpy.ops.preferences.addon_disable(module=module)
assert not hasattr(bpy.types.Scene, "radiosity")
print("EXTENSION OK", bpy.app.version_string, "embreex from", embreex.__file__, flush=True)
os._exit(0)     # bpy 4.2 can crash while Python shuts down
'''

#: the embreex wheels each platform's zip must carry: one per Python of the supported Blenders
WHEELS = {"linux_x64": "manylinux_2_27_x86_64.manylinux_2_28_x86_64", "windows_x64": "win_amd64"}
PYTHONS = ("cp311", "cp313")        # Blender 4.2 to 5.0, Blender 5.1 and later


def test_extension_zip_installs_and_bakes(tmp_path):
    build = subprocess.run(["make", "-C", ROOT, "extension", f"EXT_PY={sys.executable}"],
                           capture_output=True, text=True, timeout=300)
    if build.returncode != 0 and "pip download" in build.stdout + build.stderr and not glob.glob(
            os.path.join(ROOT, "wheels", "*.whl")):
        pytest.skip("embreex wheels could not be downloaded (no network?)")
    assert build.returncode == 0, build.stdout + build.stderr
    for platform, tag in WHEELS.items():
        zips = glob.glob(os.path.join(ROOT, "dist", f"radiosity_addon-*-{platform}.zip"))
        assert len(zips) == 1, zips
        with zipfile.ZipFile(zips[0]) as z:
            names, manifest = z.namelist(), z.read("blender_manifest.toml").decode()
        for py in PYTHONS:
            wheel = f"wheels/embreex-4.4.0.post1-{py}-{py}-{tag}.whl"
            assert wheel in names and f'"./{wheel}"' in manifest, (platform, wheel)
    for platform in ("macos_arm64", "macos_x64"):
        assert glob.glob(os.path.join(ROOT, "dist", f"radiosity_addon-*-{platform}.zip")), platform
    script = tmp_path / "install.py"
    script.write_text(SCRIPT)
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    zips = glob.glob(os.path.join(ROOT, "dist", "radiosity_addon-*-linux_x64.zip"))
    r = subprocess.run([sys.executable, str(script), zips[0]], capture_output=True, text=True, timeout=300,
                       env=env, cwd=str(tmp_path))
    assert r.returncode == 0 and "EXTENSION OK" in r.stdout, r.stdout + r.stderr
