"""Page faults and time per frame of a replay without logging, with and without the heap kept.

    python benchmarks/bench_faults.py [--session DIR] [--repeat 3] [--no-keep-heap]

A replay decodes frames on its reader thread and frees them on the main
thread; `pipeline.heap.keep_freed_frames` makes glibc reuse that memory. With
``--no-keep-heap`` the replay runs with glibc's defaults (run it in a process
of its own: the setting lasts for the process). Prints, per round, the minor
page faults a frame (``ru_minflt``) and the wall and CPU ms a frame.
"""

from __future__ import annotations

import argparse
import resource
import time
from pathlib import Path

from common import simulated_session

from scara_view.pipeline import replay as replay_mod
from scara_view.pipeline.replay import build_pipelines, replay
from scara_view.pipeline.spec import parse_pipeline
from scara_view.session import Session


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--session", type=Path)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-keep-heap", action="store_true", help="glibc's default thresholds")
    a = ap.parse_args()
    if a.no_keep_heap:
        replay_mod.keep_freed_frames = lambda *args, **kw: False
    s = Session(a.session or simulated_session())
    print("| round | faults/frame | wall ms/frame | CPU ms/frame |\n|---|---|---|---|")
    for r in range(a.repeat):
        pipes = build_pipelines(s, [parse_pipeline("default")])
        f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        t0, c0 = time.perf_counter(), time.process_time()
        replay(s, pipes)
        n = len(s)
        print(f"| {r + 1} | {(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0) / n:.0f} | "
              f"{1000 * (time.perf_counter() - t0) / n:.1f} | "
              f"{1000 * (time.process_time() - c0) / n:.1f} |", flush=True)


if __name__ == "__main__":
    main()
