"""``scara-view tune``: learn each marker's colour and size from clicks on the session's frames."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..rerun_log.sinks import default_rrd, open_recording, output_options
from ..session.session import Session
from .main import UserError, allow_outside_option, friendly_errors


@click.command("tune")
@click.argument("session", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--frames", metavar="START:STOP[:STEP]",
              help="Use only the annotations of these frames, e.g. 0:40 or ::5.")
@click.option("--point", "points", multiple=True, metavar="FRAME:MARKER:U,V",
              help="A marker's centre clicked by hand, in raw pixels: FRAME is a frame index "
                   "or file name, e.g. --point 3:tip:412,230. Repeatable; adds to (or replaces "
                   "the same frame's row of) annotations.csv.")
@click.option("--write", is_flag=True,
              help="Write the learnt ranges into session.toml (its comments and layout are "
                   "kept, and a backup session.toml.bak is made). Without it, the TOML that "
                   "would be written is printed.")
@output_options
@allow_outside_option
@friendly_errors
def tune(session, frames, points, write, allow_outside, output):
    """Learn each clicked marker's HSV ranges and apparent size from SESSION's own frames.

    Click the centre of each marker in a few frames (3 to 5, with the arm in
    different places and the light as it varies) in annotations.csv, or give
    them with --point. For each clicked marker, tune finds the sphere around
    the click, chooses HSV boxes that take its pixels and reject everything
    else in those frames, and measures its diameter in pixels; with a
    calibration, the size range covers the arm's whole workspace. It prints,
    per marker, the share of the sphere and of the background that the old and
    the new ranges take, and warns when no box separates them. Markers with no
    click keep their ranges.

    The recording shows each clicked frame with the pixels the old and new
    ranges take, the clicks and the fitted spheres, and H, S, V histograms of
    the marker against the background.

    \b
    Examples:
      scara-view tune sessions/rig                       print the TOML it would write
      scara-view tune sessions/rig --write               update session.toml (backup kept)
      scara-view tune sessions/rig --point 0:tip:412,230 --point 7:tip:150.5,301
    """
    from ..jobs import parse_frame_range
    from ..tune.log import TuneLogger, blueprint
    from ..tune.run import format_result, gather_clicks, parse_point, tune_session
    from ..tune.write import updated_text, write_updates

    s = Session(session, allow_outside=allow_outside)
    rng = None
    if frames:
        sel = parse_frame_range(frames, len(s))
        if sel.note:
            click.secho(sel.note, fg="yellow", err=True)
        rng = sel.indices
    clicks = gather_clicks(s, [parse_point(p, s) for p in points], rng)
    if not clicks:
        raise UserError(f"{s.root}: no clicks to learn from: add rows file,marker,u,v to "
                        f"{s.root / 'annotations.csv'} (the marker's centre in a few frames) or "
                        "give --point FRAME:MARKER:U,V")
    names = [m.name for m in s.markers if any(c.marker == m.name for c in clicks)]
    n_frames = len({c.frame for c in clicks})
    click.echo(f"{len(clicks)} click(s) of {', '.join(names)} in {n_frames} frame(s)", err=True)
    with open_recording(output, recording_name=f"{s.name} (tune)",
                        default_path=default_rrd(s.root, "tune"), blueprint=blueprint(names),
                        echo=lambda m: click.echo(m, err=True)) as rec:
        logger = TuneLogger(rec)
        with click.progressbar(length=2 * n_frames, label=f"tune {s.name}",
                               file=sys.stderr) as bar:
            result = tune_session(s, clicks, progress=lambda *_: bar.update(1),
                                  on_frame=logger.on_frame)
        logger.finish(result)
    for line in format_result(result):
        if line.startswith("warning:"):
            click.secho(line, fg="yellow", err=True)
        else:
            click.echo(line)
    updates = result.updates()
    if not updates:
        raise UserError("no marker could be learnt from the clicks (see the warnings above)")
    manifest = s.manifest.path
    if write:
        bak = write_updates(manifest, updates)
        click.echo(f"wrote {manifest} ({', '.join(updates)}); the old one is {bak}")
    else:
        click.echo(f"# {manifest} with --write would read:")
        click.echo(updated_text(manifest, updates), nl=False)
