"""Each thread's CPU, kernel time and page faults a frame, replays with and without logging in turn.

    python benchmarks/bench_threads.py [--session DIR] [--repeat 3]

Linux only: it reads ``/proc/self/task/*/stat`` (user and kernel ticks, minor
faults) every 20 ms during each replay, so that threads which end with the
replay (the undistorted view's worker, Rerun's file writer) are counted too.
Threads are named by role: ``reader`` (`pipeline.replay.READERS`), ``main``,
``view worker`` (`rerun_log.undistorted.UndistortedView`); others by their
kernel name (``file_writer`` and ``ChunkBatcher::c`` are Rerun's, ``python``
OpenCV's and OpenBLAS's workers). Where a logged replay's kernel time and
faults sit in one thread, that thread's memory comes fresh from the kernel
each frame (docs/performance.md).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path

from bench_replay import run as timed_replay
from common import simulated_session

from scara_view.session import Session

TICK = os.sysconf("SC_CLK_TCK")
ROLES = {"MainThread": "main", "scara-view-frames": "reader"}


def _threads() -> dict[int, tuple[str, float, float, int]]:
    """Thread id -> (kernel name, user s, kernel s, minor faults)."""
    out = {}
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/comm") as f:
                comm = f.read().strip()
            with open(f"/proc/self/task/{tid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:  # ended meanwhile
            continue
        out[int(tid)] = (comm, int(fields[11]) / TICK, int(fields[12]) / TICK, int(fields[7]))
    return out


def _role(name: str | None, comm: str) -> str:
    if name is None:
        return comm
    if name.startswith("scara-view-undistort"):
        return "view worker"
    return ROLES.get(name, comm)


def run(session: Session, log: bool, tmp: Path) -> tuple[float, dict[str, list[float]]]:
    """Wall ms a frame and, per role, [CPU ms, kernel ms, faults] a frame of one replay
    (`bench_replay.run`'s, the recording's set-up included)."""
    names: dict[int, str] = {}
    before, seen = _threads(), {}
    stop = threading.Event()

    def watch():
        while not stop.is_set():
            names.update({t.native_id: t.name for t in threading.enumerate()})
            seen.update(_threads())
            time.sleep(0.02)

    watcher = threading.Thread(target=watch, name="watcher")
    watcher.start()
    fps, _ = timed_replay(session, "default", log, tmp)
    stop.set()
    watcher.join()
    seen.update(_threads())
    n = len(session)
    per = defaultdict(lambda: [0.0, 0.0, 0.0])
    for tid, (comm, user, kernel, faults) in seen.items():
        role = _role(names.get(tid), comm)
        if role == "watcher":
            continue
        _, u0, k0, f0 = before.get(tid, (comm, 0.0, 0.0, 0))
        got = per[role]
        got[0] += 1000 * (user - u0 + kernel - k0) / n
        got[1] += 1000 * (kernel - k0) / n
        got[2] += (faults - f0) / n
    return 1000 / fps, dict(per)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--session", type=Path)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    session = Session(a.session or simulated_session())
    print(f"session {session.root}: {len(session)} frames\n")
    print("| round | logging | wall ms/frame | thread: CPU ms (kernel ms, faults) a frame |\n"
          "|---|---|---|---|")
    with tempfile.TemporaryDirectory() as d:
        for r in range(a.repeat):
            for log in (False, True):
                wall, per = run(session, log, Path(d))
                parts = ", ".join(f"{k} {v[0]:.1f} ({v[1]:.1f}, {v[2]:.0f})" for k, v in
                                  sorted(per.items(), key=lambda kv: -kv[1][0]) if v[0] > 0.05)
                print(f"| {r + 1} | {'yes' if log else 'no'} | {wall:.1f} | {parts} |", flush=True)


if __name__ == "__main__":
    main()
