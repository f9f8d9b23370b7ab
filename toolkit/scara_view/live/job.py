"""A live run: the camera's frames through the replay job, as they come; callable without click.

::

    template = LiveSession("sessions/rig")
    source = open_source("http://raspberrypi.local:8000/stream.mjpg")
    res = run_live_job(template, specs, source, recording=rec, record="run-1",
                       publish=("127.0.0.1", 9870), should_stop=flag)

One frame loop. The frames go through `jobs.replay_job.run_replay_job`, the
body of ``replay``: the same pipeline step (`pipeline.run.Pipeline.step`),
the same Rerun logging (`rerun_log.frames.ReplayLogger`), the same export
(`pipeline.export`) and the same summary rows. What is live is around it:

* the source and its reader (`live.camera`): arrival times, the recording,
  reconnecting;
* the decoder (`live.decoding`): the newest arrival, decoded while the loop
  works on the frame before;
* the pacing (`live.pacing`): the loop takes the newest frame and the ones it
  never took are counted as skipped;
* the publishing (`live.publish`): a JSON line per processed frame, sent as
  soon as the estimate is made, before anything is logged;
* the encoders (`live.encoders`), read at each frame as they come in;
* what Rerun gets beyond a replay's: the latency and skip series and the
  camera's gaps (``live/latency_ms``, ``live/skipped``, ``events``).

Live publishes the causal estimate (what the trackers know at that frame);
there is no second pass.

The latency of a frame is the time from its arrival (its bytes demuxed,
before decoding) to its line's sending: decoding, any wait for the loop to
finish the frame before, and the pipeline's step.
"""

from __future__ import annotations

import gc
from array import array
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rerun as rr

from ..jobs.encoder_offsets import OffsetRequest
from ..jobs.replay_job import LogOptions, ReplayJobResult, check_setup, run_replay_job
from ..pipeline.heap import keep_freed_frames
from ..pipeline.spec import PipelineSpec
from ..rerun_log import paths
from ..rerun_log.series import SeriesColumns
from ..rerun_log.sinks import Recording
from ..session.frames import Frame
from ..smoothing import OfflineOptions
from . import publish
from .camera import CameraReader, Outage
from .decoding import Decoder
from .encoders import EncoderInput
from .pacing import LiveClock, Newest
from .recording import Flusher, LiveRecorder
from .sources import Source
from .template import LiveSession

#: Seconds the loop waits for a frame before it looks at the stop flag and the clock again.
POLL_S = 0.1


@dataclass
class LiveState:
    """Counters of a run in progress (what a status line shows).

    Attributes
    ----------
    frame : int or None
        The last frame processed.
    processed, skipped : int
        Frames processed, and frames the loop never took because a newer one
        had come (it was behind).
    received : int
        Frames the camera sent (and the recording holds).
    latency_s : float
        The last frame's arrival-to-publish time.
    lost : bool
        The camera is away now.
    """

    frame: int | None = None
    processed: int = 0
    skipped: int = 0
    received: int = 0
    latency_s: float = float("nan")
    lost: bool = False
    skipped_before: int = 0  # skipped just before the frame being processed


@dataclass
class LiveJobResult:
    """What a live run did.

    Attributes
    ----------
    job : ReplayJobResult or None
        The replay job over the processed frames (None when no frame came).
    received, processed, skipped : int
        Frames the camera sent, the pipeline processed, it never took (behind).
    outages : list of Outage
        The camera's gaps, cause ``camera lost``.
    latency_s : ndarray
        Arrival to publish, per processed frame.
    ended : str
        ``stopped`` (a signal or `should_stop`), ``duration``, ``source ended``.
    published, publish_failed : int
    publish_url : str or None
    encoders : EncoderInput or None
        Its counters (received, accepted, out_of_order, bad, clock offset).
    record : Path or None
        The recording's folder.
    recorded_frames, recorded_encoders : int
    """

    job: ReplayJobResult | None
    received: int
    processed: int
    skipped: int
    outages: list[Outage]
    latency_s: np.ndarray
    ended: str
    published: int = 0
    publish_failed: int = 0
    publish_url: str | None = None
    encoders: EncoderInput | None = None
    record: Path | None = None
    recorded_frames: int = 0
    recorded_encoders: int = 0
    warnings: list[str] = field(default_factory=list)
    camera_error: str = ""  # what the camera said the last time it failed

    @property
    def last_frame(self) -> int | None:
        return None if self.job is None else self.job.last_frame

    @property
    def unprocessed(self) -> int:
        """Frames received after the last one processed (the run ended first)."""
        return max(0, self.received - self.processed - self.skipped)


