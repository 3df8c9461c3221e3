"""Fixtures for the Blender-layer tests (real bpy). Every test starts from empty factory settings with
the add-on registered; scenes are built in the tests with bpy.ops / bpy.data and the builders of
tests/support/blender.py."""
import os
import sys
import warnings

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

bpy = pytest.importorskip("bpy")
import radiosity_addon  # noqa: E402


@pytest.fixture(autouse=True)
def no_deprecated_api():
    """A DeprecationWarning raised in the add-on's Blender layer or in the tests and their support code
    fails the test: the code must not use what the newest Blender deprecates (5.2: Material.use_nodes,
    World.use_nodes)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("error", category=DeprecationWarning,
                                module=r"(radiosity_addon\.blender|tests\.)")
        yield


@pytest.fixture
def addon():
    """Empty scene, add-on registered; unregistered afterwards."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    radiosity_addon.register()
    yield bpy.context.scene.radiosity
    radiosity_addon.unregister()
