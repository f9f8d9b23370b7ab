"""Replay a session through pipelines into a recording and an export: the body of
``replay`` and ``compare``, callable without click.

::

    job = run_replay_job(session, specs, recording=rec, export="out.csv")
    job.rows          # report rows: errors, coverage and gaps per pipeline
    job.stopped       # True when `should_stop` ended it early (Ctrl-C)

What a job keeps is the small per-frame record of `pipeline.replay` (never the
images). An export is written as rows arrive; when the job fails it is thrown
away (an existing file of that name is left as it was), when it is stopped it
is kept with every processed row.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from ..evaluation.encoder_alignment import aligned_encoder
from ..evaluation.frames import score_frames
from ..evaluation.report import ReportRow, report_rows
from ..pipeline.export import EstimateWriter
from ..pipeline.replay import ReplayResult, build_pipelines, replay
from ..pipeline.spec import PipelineSpec
from ..rerun_log.frames import ReplayLogger
from ..rerun_log.sinks import FLUSH_EVERY_S, Recording
from ..session.calibration_files import plane_rms_problem
from ..session.frames import Frame
from ..session.manifest import near_misses
from ..session.session import Session
from ..smoothing import OfflineOptions, OfflinePasses
from ..tune.sanity import for_session as colour_sanity
from .encoder_offsets import EncoderOffsets, OffsetRequest, estimate, known
from .selection import FrameRange


@dataclass(frozen=True)
class LogOptions:
    """What a replay logs to its recording besides overlays and series.

    Attributes
    ----------
    images : bool
        The raw camera frames.
    undistort_every : int
        Log the undistorted frame every N-th frame (0: never).
    undistort_scale : float, optional
        Its size relative to the raw frame; None: half, at most 640 px wide
        (`rerun_log.undistorted.undistorted_view_size`).
    split_every : int
        Start a new part of the recording every N frames (0: one recording);
        needs a split `rerun_log.sinks.Recording`.
    masks : bool
        Outline a missed marker's HSV mask where it was searched (`rerun_log.frames`).
    """

    images: bool = True
    undistort_every: int = 1
    undistort_scale: float | None = None
    split_every: int = 0
    masks: bool = False


@dataclass
class ReplayJobResult:
    """What a replay job did.

    Attributes
    ----------
    result : ReplayResult
        Per-frame traces of every pipeline.
    rows : list of ReportRow
        `evaluation.report.report_rows` of `result`: what ``report`` prints.
    frames : FrameRange
        The frames asked for.
    elapsed_s : float
        Wall time of the frame loop.
    export : Path or None
        The export written (complete, or partial when `stopped`).
    export_rows : int
    export_replaced : bool
        An existing file of that name was replaced.
    warnings : list of str
        Set-up problems found before the first frame (no calibration, ...).
    specs : list of PipelineSpec
    tol_mm : list of float
        The geometric gate each pipeline used (`Pipeline.tol`).
    colour : list of str
        Colour sanity findings over the processed frames (`tune.sanity`).
    offsets : EncoderOffsets or None
        The encoder offsets applied (given, declared or estimated), each
        pipeline's estimate (`encoder_offsets.estimate`) and the notes on an
        ``auto`` that could not be estimated.
    """

    result: ReplayResult
    rows: list[ReportRow]
    frames: FrameRange
    elapsed_s: float
    export: Path | None = None
    export_rows: int = 0
    export_replaced: bool = False
    warnings: list[str] = field(default_factory=list)
    specs: list[PipelineSpec] = field(default_factory=list)
    tol_mm: list[float] = field(default_factory=list)
    colour: list[str] = field(default_factory=list)
    offsets: EncoderOffsets | None = None

    @property
    def processed(self) -> int:
        """Frames processed."""
        return len(self.result.frames)

    @property
    def stopped(self) -> bool:
        """True when the job was stopped before its last frame."""
        return self.result.stopped

    @property
    def last_frame(self) -> int | None:
        """Session index of the last frame processed (None before the first)."""
        f = self.result.frames
        return f[-1] if f else None

    @property
    def rate(self) -> float:
        """Frames per second of the frame loop."""
        return self.processed / self.elapsed_s if self.elapsed_s > 0 else float("nan")


def check_setup(session: Session) -> list[str]:
    """Set-up problems that keep a replay from giving angles it can trust, as warning lines.

    No calibration; a ``plane.yaml`` whose own RMS says it cannot be right;
    malformed rows of ``encoders.csv`` that were skipped; encoder angles that
    look like degrees.

    Raises
    ------
    ValueError
        A ``camera.yaml`` made for another image size than the frames': every
        pixel would be undistorted wrongly.
    """
    warnings = []
    if session.camera is None or session.plane is None:
        missing = [n for n, v in (("camera.yaml", session.camera), ("plane.yaml", session.plane))
                   if v is None]
        warnings.append(
            f"no {' or '.join(missing)} in {session.calibration_dir}: markers are tracked in "
            f"pixels but no joint angles are computed. Run `scara-view calibrate {session.root}` "
            "first.")
    cam = session.camera
    if cam is not None and tuple(cam.image_size) != tuple(session.image_size):
        raise ValueError(
            f"{session.calibration_dir / 'camera.yaml'}: calibrated for {cam.image_size[0]}x"
            f"{cam.image_size[1]} but the frames are {session.image_size[0]}x"
            f"{session.image_size[1]}")
    if session.plane is not None:
        bad_fit = plane_rms_problem(session.calibration_dir / "plane.yaml", session.plane)
        if bad_fit:
            warnings.append(bad_fit)
    if session.encoders is not None:
        warnings += session.encoders.problems(session.root / "encoders.csv")
    m = session.manifest
    warnings += [f"{m.path}: {line}" for line in near_misses(m.raw or {})]  # likely typos
    return warnings


class _OffLoop:
    """A consumer called on a worker thread of its own, a frame at a time and in order.

    Each call waits for the one before, so that at most one frame is in hand
    and the consumer sees the frames as it would on the loop's thread; `close`
    waits for the last (and raises what the consumer raised).
    """

    def __init__(self, consume: Callable, name: str):
        self.consume = consume
        self._pool = ThreadPoolExecutor(1, thread_name_prefix=name)
        self._pending: Future | None = None

    def __call__(self, frame, estimates, enc) -> None:
        self._wait()
        self._pending = self._pool.submit(self.consume, frame, estimates, enc)

    def _wait(self) -> None:
        pending, self._pending = self._pending, None
        if pending is not None:
            pending.result()

    def close(self, check: bool = True) -> None:
        """Wait for the last frame and stop the worker; `check`: raise what the consumer
        raised (not while the job is failing anyway: its own error is the one to see)."""
        try:
            self._wait()
        except Exception:
            if check:
                raise
        finally:
            self._pool.shutdown()


def run_replay_job(session: Session, specs: Sequence[PipelineSpec], *,
                   frames: FrameRange | None = None, recording=None,
                   log: LogOptions = LogOptions(), export=None,
                   progress: Callable[[int], None] | None = None,
                   should_stop: Callable[[], bool] | None = None,
                   label: str | None = None,
                   offsets: OffsetRequest | None = None,
                   offline: OfflineOptions | None = None,
                   source: Iterable[Frame] | None = None,
                   consumers: Sequence[Callable] = (),
                   sanity_worker: bool = False) -> ReplayJobResult:
    """Stream `session` through `specs`, logging to `recording` and writing `export`.

    Parameters
    ----------
    session : Session
    specs : sequence of PipelineSpec
    frames : FrameRange, optional
        Default: every frame.
    recording : rerun_log.sinks.Recording or rerun.RecordingStream, optional
        Where to log (its sinks opened by the caller, e.g. with
        `rerun_log.sinks.open_recording_files`); None logs nothing. A
        `Recording` is flushed to its file every few seconds (what a SIGKILL
        can lose) and split into parts when ``log.split_every`` says so.
    log : LogOptions
    export : path, optional
        Write the estimates CSV here (the contract's export columns).
    progress : callable, optional
        Called with each processed frame's index.
    should_stop : callable, optional
        Asked before each frame (e.g. a `StopFlag`); True stops the job there
        and keeps what was done.
    label : str, optional
        The session's name in the report rows.
    offsets : OffsetRequest, optional
        The encoder offsets to apply (given, ``auto``, or the manifest's);
        every pipeline's estimate is made either way. With ``auto`` the
        recording's encoder series and errors are logged after the last frame.
    offline : OfflineOptions, optional
        The offline pass after the forward one (`smoothing`): ``smooth`` and
        ``max_fill``. Its results are what the export, the recording's series
        and the report rows give; the causal values stay beside them.
    source : iterable of Frame, optional
        Process these frames instead of the session's (a live camera,
        `live.job`; `frames` then only names the range in the result). The
        encoders are then read again after the last frame, with every sample
        that came in.
    consumers : sequence of callables, optional
        Called as ``consumer(frame, estimates, encoder)`` per frame before the
        recording and the export (a live publisher: as soon as the estimates
        are made).
    sanity_worker : bool
        Look at the frames' colours (`tune.sanity`: a reduced copy of each
        frame, 2-3.5 ms of CPU at 960x720) on a worker thread, frame by frame
        and in order, instead of the loop's: the same lines, and a loop that
        is free sooner for the next frame (a live camera's).

    Returns
    -------
    ReplayJobResult

    Raises
    ------
    ValueError
        A set-up that cannot run (see `check_setup`, bad plugin options).
    """
    frames = frames or FrameRange(0, len(session), 1)
    offsets = offsets or OffsetRequest()
    offline = offline or OfflineOptions()
    warnings = check_setup(session)
    pipes = build_pipelines(session, specs)
    start = known(session, offsets)
    out = recording if isinstance(recording, Recording) else None
    stream = out.stream if out is not None else recording
    if log.split_every and (out is None or not out.split):
        raise ValueError("split_every needs a recording opened with split=True")
    consumers = list(consumers)  # each frame, with the causal estimates
    records = []     # each final frame (after the offline pass), in order
    logger = None
    logged = [0]

    def part_ends(frame) -> bool:
        return bool(log.split_every and logged[0] and logged[0] % log.split_every == 0)

    if stream is not None:
        logger = ReplayLogger(stream, session.manifest, [s.key for s in specs],
                              camera=session.camera, plane=session.plane,
                              undistort_every=log.undistort_every,
                              undistort_scale=log.undistort_scale, log_images=log.images,
                              encoder_live=not offsets.auto, masks=log.masks,
                              smoothed=offline.smooth)
        logger.log_static()

        def log_frame(frame, estimates, enc):
            if part_ends(frame):
                logger.close()  # the last undistorted frame goes to the part it belongs to
                out.next_part()
                logger.log_static()
            logger.log_frame(frame, estimates, enc, final=False)
            logged[0] += 1
            if out is not None:
                out.frames += 1

        def log_final(estimates, enc):
            logger.log_final(estimates, enc, score_frames(estimates, enc, session.manifest,
                                                          session.camera, session.plane))

        consumers.append(log_frame)
        records.append(log_final)
    writer = None
    written = [0]
    replaced = export is not None and Path(export).exists()
    if export is not None:
        writer = EstimateWriter(export, session.manifest.marker_names)

        def write(estimates, enc):
            for est in estimates:
                writer.write(est)
            written[0] += len(estimates)

        records.append(write)
    if out is not None or writer is not None:
        last = [time.monotonic()]

        def checkpoint(frame, estimates, enc):
            # What a SIGKILL can lose: the last few seconds, never what was flushed. The
            # recording first: the export on disk never holds a frame the recording lacks.
            if time.monotonic() - last[0] >= FLUSH_EVERY_S:
                if out is not None:
                    logger.flush_series()
                    out.checkpoint(force=True)
                if writer is not None:
                    writer.flush()
                last[0] = time.monotonic()

        consumers.append(checkpoint)
    sanity = colour_sanity(session)
    checker = None
    if sanity is not None:
        if sanity_worker:
            checker = _OffLoop(sanity.consume, "scara-view-sanity")
        consumers.append(checker if checker is not None else sanity.consume)
    t0 = time.perf_counter()
    try:
        result = replay(session, pipes, start=frames.start, stop=frames.stop, step=frames.step,
                        consumers=consumers, records=records, progress=progress,
                        should_stop=should_stop,
                        encoder_angles=session.encoder_angles(start.applied.time_offset_s,
                                                              start.applied.offset_rad),
                        finish=OfflinePasses(offline, len(pipes), session.manifest.link_lengths_mm)
                        if offline.active else None, barrier=part_ends,
                        frames=source)
        elapsed = time.perf_counter() - t0
        found = estimate(result, offsets, start)
        if (session.encoders is not None and result.frames
                and (source is not None or not found.applied.same_offsets(start.applied))):
            result.encoder = aligned_encoder(session.encoders.at, result.traces[0].t, found.applied)
        if logger is not None and not logger.encoder_live:
            logger.log_encoder_track(result.frames, result.traces[0].t if result.traces else [],
                                     result.encoder, result.traces)
    except KeyboardInterrupt:
        if writer is not None:
            writer.close()  # stopped hard: keep the rows written so far
        raise
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    finally:
        try:
            if checker is not None:  # before the lines are read
                checker.close(check=sys.exc_info()[0] is None)
        finally:
            if logger is not None:
                logger.close()
    if writer is not None:
        writer.close()
    rows = report_rows(result, label=label, estimates=found.estimates, applied=found.applied,
                       applied_from=(found.angle_from, found.time_from))
    return ReplayJobResult(result, rows, frames, elapsed, None if export is None else Path(export),
                           written[0], replaced, warnings, list(specs), [p.tol for p in pipes],
                           sanity.lines() if sanity is not None else [], found)
