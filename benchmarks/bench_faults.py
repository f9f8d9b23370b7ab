"""Page faults, kernel time and time per frame of a replay, with and without the heap kept.

    python benchmarks/bench_faults.py [--session DIR] [--repeat 3] [--no-keep-heap] [--log]

A replay decodes frames on its reader thread and frees them on the main
thread; `pipeline.heap.keep_freed_frames` makes glibc reuse that memory. With
``--no-keep-heap`` the replay runs with glibc's defaults (run it in a process
of its own: the setting lasts for the process); with ``--log`` it logs as
``scara-view replay --save`` does (default logging, to a temporary .rrd).
Prints, per round, the minor page faults a frame (``ru_minflt``), the
kernel's CPU ms a frame (``ru_stime``), and the wall and CPU ms a frame.
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import rerun as rr
from common import simulated_session

from scara_view.pipeline import replay as replay_mod
from scara_view.pipeline.replay import build_pipelines, replay
from scara_view.pipeline.spec import parse_pipeline
from scara_view.rerun_log.frames import ReplayLogger
from scara_view.session import Session


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--session", type=Path)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-keep-heap", action="store_true", help="glibc's default thresholds")
    ap.add_argument("--log", action="store_true", help="with default logging to a .rrd")
    a = ap.parse_args()
    if a.no_keep_heap:
        replay_mod.keep_freed_frames = lambda *args, **kw: False
    s = Session(a.session or simulated_session())
    print("| round | faults/frame | kernel CPU ms/frame | wall ms/frame | CPU ms/frame |\n"
          "|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(a.repeat):
            spec = parse_pipeline("default")
            pipes = build_pipelines(s, [spec])
            consumers, rec = [], None
            if a.log:
                rec = rr.RecordingStream("scara-view-bench")
                rec.save(Path(tmp) / f"r{r}.rrd")
                logger = ReplayLogger(rec, s.manifest, [spec.key], camera=s.camera, plane=s.plane)
                logger.log_static()
                consumers.append(logger.log_frame)
            u0 = resource.getrusage(resource.RUSAGE_SELF)
            t0, c0 = time.perf_counter(), time.process_time()
            replay(s, pipes, consumers=consumers)
            if rec is not None:
                logger.close()
                rec.flush()
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            u1 = resource.getrusage(resource.RUSAGE_SELF)
            if rec is not None:
                rec.disconnect()
            n = len(s)
            print(f"| {r + 1} | {(u1.ru_minflt - u0.ru_minflt) / n:.0f} | "
                  f"{1000 * (u1.ru_stime - u0.ru_stime) / n:.1f} | {1000 * wall / n:.1f} | "
                  f"{1000 * cpu / n:.1f} |", flush=True)


if __name__ == "__main__":
    main()
