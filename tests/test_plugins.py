"""The name registries: every declared plugin loads, unknown names list the valid ones."""

from __future__ import annotations

import tomllib
from importlib.metadata import entry_points
from pathlib import Path

import pytest

from scara_view import plugins
from scara_view.detectors.base import Detector
from scara_view.trackers.base import Tracker

BASES = {"detector": Detector, "tracker": Tracker}
PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"


def _declared(kind):
    data = tomllib.loads(PYPROJECT.read_text())
    return data["project"]["entry-points"][plugins.GROUPS[kind]]


@pytest.mark.parametrize("kind", list(plugins.GROUPS))
def test_installed_entry_points_match_pyproject(kind):
    """The editable install is not stale: its entry points are those pyproject declares."""
    installed = {ep.name: ep.value for ep in entry_points(group=plugins.GROUPS[kind])}
    for name, target in _declared(kind).items():
        assert installed.get(name) == target, f"reinstall: {name} -> {target}"


@pytest.mark.parametrize("kind, name", [(k, n) for k in plugins.GROUPS for n in _declared(k)])
def test_every_declared_plugin_loads_and_subclasses_its_base(kind, name):
    cls = plugins.load(kind, name)
    assert isinstance(cls, type) and issubclass(cls, BASES[kind])
    assert name in plugins.available(kind)


@pytest.mark.parametrize("kind", list(plugins.GROUPS))
def test_unknown_name_lists_the_valid_ones(kind):
    with pytest.raises(ValueError) as info:
        plugins.load(kind, "no-such-plugin")
    msg = str(info.value)
    assert "no-such-plugin" in msg
    for name in _declared(kind):
        assert name in msg


def test_runtime_registration(monkeypatch):
    monkeypatch.setitem(plugins._runtime, "detector", dict(plugins._runtime["detector"]))

    class Mine(Detector):
        name = "mine"

    plugins.register("detector", "mine", Mine)
    assert plugins.load("detector", "mine") is Mine
    assert "mine" in plugins.available("detector")
    assert plugins.available("detector") == sorted(plugins.available("detector"))
