"""A/B of one switch on `Pipeline.step`, the two variants interleaved frame by frame.

    python benchmarks/ab_step.py MODULE[:CLASS] ATTR A B [--repeat 3] [--pipeline default]

Sets ``MODULE.ATTR`` (or ``MODULE.CLASS.ATTR``) to the Python literal A for one
pipeline and to B for a second one, steps both over the same decoded frames
(which one goes first alternates from frame to frame), and prints each one's
CPU ms per frame (thread time, median of the rounds) on the 1920x1440
`wander`, `i` and `ii` sessions. Interleaving makes the comparison hold on a
host whose speed drifts within minutes, where separate runs do not. E.g.

    python benchmarks/ab_step.py scara_view.detectors.contour COARSE_MIN_PIXELS 160000 40000
    python benchmarks/ab_step.py scara_view.detectors.contour:ContourDetector takes_known False True
"""

from __future__ import annotations

import argparse
import ast
import importlib
import time

import numpy as np
from common import simulated_session

from scara_view.pipeline.replay import build_pipelines
from scara_view.pipeline.spec import parse_pipeline
from scara_view.session import Session


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("target", help="MODULE or MODULE:CLASS")
    ap.add_argument("attr")
    ap.add_argument("a", type=ast.literal_eval)
    ap.add_argument("b", type=ast.literal_eval)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--pipeline", default="default")
    args = ap.parse_args()
    mod, _, cls = args.target.partition(":")
    holder = importlib.import_module(mod)
    if cls:
        holder = getattr(holder, cls)
    sessions = {"wander": simulated_session(),
                "i": simulated_session("i", 40, "1920x1440", 3),
                "ii": simulated_session("ii", 40, "1920x1440", 3)}
    original = getattr(holder, args.attr)
    try:
        for name, root in sessions.items():
            s = Session(root)
            frames = list(s.frames())
            times = {0: [], 1: []}
            for _ in range(args.repeat):
                pipes = [build_pipelines(s, [parse_pipeline(args.pipeline)])[0] for _ in (0, 1)]
                spent = [0.0, 0.0]
                for f in frames:
                    for k in ((0, 1) if f.index % 2 else (1, 0)):
                        setattr(holder, args.attr, args.a if k == 0 else args.b)
                        c = time.thread_time()
                        pipes[k].step(f)
                        spent[k] += time.thread_time() - c
                for k in (0, 1):
                    times[k].append(1000 * spent[k] / len(frames))
            a, b = np.median(times[0]), np.median(times[1])
            print(f"{name}: A {a:.2f}  B {b:.2f} ms/frame  (B/A {b / a:.2f})", flush=True)
    finally:
        setattr(holder, args.attr, original)


if __name__ == "__main__":
    main()
