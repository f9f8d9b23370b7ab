"""Accuracy of the pipelines on simulated experiments i, ii, iii and wander at 1920x1440.

    python benchmarks/accuracy.py [--frames 40] [--size 1920x1440] [--distractors]

Each session is rendered by the simulator (cached), calibrated by
`calibrate_session` from its own photos (not the truth), then replayed by
the default pipeline and the paper's two presets; the table is `report`'s.
The numbers in docs/accuracy.md come from this script.
"""

from __future__ import annotations

import argparse

from common import calibrated_copy, simulated_session

from scara_view.evaluation.report import format_report, report_rows
from scara_view.pipeline.replay import build_pipelines, replay
from scara_view.pipeline.spec import parse_pipeline
from scara_view.session import Session

PIPELINES = ["default", "paper-kf", "paper-pf"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--size", default="1920x1440")
    ap.add_argument("--experiments", nargs="*", default=["i", "ii", "iii", "wander"])
    ap.add_argument("--pipelines", nargs="*", default=PIPELINES)
    ap.add_argument("--format", default="markdown")
    a = ap.parse_args()
    rows = []
    specs = [parse_pipeline(p) for p in a.pipelines]
    for exp in a.experiments:
        src = simulated_session(exp, a.frames, a.size, seed=3)
        s = Session(calibrated_copy(src, "calibrated"))
        result = replay(s, build_pipelines(s, specs))
        rows += report_rows(result, label=f"{exp} ({a.size})")
        print(f"done {exp}", flush=True)
    print(format_report(rows, a.format))


if __name__ == "__main__":
    main()
