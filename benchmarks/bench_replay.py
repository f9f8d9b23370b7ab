"""Replay speed at 1920x1440: each pipeline with and without logging, beside bare JPEG decoding.

    python benchmarks/bench_replay.py [--session DIR] [--repeat 3]

All numbers come from the same run on the same frames, so the ratio to the
decode rate is what to compare across machines. The decode and every
configuration are measured in turn, `--repeat` rounds, and the best of each is
kept, so that a burst of load from another process hits all of them alike; the
load average is printed before and after (on a shared machine the ratios drop:
the replay needs the second core that bare decoding does not). "Same round"
divides each replay's rate by the decode rate measured just before it: the
median over the rounds, which a slow phase of a shared host (which slows
both) moves less than the best-of figures. The targets:
the default pipeline with its default logging at no less than 0.8x of bare
JPEG decoding (`cv2.imdecode` of the file's bytes), `blob` at 0.5x. The
replay's own decoder (`session.frames.decode`: libjpeg-turbo through
simplejpeg for JPEG frames, the same pixels for less CPU) has its
own row, so a replay's rate can be read against that floor too. The last
column, CPU time per frame summed over the threads, is the work itself and
varies less with the load than the rates do.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import rerun as rr
from common import simulated_session

from scara_view.pipeline.replay import build_pipelines, replay
from scara_view.pipeline.spec import parse_pipeline
from scara_view.rerun_log.frames import ReplayLogger
from scara_view.session import Session
from scara_view.session.frames import decode

PIPELINES = ["default", "paper-kf", "paper-pf", "blob+kalman", "annotations+none"]


def opencv_decode(data: bytes) -> np.ndarray | None:
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)


def replay_decode(data: bytes) -> np.ndarray | None:
    return decode(data, "frame")[0]


def bare_decode(session: Session, decoder=opencv_decode) -> tuple[float, float]:
    """Frames per second of reading + decoding (`cv2.imdecode`, the targets' reference, by
    default), and CPU ms per frame."""
    c0 = time.process_time()
    t0 = time.perf_counter()
    n = 0
    for name in session.files:
        data = (session.root / "frames" / name).read_bytes()
        img = decoder(data)
        assert img is not None
        n += 1
    return n / (time.perf_counter() - t0), 1000 * (time.process_time() - c0) / n


def run(session: Session, text: str, log: bool, tmp: Path) -> tuple[float, float]:
    """Frames per second of a replay, and CPU ms per frame (every thread of the process)."""
    spec = parse_pipeline(text)
    pipes = build_pipelines(session, [spec])
    consumers = []
    rec = None
    if log:
        rec = rr.RecordingStream("scara-view-bench")
        rec.save(tmp / f"{spec.key}.rrd")
        logger = ReplayLogger(rec, session.manifest, [spec.key], camera=session.camera,
                              plane=session.plane)
        logger.log_static()
        consumers.append(logger.log_frame)
    c0 = time.process_time()
    t0 = time.perf_counter()
    replay(session, pipes, consumers=consumers)
    if rec is not None:
        logger.close()
        rec.flush()
    dt = time.perf_counter() - t0
    cpu = 1000 * (time.process_time() - c0) / len(session)
    if rec is not None:
        rec.disconnect()
    return len(session) / dt, cpu


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--session", type=Path, help="a session with camera.yaml and plane.yaml "
                    "(default: a simulated 1920x1440 wander session, cached)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per measurement; the best is kept")
    ap.add_argument("--pipelines", nargs="*", default=PIPELINES)
    a = ap.parse_args()
    session = Session(a.session or simulated_session())
    w, h = session.image_size
    print(f"session {session.root}: {len(session)} frames, {w}x{h}")
    print("load average before: {:.1f} {:.1f} {:.1f}".format(*os.getloadavg()))
    configs = [(text, log) for text in a.pipelines for log in (False, True)]
    best = {c: (0.0, float("inf")) for c in configs}
    ref = own = (0.0, float("inf"))

    def better(old, new):
        return (max(old[0], new[0]), min(old[1], new[1]))

    shares = {c: [] for c in configs}  # each round's rate over that round's decode rate
    with tempfile.TemporaryDirectory() as d:
        for _ in range(a.repeat):
            own = better(own, bare_decode(session, replay_decode))
            this = bare_decode(session)
            ref = better(ref, this)
            for c in configs:
                got = run(session, c[0], c[1], Path(d))
                best[c] = better(best[c], got)
                shares[c].append(got[0] / this[0])
    print("load average after: {:.1f} {:.1f} {:.1f}".format(*os.getloadavg()))
    print("\n| what | frames/s | share of decode rate | same round, median (range) | CPU ms/frame |"
          "\n|---|---|---|---|---|")
    print(f"| bare JPEG decode (`cv2.imdecode`) | {ref[0]:.1f} | 100 % | | {ref[1]:.1f} |")
    print(f"| the replay's own decode (`session.frames.decode`) | {own[0]:.1f} | "
          f"{100 * own[0] / ref[0]:.0f} % | | {own[1]:.1f} |")
    for (text, log), (fps, cpu) in best.items():
        what = f"{text}, {'with' if log else 'no'} logging"
        r = 100 * np.array(shares[(text, log)])
        print(f"| {what} | {fps:.1f} | {100 * fps / ref[0]:.0f} % | {np.median(r):.0f} % "
              f"({r.min():.0f}-{r.max():.0f}) | {cpu:.1f} |", flush=True)


if __name__ == "__main__":
    main()