class _LiveLog:
    """What a live run logs to Rerun beyond the replay's: latency, skips, the camera's gaps."""

    def __init__(self, stream):
        self.rec = stream
        self.series = SeriesColumns(stream) if stream is not None else None
        self.said = 0  # outages whose end was logged
        if stream is not None:
            stream.log(paths.LIVE_LATENCY, rr.SeriesLines(names=["latency, arrival to publish (ms)"],
                                                          colors=[(230, 160, 40)]), static=True)
            stream.log(paths.LIVE_SKIPPED, rr.SeriesPoints(names=["frames skipped before this one"],
                                                           colors=[(200, 60, 60)],
                                                           marker_sizes=[3.0]), static=True)

    def frame(self, frame: Frame, latency_s: float, skipped: int, outages: list[Outage]) -> None:
        if self.rec is None:
            return
        self.series.add(paths.LIVE_LATENCY, frame.index, frame.t, 1000.0 * latency_s)
        self.series.add(paths.LIVE_SKIPPED, frame.index, frame.t, float(skipped))
        # A gap is logged at the first frame processed after it (the loop may still be on a
        # frame from before it when the camera comes back).
        done = []
        for o in outages[self.said:]:
            if o.back_t is None or frame.index <= o.after_frame:
                break
            done.append(o)
        if done:
            self.rec.set_time("frame", sequence=frame.index)
            self.rec.set_time("time", duration=float(frame.t))
            for o in done:
                self.rec.log(paths.EVENTS, rr.TextLog(o.text(), level="WARN"))
            self.said += len(done)

    def close(self, outages: list[Outage], last: Frame | None) -> None:
        if self.rec is None:
            return
        rest = outages[self.said:]
        if rest and last is not None:  # lost and not back when the run ended
            self.rec.set_time("frame", sequence=last.index)
            self.rec.set_time("time", duration=float(last.t))
            for o in rest:
                self.rec.log(paths.EVENTS, rr.TextLog(o.text(), level="WARN"))
        self.series.flush()


def check_specs(specs: Sequence[PipelineSpec]) -> None:
    """Refuse pipelines that cannot run live (the annotations detector needs clicked frames)."""
    for s in specs:
        if s.detector == "annotations":
            raise ValueError(f"pipeline {s.name!r}: the annotations detector reads clicks on a "
                             "recorded session's frames; live frames have none")


def run_live_job(template: LiveSession, specs: Sequence[PipelineSpec], source: Source, *,
                 recording=None, log: LogOptions | None = None, export=None,
                 record=None, force: bool = False,
                 publish_to: tuple[str, int] | None = None,
                 encoders_at: tuple[str, int] | None = None,
                 duration: float | None = None,
                 should_stop: Callable[[], bool] | None = None,
                 progress: Callable[[LiveState], None] | None = None,
                 on_event: Callable[[str], None] | None = None,
                 offsets: OffsetRequest | None = None,
                 label: str | None = None) -> LiveJobResult:
    """Run `specs` on the frames of `source` as they come, until stopped.

    Parameters
    ----------
    template : LiveSession
        The rig: markers, arm, calibration.
    specs : sequence of PipelineSpec
        The first one is published.
    source : Source
        From `live.sources.open_source`.
    recording : rerun_log.sinks.Recording or rerun.RecordingStream, optional
        Where to log (None: nothing).
    log : LogOptions, optional
        As for a replay (``split_every`` is not for live runs); default `LogOptions()`.
    export : path, optional
        The estimates CSV of the processed frames (the replay's export).
    record : path, optional
        Write the session folder here as it goes (`live.recording`).
    force : bool
        Replace an existing session folder at `record`.
    publish_to : (host, port), optional
        Send a JSON line per processed frame there (`live.publish`).
    encoders_at : (host, port), optional
        Listen there for encoder lines (`live.encoders`).
    duration : float, optional
        Stop by itself after this many seconds.
    should_stop : callable, optional
        Asked between frames (a `jobs.interrupt.StopFlag`); True stops the run there.
    progress : callable, optional
        Called with the `LiveState` after each processed frame.
    on_event : callable, optional
        Called with a line of text when the camera is lost, back or awaited.
    offsets : OffsetRequest, optional
        The encoder offsets to apply, as for a replay.
    label : str, optional
        The session's name in the report rows.

    Returns
    -------
    LiveJobResult

    Raises
    ------
    ValueError
        A set-up that cannot run (the template's calibration is for another
        image size than the camera's, a pipeline that cannot run live).
    sources.SourceFailed
        The source can never work (before its first frame).
    """
    check_specs(specs)
    log = log or LogOptions()
    if log.split_every:
        raise ValueError("a live run writes one recording (split_every is for replays)")
    run = _LiveRun(template, source, record=record, force=force, recording=recording,
                   duration=duration, should_stop=should_stop, progress=progress,
                   on_event=on_event)
    return run.run(specs, publish_to, encoders_at,
                   lambda frames, consumers: run_replay_job(
                       template, specs, recording=recording, log=log, export=export, label=label,
                       offsets=offsets, source=frames, consumers=consumers,
                       # Live is causal: no offline pass, whose smoothing and filling would
                       # hold the series, the world view and the export a piece behind.
                       # `replay` of the recording gives the offline estimates.
                       offline=OfflineOptions(max_fill=0),
                       # The colour check's frame reduction off the frame loop's thread: it
                       # would hold the loop 2-3.5 ms a frame after the line, when the next
                       # frame may be waiting.
                       sanity_worker=True))


