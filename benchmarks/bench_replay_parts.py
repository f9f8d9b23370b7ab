"""Where a logged replay's CPU goes, per thread and stage: decode, pipeline step, logging, undistorted view.

    python benchmarks/bench_replay_parts.py [--session DIR] [--repeat 5] [--pipeline default]
                                            [--undistort-scale S]

The default replay with its default logging (as `bench_replay.py` runs it),
timed with `time.thread_time()` around each stage on the thread that runs it:
the reader thread's decoding (`pipeline.replay.prefetch`), the pipeline's
`step` and `ReplayLogger.log_frame` on the main thread, the undistorted view's
remap and encode on its worker; "rest" is the process's CPU time less these
(Rerun's batcher and file writer, OpenCV's worker threads, the replay loop).
CPU ms per frame, the best of `--repeat` runs for each figure separately: on
a shared machine these vary less than the rates do.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import rerun as rr
from common import simulated_session

from scara_view.pipeline.replay import build_pipelines, replay
from scara_view.pipeline.spec import parse_pipeline
from scara_view.rerun_log.frames import ReplayLogger
from scara_view.rerun_log.undistorted import UndistortedView
from scara_view.session import Session


def run(session: Session, text: str, tmp: Path, scale: float | None = None) -> dict[str, float]:
    """CPU ms per frame of each stage of one logged replay."""
    spent = {"decode": 0.0, "step": 0.0, "log_frame": 0.0, "undistort": 0.0}
    frames = Session.frames

    def timed_frames(self, *a, **k):  # runs on the reader thread
        it = frames(self, *a, **k)
        while True:
            c = time.thread_time()
            f = next(it, None)
            spent["decode"] += time.thread_time() - c
            if f is None:
                return
            yield f

    undistort = UndistortedView._log

    def timed_undistort(self, *a):  # runs on the view's worker thread
        c = time.thread_time()
        undistort(self, *a)
        spent["undistort"] += time.thread_time() - c

    spec = parse_pipeline(text)
    pipe = build_pipelines(session, [spec])[0]
    step = pipe.step

    def timed_step(frame):
        c = time.thread_time()
        out = step(frame)
        spent["step"] += time.thread_time() - c
        return out

    pipe.step = timed_step
    rec = rr.RecordingStream("scara-view-bench")
    rec.save(tmp / "parts.rrd")
    logger = ReplayLogger(rec, session.manifest, [spec.key], camera=session.camera,
                          plane=session.plane, undistort_scale=scale)
    logger.log_static()

    def timed_log(*a):
        c = time.thread_time()
        logger.log_frame(*a)
        spent["log_frame"] += time.thread_time() - c

    Session.frames, UndistortedView._log = timed_frames, timed_undistort
    try:
        c0 = time.process_time()
        replay(session, [pipe], consumers=[timed_log])
        logger.close()
        rec.flush()
        total = time.process_time() - c0
    finally:
        Session.frames, UndistortedView._log = frames, undistort
        rec.disconnect()
    out = {k: 1000 * v / len(session) for k, v in spent.items()}
    out["rest"] = 1000 * total / len(session) - sum(out.values())
    out["total"] = 1000 * total / len(session)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--session", type=Path, help="a session with camera.yaml and plane.yaml "
                    "(default: a simulated 1920x1440 wander session, cached)")
    ap.add_argument("--repeat", type=int, default=5, help="runs; the best of each figure is kept")
    ap.add_argument("--pipeline", default="default")
    ap.add_argument("--undistort-scale", type=float, default=None,
                    help="the undistorted view's size relative to the raw frame (default: the "
                         "replay's, half and at most 640 px wide)")
    a = ap.parse_args()
    session = Session(a.session or simulated_session())
    w, h = session.image_size
    print(f"session {session.root}: {len(session)} frames, {w}x{h}")
    print("load average before: {:.1f} {:.1f} {:.1f}".format(*os.getloadavg()))
    best: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as d:
        for _ in range(a.repeat):
            for k, v in run(session, a.pipeline, Path(d), a.undistort_scale).items():
                best[k] = min(best.get(k, float("inf")), v)
    print("load average after: {:.1f} {:.1f} {:.1f}".format(*os.getloadavg()))
    where = {"decode": "reader thread", "step": "main thread", "log_frame": "main thread",
             "undistort": "view worker", "rest": "Rerun, OpenCV threads, loop",
             "total": "whole process"}
    logging = ("default logging" if a.undistort_scale is None
               else f"default logging, --undistort-scale {a.undistort_scale:g}")
    print(f"\n| {a.pipeline}, {logging} | thread | CPU ms/frame (best of {a.repeat}) |")
    print("|---|---|---|")
    for k, v in best.items():
        print(f"| {k} | {where[k]} | {v:.1f} |")


if __name__ == "__main__":
    main()
