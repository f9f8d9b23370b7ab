"""``scara-view simulate``: render a session of the paper's rig (with its truth)."""

from __future__ import annotations

import time

import click

from .main import friendly_errors


def _size(ctx, param, value):
    try:
        w, h = (int(v) for v in value.lower().split("x"))
    except ValueError:
        raise click.BadParameter(f"{value!r} is not WIDTHxHEIGHT, e.g. 1920x1440") from None
    if w < 64 or h < 48:
        raise click.BadParameter(f"{value!r} is too small (at least 64x48)")
    if not 0.5 <= w / h <= 2.0:
        raise click.BadParameter(
            f"{value!r}: the simulated camera's view is set by the width, so WIDTH/HEIGHT must be "
            "between 1/2 and 2 (e.g. 1920x1440, 960x720, 1280x720)")
    return w, h


@click.command("simulate")
@click.argument("out", type=click.Path(file_okay=False))
@click.option("--experiment", "-e", type=click.Choice(["i", "ii", "iii", "wander"]), default="i",
              show_default=True, help="i: joint 1 sweeps; ii: joint 2 sweeps; iii: ii at "
              "joint1 = -45 deg; wander: random jumps of up to 15 deg.")
@click.option("--frames", "-n", "n_frames", type=click.IntRange(min=2), default=60,
              show_default=True, help="Number of frames.")
@click.option("--size", default="1920x1440", callback=_size, show_default=True,
              help="Frame size WIDTHxHEIGHT.")
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of everything random; the same seed gives the same session.")
@click.option("--camera", "lens", type=click.Choice(["fisheye", "pinhole"]), default="fisheye",
              show_default=True, help="Lens model (cv2.fisheye or cv2 standard).")
@click.option("--fps", type=click.FloatRange(min=0, min_open=True), default=0.5,
              show_default=True, help="Frame rate: frames are seconds apart like the paper's.")
@click.option("--distractors/--no-distractors", default=False, show_default=True,
              help="Add a red tomato and green leaves that are not markers.")
@click.option("--plane-offset", "plane_offset", type=click.FloatRange(min=0), default=0.0,
              show_default=True, metavar="MM",
              help="The plane target lies MM below the marker plane.")
@click.option("--plane-target", type=click.Choice(["charuco", "chessboard"]), default="charuco",
              show_default=True, help="Kind of the plane target in calibration/plane.png.")
@click.option("--calibration", type=click.Choice(["none", "truth"]), default="none",
              show_default=True, help="truth: also copy the true camera.yaml/plane.yaml into "
              "calibration/ (replay without calibrating).")
@click.option("--intrinsics-photos", type=click.IntRange(min=0), default=14, show_default=True,
              help="Number of ChArUco photos in calibration/intrinsics/.")
@click.option("--format", "image_format", type=click.Choice(["jpg", "png"]), default="jpg",
              show_default=True, help="Frame image format (JPEG quality 90).")
@click.option("--photo-format", type=click.Choice(["png", "jpg"]), default="png", show_default=True,
              help="Calibration photo format (JPEG quality 95: smaller, as a camera writes them).")
@click.option("--name", default=None, help="Session name (default sim-<experiment>).")
@click.option("--force", is_flag=True, help="Overwrite the session files in a non-empty OUT.")
@friendly_errors
def simulate(out, experiment, n_frames, size, seed, lens, fps, distractors, plane_offset,
             plane_target, calibration, intrinsics_photos, image_format, photo_format, name, force):
    """Render a session of the paper's SCARA rig into OUT, with the truth in OUT/truth/.

    \b
    Examples:
      scara-view simulate /tmp/exp-i --experiment i --frames 40
      scara-view simulate /tmp/wander -e wander --size 960x720 --distractors --calibration truth
    """
    from ..simulate.writer import write_session

    t0 = time.perf_counter()
    path = write_session(
        out, experiment=experiment, n_frames=n_frames, size=size, seed=seed, lens=lens, fps=fps,
        distractors=distractors, plane_offset_mm=plane_offset, plane_target_kind=plane_target,
        calibration=calibration, image_format=image_format, photo_format=photo_format,
        n_intrinsics=intrinsics_photos,
        name=name, force=force, progress=lambda msg: click.echo(msg, err=True),
    )
    click.echo(f"wrote session {path}: {n_frames} frames ({(n_frames - 1) / fps:g} s of recording "
               f"at {fps:g} frames/s); rendering took {time.perf_counter() - t0:.1f} s")