class _LiveRun:
    """One live run's parts and counters; `run_live_job` builds it and calls `run`."""

    def __init__(self, template: LiveSession, source: Source, *, record, force, recording,
                 duration, should_stop, progress, on_event):
        self.template = template
        self.source = source
        self.duration = duration
        self.should_stop = should_stop
        self.progress = progress
        self.on_event = on_event or (lambda text: None)
        self.clock = LiveClock()
        self.slot = Newest()  # decoded frames, for the loop
        self.state = LiveState()
        self.latencies = array("d")
        self.ended = "stopped"
        self.last: Frame | None = None
        self.frozen = False  # `freeze_heap`
        self.recorder = None if record is None else LiveRecorder(
            record, template.root, source=source.name, force=force)
        self.flusher = self.encoders = self.publisher = None
        expected = None if template.camera is None else template.camera.image_size
        self.reader = CameraReader(source, self.clock, Newest(), recorder=self.recorder,
                                   on_event=self.on_event)
        self.decoder = Decoder(self.reader, self.slot, image_size=expected)
        self.livelog = _LiveLog(recording.stream if isinstance(recording, Recording)
                                else recording)

    # -- the frames -------------------------------------------------------------
    def stopping(self) -> bool:
        """Asked to stop, or the duration is up (`ended` says which)."""
        if self.should_stop is not None and self.should_stop():
            self.ended = "stopped"
            return True
        if self.duration is not None and self.clock.now() >= self.duration:
            self.ended = "duration"
            return True
        return False

    def check(self) -> None:
        """Raise what stopped the reader, the decoder or the recording's flusher (a full disk)."""
        for e in (self.reader.error, self.decoder.error,
                  self.flusher.error if self.flusher is not None else None):
            if e is not None:
                raise e

    def start_camera(self) -> None:
        if not self.reader.started:
            self.reader.start()
            self.decoder.start()

    def _source_done(self) -> bool:
        d = self.decoder
        if (d.ended or not d.running) and not self.slot.waiting():
            self.check()
            self.ended = "source ended"
            return True
        return False

    @property
    def skipped(self) -> int:
        """Frames skipped so far: replaced before they were decoded, or before they were taken."""
        return self.decoder.skipped + self.slot.skipped

    def next_frame(self) -> Frame | None:
        """The newest frame, waiting for one; None when the run is to end."""
        while not self.stopping():
            self.check()
            f, _ = self.slot.take(POLL_S)
            self.state.received = self.reader.received
            self.state.lost = self.reader.lost is not None
            if f is not None:
                skipped = self.skipped
                self.state.skipped_before = skipped - self.state.skipped
                self.state.skipped = skipped
                return f
            if self._source_done():
                break
        return None

    def frames(self):
        """The frames the replay job processes: the newest each time it asks."""
        self.freeze_heap()
        self.start_camera()  # the replay job is set up: the camera may come
        f = self.next_frame()
        while f is not None:
            yield f
            f = self.next_frame()

    def freeze_heap(self) -> None:
        """Leave what the set-up made out of the garbage collector's full passes (`gc.freeze`).

        A full collection walks every object the process holds: after the imports
        and the set-up about 150 000, 65-100 ms at 960x720 on the project's 2-core
        machine, a stall of the frame loop (frames skipped, a latency two or three
        frames long) whenever it comes. In a live run it comes when the objects kept
        since the last one reach a quarter of those held (about one a frame at 30
        frames/s: every 20 minutes or so). Frozen, the set-up's objects are not
        walked: a full pass takes about 1 ms. Collected first when the camera is not
        read yet, so that none of the set-up's garbage is kept; `close` unfreezes.
        Nothing is done when the caller froze objects of its own.
        """
        if gc.get_freeze_count():
            return
        if not self.reader.started:
            gc.collect()
        gc.freeze()
        self.frozen = True

    def image_size(self):
        """The calibration's size; without one, the first frame's (left in the slot)."""
        if self.template.camera is not None:
            return tuple(self.template.camera.image_size)
        self.start_camera()
        while not self.stopping():
            self.check()
            if self.decoder.image_size is not None:
                return self.decoder.image_size
            if self._source_done():
                break
            self.decoder.wait_for_change(POLL_S)
        return None

    # -- per processed frame (consumers of the replay loop) ---------------------
    def published(self, frame, estimates, enc) -> None:
        """First of all: the JSON line, as soon as the estimate is made."""
        latency = self.clock.now() - frame.t
        text = publish.line(estimates[0], latency)
        if self.publisher is not None:
            self.publisher.send(text)
        if self.recorder is not None:
            self.recorder.add_line(text)
        self.latencies.append(latency)
        self.state.latency_s = latency

    def logged(self, frame, estimates, enc) -> None:
        self.livelog.frame(frame, self.latencies[-1], self.state.skipped_before,
                           self.reader.outages)
        self.state.frame, self.state.processed = frame.index, self.state.processed + 1
        self.last = frame
        if self.progress is not None:
            self.progress(self.state)

    # -- the run ------------------------------------------------------------------
    def run(self, specs, publish_to, encoders_at, replay_job) -> LiveJobResult:
        job = None
        try:
            if self.recorder is not None:
                self.flusher = Flusher(self.recorder.flush).start()
            if encoders_at is not None:
                self.encoders = EncoderInput(*encoders_at, self.clock,
                                             recorder=self.recorder).start()
                self.template.encoder_input = self.encoders
            if publish_to is not None:
                self.publisher = publish.UdpPublisher(*publish_to)
            # Everything is set up before the camera is read (with a calibration; without
            # one, before the first frame is taken): the first frames' latency is the
            # pipeline's, not the set-up's, and no frame is skipped while it is built.
            size = self.image_size()
            if size is not None:
                self.template.set_image_size(size)
                keep_freed_frames(size[0] * size[1] * 3)  # decoded on the decoder's thread
                for w in check_setup(self.template):  # the replay job checks it, silently
                    self.on_event(f"warning: {w}")
                job = replay_job(self.frames(), [self.published, self.logged])
        finally:
            self.close()
        return self.result(job)

    def close(self) -> None:
        self.reader.stop()
        for part in (self.decoder, self.flusher, self.encoders):
            if part is not None:
                part.stop()
        for part in (self.recorder, self.publisher):
            if part is not None:
                part.close()
        self.livelog.close(self.reader.outages, self.last)
        if self.frozen:
            gc.unfreeze()
            self.frozen = False

    def result(self, job) -> LiveJobResult:
        pub, rec = self.publisher, self.recorder
        return LiveJobResult(
            job, self.reader.received, self.state.processed, self.state.skipped,
            list(self.reader.outages), np.asarray(self.latencies, dtype=np.float64), self.ended,
            published=pub.sent if pub is not None else 0,
            publish_failed=pub.failed if pub is not None else 0,
            publish_url=pub.url if pub is not None else None,
            encoders=self.encoders, record=None if rec is None else rec.root,
            recorded_frames=rec.frames if rec is not None else 0,
            recorded_encoders=rec.encoder_rows if rec is not None else 0,
            warnings=list(job.warnings) if job is not None else [],
            camera_error=self.reader.last_error)
