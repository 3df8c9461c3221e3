"""Fixtures shared by the core tests."""
import pytest

from tests.support.scenes import cornell_box


@pytest.fixture(scope="module")
def cornell_scene():
    """The Cornell box: (Scene, groups of face indices by surface name)."""
    scene, groups = cornell_box()
    return scene, groups
