"""``scara-view plugins``: what detectors, trackers and presets are installed."""

from __future__ import annotations

import re

import click

from .. import plugins as registry
from ..pipeline.spec import PRESETS


def _summary(cls) -> str:
    """The docstring's first line in plain words (no RST markup, no pointer to the source)."""
    doc = (cls.__doc__ or "").strip().splitlines()
    line = doc[0] if doc else ""
    line = re.sub(r"``([^`]*)``", r"\1", line)
    return re.sub(r"\s*\(see the module docstring[^)]*\)", "", line)


@click.command("plugins")
def plugins():
    """List the registered detectors, trackers and pipeline presets.

    Detectors and trackers are entry points in the groups ``scara_view.detectors``
    and ``scara_view.trackers``: a package of your own adds one by declaring it
    in its pyproject.toml (see docs/plugins.md).
    """
    for kind in ("detector", "tracker"):
        click.echo(f"{kind}s:")
        for name in registry.available(kind):
            try:
                cls = registry.load(kind, name)
                click.echo(f"  {name:<14} {_summary(cls)}")
            except Exception as e:  # a broken third-party plugin must not hide the others
                click.echo(f"  {name:<14} (cannot be loaded: {type(e).__name__}: {e})")
    click.echo("presets:")
    def part(name, opts):
        text = ", ".join(f"{k}={v}" for k, v in opts.items())
        return f"{name}({text})" if text else name

    for name, spec in PRESETS.items():
        click.echo(f"  {name:<14} {part(spec.detector, spec.detector_options)}+"
                   f"{part(spec.tracker, spec.tracker_options)}, base {spec.base}")
