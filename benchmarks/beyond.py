"""The measurements of issue 10 (jumps and blur, the 165-degree lens, a plane 10 mm off).

    python benchmarks/beyond.py                       # render (cached), calibrate, replay, print
    python benchmarks/beyond.py --sessions jumps wide --pipelines default contour+joints
    python benchmarks/beyond.py --sessions jumps --pipelines default --smooth   # the offline pass

Sessions (1920x1440, rendered once into $SCARA_VIEW_BENCH_CACHE, default
~/.cache/scara-view-bench, then calibrated from their own photos):

* ``jumps``: wander, 90 frames, joint 1 within +-50 and joint 2 within +-60
  degrees (in view), jumps up to 15 degrees, 120 ms exposure (blur), distractors;
* ``hard``: the same with jumps up to 20 degrees, joint 2 within +-75, 250 ms;
* ``wide``: a 165-degree fisheye, wander over joint 1 +-125 and joint 2 +-140
  (the tip reaches the image edges), 80 frames;
* ``plane``: experiment iii, 40 frames, the plane target 10 mm below the
  markers but the manifest saying 0 mm: the calibrated plane is 10 mm off.
  Replayed as calibrated, then after ``calibrate --refine-plane --force``.

``--smooth`` replays as ``scara-view report --smooth`` does (the offline
pass after the forward one: RTS smoothing and short gaps filled;
``--max-fill`` as there). Besides `report`'s tables it prints, per session and pipeline, the share of
frames measured among those where the truth has every marker in view.
The evaluation uses only what `report` uses, so it also runs against an
older checkout (``PYTHONPATH=old/toolkit python benchmarks/beyond.py
--no-refine``) on the sessions this script rendered.
"""

from __future__ import annotations

import argparse
import csv
import os
import shutil
from pathlib import Path

import numpy as np
from common import calibrated_copy

from scara_view.evaluation.report import format_report, report_rows
from scara_view.pipeline.replay import build_pipelines, replay
from scara_view.pipeline.spec import parse_pipeline
from scara_view.session import Session

CACHE = Path(os.environ.get("SCARA_VIEW_BENCH_CACHE", Path.home() / ".cache" / "scara-view-bench"))
SESSIONS = {
    "jumps": dict(experiment="wander", n_frames=90, joint_range_deg=(50, 60), exposure_ms=120,
                  distractors=True, seed=11),
    "hard": dict(experiment="wander", n_frames=90, joint_range_deg=(55, 75), max_jump_deg=20,
                 exposure_ms=250, distractors=True, seed=13),
    "wide": dict(experiment="wander", n_frames=80, fov_deg=165.0, joint_range_deg=(125, 140),
                 seed=12),
    "plane": dict(experiment="iii", n_frames=40, plane_offset_mm=10.0, seed=14),
}


def rendered(name: str) -> Path:
    """The session, rendered once (needs the simulator options of this checkout)."""
    out = CACHE / f"beyond-{name}"
    if not (out / "session.toml").is_file():
        from scara_view.simulate import write_session

        write_session(out, size=(1920, 1440), force=True, progress=print, **SESSIONS[name])
        if name == "plane":  # the manifest forgets the target's 10 mm
            toml = out / "session.toml"
            toml.write_text(toml.read_text().replace("marker_plane_offset_mm = 10.0",
                                                     "marker_plane_offset_mm = 0.0"))
    return out


def in_view_coverage(result, root: Path) -> list[str]:
    with open(root / "truth" / "frames.csv", newline="") as fh:
        truth = {int(r["frame"]): r for r in csv.DictReader(fh)}
    lines = []
    for tr in result.traces:
        a = tr.arrays()
        vis = np.array([all(truth[f][f"visible_{m}"] == "1" for m in ("base", "elbow", "tip"))
                        for f in a["frame"]])
        meas = a["status"] == "measured"
        lines.append(f"  {tr.name}: measured in {int((meas & vis).sum())} of {int(vis.sum())} "
                     f"frames with every marker in view ({100 * (meas & vis).sum() / vis.sum():.1f} %)")
    return lines


def replayed(s: Session, specs, smooth: bool, max_fill: int | None):
    """The session replayed through `specs`, with the offline pass when asked (as `report` runs
    it: `smoothing.OfflinePasses`)."""
    pipes = build_pipelines(s, specs)
    if not smooth and max_fill is None:
        return replay(s, pipes)
    from scara_view.smoothing import OfflineOptions, OfflinePasses

    opts = OfflineOptions(smooth=smooth) if max_fill is None else OfflineOptions(smooth, max_fill)
    return replay(s, pipes, finish=OfflinePasses(opts, len(pipes), s.manifest.link_lengths_mm))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sessions", nargs="*", default=list(SESSIONS))
    ap.add_argument("--pipelines", nargs="*", default=["contour+kalman", "contour+joints"])
    ap.add_argument("--no-refine", action="store_true", help="skip --refine-plane (older checkouts)")
    ap.add_argument("--format", default="markdown")
    ap.add_argument("--smooth", action="store_true", help="the offline pass's smoothed angles (--smooth)")
    ap.add_argument("--max-fill", type=int, default=None,
                    help="fill gaps of at most this many frames (default: report's, with --smooth)")
    a = ap.parse_args()
    specs = [parse_pipeline(p) for p in a.pipelines]
    rows, notes = [], []
    for name in a.sessions:
        src = rendered(name)
        root = calibrated_copy(src)
        s = Session(root)
        res = replayed(s, specs, a.smooth, a.max_fill)
        rows += report_rows(res, label=name)
        notes += [f"{name}:"] + in_view_coverage(res, src)
        if name == "plane" and not a.no_refine:
            from scara_view.jobs.refine_plane import (
                format_refinement,
                refine_session_plane,
                write_refined_plane,
            )

            ref = root.parent / f"{root.name}-refined"
            if ref.exists():
                shutil.rmtree(ref)
            shutil.copytree(root, ref)
            run = refine_session_plane(Session(ref))
            write_refined_plane(run, force=True)
            notes += format_refinement(run)
            s2 = Session(ref)
            res2 = replayed(s2, specs, a.smooth, a.max_fill)
            rows += report_rows(res2, label="plane, refined")
            notes += ["plane, refined:"] + in_view_coverage(res2, src)
        print(f"done {name}", flush=True)
    print(format_report(rows, a.format))
    print("\n".join(notes))


if __name__ == "__main__":
    main()
