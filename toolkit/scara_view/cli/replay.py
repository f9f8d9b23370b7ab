"""``scara-view replay``: the main job."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import click

from .. import plugins
from ..evaluation.gaps import REJECTED_GEOMETRY
from ..evaluation.report import report_rows
from ..evaluation.summary import format_summary_table
from ..pipeline.export import EstimateWriter
from ..pipeline.replay import build_pipelines
from ..pipeline.replay import replay as run_replay
from ..pipeline.spec import PRESETS, parse_pipeline
from ..rerun_log.blueprints import blueprint_for
from ..rerun_log.frames import ReplayLogger
from ..rerun_log.sinks import default_rrd, open_recording, output_options
from ..session.session import Session
from ..tune.sanity import for_session
from .main import UserError, friendly_errors


def parse_frames(text: str | None, n: int) -> tuple[int, int, int]:
    """``START:STOP[:STEP]`` (either end may be empty) -> range arguments."""
    if not text:
        return 0, n, 1
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise UserError(f"--frames {text!r}: expected START:STOP or START:STOP:STEP, e.g. 0:50")
    try:
        start = int(parts[0]) if parts[0] else 0
        stop = int(parts[1]) if parts[1] else n
        step = int(parts[2]) if len(parts) == 3 and parts[2] else 1
    except ValueError:
        raise UserError(f"--frames {text!r}: START, STOP and STEP must be whole numbers") from None
    if start >= n:
        raise UserError(f"--frames {text!r}: the session has only {n} frames")
    if step < 1 or start < 0 or stop <= start:
        raise UserError(f"--frames {text!r}: need 0 <= START < STOP and STEP >= 1")
    return start, min(stop, n), step


def pipeline_options(fn):
    """``--pipeline`` / ``--preset`` options shared by replay and compare."""
    fn = click.option(
        "--preset", "presets", multiple=True, type=click.Choice(sorted(PRESETS)),
        help="A named pipeline: paper-kf (the paper's contour + Kalman), paper-pf (the paper's "
             "HSV particle filter) or default. Repeatable.")(fn)
    fn = click.option(
        "--pipeline", "-p", "pipelines", multiple=True, metavar="DETECTOR+TRACKER",
        help="A pipeline as detector+tracker, with options in brackets: "
             "'contour+kalman', 'blob(method=dog)+coast', 'contour+kalman(preset=paper)'. "
             "Repeatable. See `scara-view plugins` for the names.")(fn)
    return fn


def resolve_specs(pipelines, presets, default=("default",)):
    texts = list(pipelines) + list(presets)
    if not texts:
        texts = list(default)
    specs = []
    for t in texts:
        spec = parse_pipeline(t)
        for kind, name in (("detector", spec.detector), ("tracker", spec.tracker)):
            plugins.load(kind, name)  # raises with the valid names
        specs.append(spec)
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        raise UserError(f"the same pipeline is given twice: {', '.join(keys)}")
    return specs


def run_and_log(session: Session, specs, *, command: str, output, frames, export,
                undistort_every, undistort_scale, log_images, blueprint, quiet=False):
    """Shared body of replay and compare: stream, log, export, summarize."""
    start, stop, step = parse_frames(frames, len(session))
    if session.camera is None or session.plane is None:
        missing = [n for n, v in (("camera.yaml", session.camera), ("plane.yaml", session.plane))
                   if v is None]
        click.secho(
            f"warning: no {' or '.join(missing)} in {session.calibration_dir}: markers are "
            f"tracked in pixels but no joint angles are computed. "
            f"Run `scara-view calibrate {session.root}` first.", fg="yellow", err=True)
    if session.camera is not None and tuple(session.camera.image_size) != tuple(session.image_size):
        raise UserError(
            f"{session.calibration_dir / 'camera.yaml'}: calibrated for "
            f"{session.camera.image_size[0]}x{session.camera.image_size[1]} but the frames are "
            f"{session.image_size[0]}x{session.image_size[1]}")
    pipes = build_pipelines(session, specs)
    keys = [s.key for s in specs]
    n = len(range(start, stop, step))
    rrd = default_rrd(session.name, command)
    with open_recording(output, recording_name=f"{session.name} ({command})", default_path=rrd,
                        blueprint=blueprint(keys, session.image_size)) as rec:
        logger = ReplayLogger(rec, session.manifest, keys, camera=session.camera,
                              plane=session.plane, undistort_every=undistort_every,
                              undistort_scale=undistort_scale, log_images=log_images)
        logger.log_static()
        sanity = for_session(session)
        consumers = [logger.log_frame, sanity.consume]
        writer = None
        if export is not None:
            writer = EstimateWriter(export, session.manifest.marker_names)

            def write(frame, estimates, enc):
                for est in estimates:
                    writer.write(est)

            consumers.append(write)
        t0 = time.perf_counter()
        done = [0]

        def rate():
            dt = time.perf_counter() - t0
            return f"{done[0] / dt:5.1f} frames/s" if dt > 0 and done[0] else ""

        try:
            with click.progressbar(length=n, label=f"{command} {session.name}",
                                   item_show_func=lambda _: rate(), file=sys.stderr,
                                   show_pos=True) as bar:
                def progress(_):
                    done[0] += 1
                    bar.update(1)

                result = run_replay(session, pipes, start=start, stop=stop, step=step,
                                consumers=consumers, progress=progress)
        except BaseException:
            if writer is not None:
                writer.abort()
            raise
        finally:
            logger.close()
        if writer is not None:
            writer.close()
        elapsed = time.perf_counter() - t0
    if export is not None:
        click.echo(f"wrote {export}  ({n * len(specs)} rows)")
    for idx, why in result.skipped:
        click.secho(f"frame {idx} skipped: {why}", fg="yellow", err=True)
    click.echo(f"{n} frames in {elapsed:.1f} s ({n / elapsed if elapsed else 0:.1f} frames/s)")
    rows = report_rows(result)
    summaries = [r.summary for r in rows]
    if session.encoders is None:
        click.echo("no encoders.csv: no errors to report")
        for s in summaries:
            click.echo(f"{s.pipeline}: {s.measured} measured, {s.predicted} predicted, "
                       f"{s.none} none of {s.frames} frames")
    elif not quiet:
        click.echo(format_summary_table(summaries))
    for r in rows:
        causes = r.frames_by_cause()
        if causes:
            text = ", ".join(f"{c} {k}" for c, k in causes.items())
            click.echo(f"{r.pipeline}: {len(r.gaps)} gap(s), {r.gap_frames} frame(s) without a "
                       f"measurement: {text}")
        if causes.get(REJECTED_GEOMETRY, 0) >= max(2, 0.2 * r.summary.frames):
            click.secho(
                f"hint: {r.pipeline} turned many candidates away by the arm's geometry; if the "
                "calibration is rough, widen the gate, e.g. -p 'contour+kalman(tol_mm=60)' "
                "(the events in the recording say how far off they were)", fg="yellow", err=True)
    for line in sanity.lines():
        click.secho(f"warning: {line}", fg="yellow", err=True)
    return result, summaries


def frame_options(undistort_every: int):
    """``--frames --export --undistort-* --no-images``, shared by replay and compare."""

    def deco(fn):
        for opt in reversed([
            click.option("--frames", metavar="START:STOP[:STEP]",
                         help="Only these frames, e.g. 0:40 or ::2."),
            click.option("--export", type=click.Path(dir_okay=False, path_type=Path),
                         help="Write the estimates to this CSV (the session format's export "
                              "columns; one row per frame and pipeline)."),
            click.option("--undistort-every", default=undistort_every, show_default=True,
                         metavar="N", type=click.IntRange(min=0),
                         help="Log the undistorted frame every N-th frame (0: never)."),
            click.option("--undistort-scale", default=0.5, show_default=True,
                         type=click.FloatRange(0.05, 1.0),
                         help="Size of the logged undistorted frame relative to the raw frame."),
            click.option("--no-images", is_flag=True,
                         help="Do not log camera images (small recordings)."),
        ]):
            fn = opt(fn)
        return fn

    return deco


@click.command("replay")
@click.argument("session", type=click.Path(exists=True, file_okay=False, path_type=Path))
@pipeline_options
@frame_options(undistort_every=1)
@output_options
@friendly_errors
def replay_cmd(session, pipelines, presets, frames, export, undistort_every, undistort_scale,
               no_images, output):
    """Replay SESSION through marker detectors and trackers, and log every step to Rerun.

    For each frame: detect the markers, track them, map them to the marker plane
    through the session's calibration, compute both joint angles and compare them
    with the encoders. The recording holds the raw and undistorted frames, the
    detections, tracks and particles, the world-plane arm, joint-angle series
    against the encoders, their errors and a log of events.

    \b
    Examples:
      scara-view replay sessions/demo
      scara-view replay sessions/demo --preset paper-kf --export kf.csv
      scara-view replay sessions/demo -p 'blob(method=log)+kalman' --spawn
    """
    s = Session(session)
    specs = resolve_specs(pipelines, presets)
    run_and_log(s, specs, command="replay", output=output, frames=frames, export=export,
                undistort_every=undistort_every, undistort_scale=undistort_scale,
                log_images=not no_images, blueprint=blueprint_for)


replay = replay_cmd
