"""The memory budget (core.transport.memory): checked before allocating, with a clear SceneTooLarge."""
import pytest

from radiosity_addon.core import SceneTooLarge, bake
from tests.support.builders import square_scene


def test_memory_is_checked_before_allocating():
    scene = square_scene()
    with pytest.raises(SceneTooLarge, match=r"250000 patches need about .* GiB") as info:
        bake(scene, patch_size=0.002, form_factors="analytic")          # 500 x 500 patches: 500 GB
    assert isinstance(info.value, MemoryError)
    with pytest.raises(SceneTooLarge, match="only 0.0 GiB may be used"):
        bake(scene, patch_size=0.1, form_factors="analytic", max_memory=1e6)
