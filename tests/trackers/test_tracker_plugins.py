"""Every tracker loads by its registered name and follows the common rules."""

import pytest

from scara_view import plugins
from scara_view.trackers import CoastTracker, KalmanTracker, NoTracker, Tracker

NAMES = {"none": NoTracker, "kalman": KalmanTracker, "coast": CoastTracker}


@pytest.mark.parametrize("name", sorted(NAMES))
def test_loads_by_name(name):
    cls = plugins.load("tracker", name)
    assert cls is NAMES[name] and issubclass(cls, Tracker)
    assert cls.name == name
    assert name in plugins.available("tracker")


@pytest.mark.parametrize("name", sorted(NAMES))
def test_unknown_option_is_a_type_error(name):
    cls = plugins.load("tracker", name)
    with pytest.raises(TypeError, match="bogus"):
        cls(["elbow", "tip"], bogus=1)


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(ValueError, match="kalman"):
        plugins.load("tracker", "kalmann")
