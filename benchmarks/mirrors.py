"""What the mirror-image test of the contour detector drops on replayed sessions.

    python benchmarks/mirrors.py sessions/demo ~/.cache/scara-view-bench/merged-tomatoes-165-21 ...

Each session is replayed with the default pipeline; every candidate the test
(`detectors.reflection.mirror_images`, through `candidates.drop_mirror_images`)
takes away is printed with its frame, pixel and radius, then the count per
session. On the rig's sessions nothing should go: the markers never sit on
their own image (docs/accuracy.md, "A ball's mirror image").
"""

from __future__ import annotations

import argparse

import numpy as np

from scara_view.detectors import contour
from scara_view.pipeline.replay import build_pipelines, replay
from scara_view.pipeline.spec import parse_pipeline
from scara_view.session import Session


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sessions", nargs="+")
    ap.add_argument("--pipeline", default="default")
    a = ap.parse_args()
    drop = contour.drop_mirror_images
    state = {"frame": 0, "dropped": []}

    def counting(image, cands):
        kept = drop(image, cands)
        for c in cands:
            if not any(c is k for k in kept):
                state["dropped"].append((state["frame"], np.round(c.uv, 1).tolist(),
                                         round(float(c.radius), 1)))
        return kept

    contour.drop_mirror_images = counting  # the detector calls it by this module's name
    for root in a.sessions:
        state["dropped"] = []
        s = Session(root)

        def consume(frame, estimates, enc):
            state["frame"] = frame.index + 1

        replay(s, build_pipelines(s, [parse_pipeline(a.pipeline)]), consumers=[consume])
        for frame, uv, r in state["dropped"]:
            print(f"  {root}: frame {frame}: dropped a candidate at {uv}, radius {r} px")
        print(f"{root}: {len(state['dropped'])} candidate(s) dropped as mirror images", flush=True)


if __name__ == "__main__":
    main()
