"""Light sources (core.light.sources): bad parameters give a clear InvalidScene."""
import pytest

from radiosity_addon.core import InvalidScene, PointLight


def test_invalid_lights():
    with pytest.raises(InvalidScene, match="power must be a finite RGB triple >= 0"):
        PointLight((0, 0, 1), (-1, 0, 0))
    with pytest.raises(InvalidScene, match="spot_angle needs a spot_direction"):
        PointLight((0, 0, 1), (1, 1, 1), spot_angle=1.0)
