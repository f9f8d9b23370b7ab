"""Per-call cost of each detector at 1920x1440: whole frame vs search windows, beside JPEG decoding.

    python benchmarks/bench_detectors.py [--repeat 20] [--size 1920x1440]

Frames come from the simulator (three markers, fisheye). "window" calls give
every marker a hint of radius 0.03 * width (the pipeline's smallest search
window) a few pixels off the truth; "full" calls give none. Each number is the
median over `repeat` calls of one `detect` for all three markers. Compare them
with the decode time printed first: the replay target is detection + tracking
+ logging no dearer than decoding.
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from scara_view import simulate
from scara_view.detectors.base import SearchHint
from scara_view.detectors.blob import BlobDetector
from scara_view.detectors.contour import ContourDetector
from scara_view.detectors.hsv_particle import HSVParticleDetector
from scara_view.session.frames import Frame
from scara_view.session.manifest import MarkerSpec


def median_ms(fn, repeat):
    fn()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(ts))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--size", default="1920x1440")
    args = ap.parse_args()
    size = tuple(int(x) for x in args.size.split("x"))
    scene = simulate.Scene(size=size, seed=3)
    hsv = simulate.HSV_RANGES
    markers = [MarkerSpec("base", "base", 25.0, hsv["green"]),
               MarkerSpec("elbow", "elbow", 25.0, hsv["green"]),
               MarkerSpec("tip", "tip", 25.0, hsv["red"])]
    img, truth = scene.render_frame((0.4, -0.8))
    ok, jpg = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 90])
    frame = Frame(0, "f.jpg", 0.0, cv2.imdecode(jpg, cv2.IMREAD_COLOR))
    rng = np.random.default_rng(0)
    r = 0.03 * max(size)
    hints = {m.name: SearchHint(np.array([truth[f"u_{m.name}"], truth[f"v_{m.name}"]])
                                + rng.normal(0, 5, 2), r) for m in markers}
    print(f"{size[0]}x{size[1]}, median of {args.repeat} calls, all three markers per call")
    print(f"  JPEG decode (q90)            {median_ms(lambda: cv2.imdecode(jpg, 1), args.repeat):7.2f} ms")
    dets = {
        "contour": ContourDetector(markers, size, scene.camera),
        "contour centre=centroid": ContourDetector(markers, size, scene.camera,
                                                   centre="centroid", grow=None),
        "hsv-particle": HSVParticleDetector(markers, size, scene.camera),
        "hsv-particle iterations=1": HSVParticleDetector(markers, size, scene.camera,
                                                         iterations=1),
        "hsv-particle refine": HSVParticleDetector(markers, size, scene.camera, refine=True),
        "blob log": BlobDetector(markers, size, scene.camera, method="log"),
        "blob dog": BlobDetector(markers, size, scene.camera, method="dog"),
        "blob doh": BlobDetector(markers, size, scene.camera, method="doh"),
    }
    for name, det in dets.items():
        win = median_ms(lambda d=det: d.detect(frame, hints), args.repeat)
        if isinstance(det, HSVParticleDetector):
            # Full-frame calls re-acquire from a coarse search only when lost: force it.
            def full(d=det):
                d.reset()
                return d.detect(frame)
        else:
            def full(d=det):
                return d.detect(frame)
        print(f"  {name:28s} window {win:7.2f} ms   full {median_ms(full, args.repeat):7.2f} ms")


if __name__ == "__main__":
    main()
