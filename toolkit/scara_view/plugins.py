"""Name registries for the swappable parts: detectors and trackers.

A plugin is a class registered under a name in an entry-point group of its
distribution's ``pyproject.toml``::

    [project.entry-points."scara_view.detectors"]
    my-detector = "my_package.module:MyDetector"

`load` looks a name up and raises a `ValueError` listing the valid names.
Classes may also be registered at run time with `register` (tests, notebooks).
"""

from __future__ import annotations

from importlib.metadata import entry_points

GROUPS = {"detector": "scara_view.detectors", "tracker": "scara_view.trackers"}
_runtime: dict[str, dict[str, type]] = {g: {} for g in GROUPS}


def register(kind: str, name: str, cls: type) -> None:
    """Register `cls` under `name` for this process (``kind``: detector | tracker)."""
    _runtime[kind][name] = cls


def available(kind: str) -> list[str]:
    """Names of every registered plugin of a kind, sorted."""
    names = {ep.name for ep in entry_points(group=GROUPS[kind])}
    return sorted(names | set(_runtime[kind]))


def load(kind: str, name: str) -> type:
    """The plugin class registered as `name`.

    Raises
    ------
    ValueError
        Unknown name; the message lists the valid ones.
    """
    if name in _runtime[kind]:
        return _runtime[kind][name]
    for ep in entry_points(group=GROUPS[kind]):
        if ep.name == name:
            return ep.load()
    raise ValueError(f"unknown {kind} {name!r}; available: {', '.join(available(kind))}")
