"""A/B of two checkouts on the replay benchmark, their processes taking turns.

    python benchmarks/ab_replay.py A_TOOLKIT B_TOOLKIT [--rounds 6] [--per-process 3]
                                   [--session DIR] [--pipeline default] [--no-log]

A_TOOLKIT and B_TOOLKIT are folders that hold a ``scara_view`` package (the
``toolkit/`` of two checkouts, e.g. one made with ``git worktree add /tmp/base
main``). Each round starts one process per checkout, in alternating order;
a process replays the session once to warm up (its threads' arenas, Rerun),
then `--per-process` times measures bare JPEG decoding and right after it a
replay with default logging (or none). The share of each replay's rate in the
decode rate measured just before it is `bench_replay.py`'s "same round"
figure. A host whose speed drifts within minutes moves both checkouts alike,
so their medians compare where separate runs of `bench_replay.py` do not.
E.g., a change against main:

    git worktree add /tmp/base main
    python benchmarks/ab_replay.py /tmp/base/toolkit toolkit --rounds 6
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def child(session_dir: Path, pipeline: str, log: bool, times: int) -> None:
    """In the checkout's process: one warm-up replay, then `times` (decode, replay) pairs;
    prints ``share,cpu`` pairs."""
    sys.path.insert(0, str(HERE))
    from bench_replay import bare_decode, run

    from scara_view.session import Session

    session = Session(session_dir)
    out = []
    with tempfile.TemporaryDirectory() as d:
        run(session, pipeline, log, Path(d))
        for _ in range(times):
            decode_fps, _ = bare_decode(session)
            fps, cpu = run(session, pipeline, log, Path(d))
            out.append(f"{fps / decode_fps:.4f},{cpu:.3f}")
    print(" ".join(out))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", type=Path, help="folder holding checkout A's scara_view package")
    ap.add_argument("b", type=Path, help="folder holding checkout B's scara_view package")
    ap.add_argument("--rounds", type=int, default=6, help="processes per checkout")
    ap.add_argument("--per-process", type=int, default=3, help="measured replays per process")
    ap.add_argument("--session", type=Path, help="default: the simulated 1920x1440 wander session")
    ap.add_argument("--pipeline", default="default")
    ap.add_argument("--no-log", action="store_true", help="replay without logging")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        child(a.session, a.pipeline, not a.no_log, a.per_process)
        return
    for tree in (a.a, a.b):
        if not (tree / "scara_view" / "__init__.py").is_file():
            ap.error(f"{tree} holds no scara_view package")
    if a.session is None:
        sys.path.insert(0, str(HERE))
        from common import simulated_session
        a.session = simulated_session()
    trees = {"A": a.a.resolve(), "B": a.b.resolve()}
    got: dict[str, list[tuple[float, float]]] = {k: [] for k in trees}
    print(f"session {a.session}; {a.pipeline}, {'no' if a.no_log else 'default'} logging")
    print("load average before: {:.1f} {:.1f} {:.1f}".format(*os.getloadavg()), flush=True)
    for r in range(a.rounds):
        for k in (list(trees) if r % 2 == 0 else list(trees)[::-1]):
            cmd = [sys.executable, __file__, str(trees["A"]), str(trees["B"]), "--child",
                   "--session", str(a.session), "--pipeline", a.pipeline,
                   "--per-process", str(a.per_process)] + (["--no-log"] if a.no_log else [])
            env = {**os.environ, "PYTHONPATH": str(trees[k])}
            done = subprocess.run(cmd, env=env, capture_output=True, text=True)
            if done.returncode:
                sys.exit(f"checkout {k} ({trees[k]}) failed:\n{done.stderr[-3000:]}")
            got[k] += [tuple(map(float, x.split(","))) for x in done.stdout.split()]
    print("load average after: {:.1f} {:.1f} {:.1f}".format(*os.getloadavg()))
    print("\n| checkout | share of decode rate, median (p25-p75) | replays | CPU ms/frame, median |"
          "\n|---|---|---|---|")
    for k, rows in got.items():
        v = np.array(rows)
        s = 100 * v[:, 0]
        print(f"| {k}: {trees[k]} | {np.median(s):.0f} % ({np.percentile(s, 25):.0f}-"
              f"{np.percentile(s, 75):.0f}) | {len(v)} | {np.median(v[:, 1]):.1f} |")


if __name__ == "__main__":
    main()
