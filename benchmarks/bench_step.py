"""CPU time of `Pipeline.step` alone, per frame: the detector and tracker without decoding or logging.

    python benchmarks/bench_step.py [--session DIR] [--repeat 5] [--pipelines blob+kalman default]
                                    [--frames 40] [--profile N]

The session's frames are decoded once, beforehand; then each pipeline, built
afresh, steps through all of them, the pipelines taking turns for `--repeat`
rounds so that a burst of load from another process hits them alike. The
figure is the process's CPU time (`time.process_time`, which counts OpenCV's
worker threads too) per frame: the best and the median round. On a shared
machine it varies much less than a replay's rate. The replay decodes on a
reader thread, so on two cores it keeps the decode's rate while the step
plus the rest of the replay fit in about one core's time at that rate
(`bench_replay.py` measures the whole).
"""

from __future__ import annotations

import argparse
import cProfile
import itertools
import os
import pstats
import time
from pathlib import Path

import numpy as np
from common import simulated_session

from scara_view.pipeline.replay import build_pipelines
from scara_view.pipeline.spec import parse_pipeline
from scara_view.session import Session


def step_cpu(session: Session, frames: list, text: str, profile: cProfile.Profile | None = None
             ) -> float:
    """CPU ms per frame of one pass of a fresh pipeline over `frames` (under `profile`, if given)."""
    pipe = build_pipelines(session, [parse_pipeline(text)])[0]
    c0 = time.process_time()
    if profile is not None:
        profile.enable()
    for frame in frames:
        pipe.step(frame)
    if profile is not None:
        profile.disable()
    return 1000 * (time.process_time() - c0) / len(frames)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--session", type=Path, help="a session with camera.yaml and plane.yaml "
                    "(default: the simulated 1920x1440 wander session, cached)")
    ap.add_argument("--repeat", type=int, default=5, help="rounds; best and median are shown")
    ap.add_argument("--pipelines", nargs="*", default=["blob+kalman", "default"])
    ap.add_argument("--profile", type=int, default=0, metavar="N",
                    help="after the rounds, one more pass of each pipeline under cProfile: "
                         "its N most expensive calls (cumulative time)")
    ap.add_argument("--frames", type=int, default=40,
                    help="the first N frames (held decoded in memory: 8 MB each at 1920x1440)")
    a = ap.parse_args()
    session = Session(a.session or simulated_session())
    frames = list(itertools.islice(session.frames(), a.frames))
    w, h = session.image_size
    print(f"session {session.root}: {len(frames)} frames, {w}x{h}")
    print("load average before: {:.1f} {:.1f} {:.1f}".format(*os.getloadavg()))
    times: dict[str, list[float]] = {p: [] for p in a.pipelines}
    for _ in range(a.repeat):
        for p in a.pipelines:
            times[p].append(step_cpu(session, frames, p))
    print("load average after: {:.1f} {:.1f} {:.1f}".format(*os.getloadavg()))
    print("\n| pipeline | step CPU ms/frame, best | median |\n|---|---|---|")
    for p, t in times.items():
        print(f"| {p} | {min(t):.1f} | {np.median(t):.1f} |")
    for p in a.pipelines if a.profile else []:
        prof = cProfile.Profile()
        step_cpu(session, frames, p, prof)
        print(f"\n{p}, under cProfile ({len(frames)} frames):")
        pstats.Stats(prof).sort_stats("cumulative").print_stats(a.profile)


if __name__ == "__main__":
    main()
