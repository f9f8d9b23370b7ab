"""Sweep speed-up: the same 8 runs with --jobs 1 and --jobs 2 (and more if asked).

    python benchmarks/bench_sweep.py [--session DIR] [--jobs 1 2] [--repeat 2]

Each run replays the session through ``contour+kalman`` at another ``tol_mm``
(8 grid values), without images, exactly as ``scara-view sweep`` does. Times
include starting the worker processes. The target (2 cores): ``--jobs 2`` in at
most 0.6x the time of ``--jobs 1``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from scara_view.jobs import resolve_specs
from scara_view.sweep import LocalEngine, Results, parse_grid, plan_runs, sweep

DEMO = Path(__file__).resolve().parents[1] / "sessions" / "demo"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--session", type=Path, default=DEMO)
    ap.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    runs = plan_runs([args.session], resolve_specs(["contour+kalman"]),
                     [parse_grid("tol_mm=20,25,30,35,40,45,50,55")])
    assert len(runs) == 8
    best = {}
    for _ in range(args.repeat):
        for jobs in args.jobs:
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                sweep(runs, LocalEngine(jobs), Results(tmp))
                dt = time.perf_counter() - t0
            best[jobs] = min(best.get(jobs, float("inf")), dt)
            print(f"--jobs {jobs}: {dt:6.1f} s")
    base = best[args.jobs[0]]
    print(f"\n{len(runs)} runs of {args.session.name}, best of {args.repeat}:")
    for jobs, dt in best.items():
        print(f"  --jobs {jobs}: {dt:6.1f} s  ({dt / base:.2f}x the time of --jobs {args.jobs[0]})")


if __name__ == "__main__":
    main()
