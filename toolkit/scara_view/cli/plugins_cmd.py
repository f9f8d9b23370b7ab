"""``scara-view plugins``: what detectors, trackers and presets are installed, and their options."""

from __future__ import annotations

import textwrap

import click

from .. import plugins as registry
from ..pipeline.spec import BASE_MODES, PRESETS

WIDTH = 100


def _entry(head: str, text: str, w: int) -> list[str]:
    """``      head   text``, the text wrapped under itself."""
    first = f"      {head:<{w}}  "
    return textwrap.wrap(text, WIDTH, initial_indent=first,
                         subsequent_indent=" " * len(first)) or [first.rstrip()]


def _options(cls) -> list[str]:
    opts = registry.plugin_options(cls)
    if not opts:
        return ["      (no options)"]
    w = max(len(f"{o.name}={o.default}") for o in opts)
    out = []
    for o in opts:
        out += _entry(f"{o.name}={o.default}", o.doc, w)
    return out


@click.command("plugins")
def plugins():
    """List the registered detectors and trackers with their options, and the presets.

    A pipeline is written DETECTOR(OPTIONS)+TRACKER(OPTIONS), options as
    name=value separated by commas, e.g. 'contour(min_circularity=0.6)+kalman(gate=8)'.
    An option shown as "auto" is worked out from the session when not given.

    Detectors and trackers are entry points in the groups scara_view.detectors
    and scara_view.trackers: a package of your own adds one by declaring it in
    its pyproject.toml (see docs/plugins.md).
    """
    for kind in ("detector", "tracker"):
        click.echo(f"{kind}s:")
        for name in registry.available(kind):
            try:
                cls = registry.load(kind, name)
            except Exception as e:  # a broken third-party plugin must not hide the others
                click.echo(f"  {name:<14} (cannot be loaded: {type(e).__name__}: {e})")
                continue
            click.echo(f"  {name:<14} {registry.plugin_summary(cls)}")
            for line in _options(cls):
                click.echo(line)
        click.echo("")
    click.echo("pipeline options (in either bracket, e.g. contour+kalman(tol_mm=40,base=detected)):")
    for line in (_entry("base=fixed", f"Where the base marker is: {' | '.join(BASE_MODES)}. fixed: "
                        "the mean of its first detections; detected: measured every frame; "
                        "origin: the calibration's origin (the paper's).", 11)
                 + _entry("tol_mm=auto", "How far (mm) a candidate may lie off the circle the "
                          "arm's geometry allows; auto: max(20 mm, 6 % of the first link). Raise "
                          "it for a rough calibration.", 11)):
        click.echo(line)
    click.echo("")
    click.echo("presets (--preset NAME):")
    for name, spec in PRESETS.items():
        click.echo(f"  {name:<14} {spec.text()}")
