"""Sphere-centre error against field angle through a 165-degree fisheye (docs/accuracy.md).

    python benchmarks/bench_silhouette.py [--size 1920x1440] [--fov 165] [--distance 500]

25 mm spheres are drawn through the lens (`detectors.synthetic.LensSphere`:
each pixel's ray hits the sphere, shaded, 2 grey levels of noise, JPEG 90)
at field angles 0-80 degrees and six azimuths (those in view), and their
centres measured three ways by the contour detector's candidate step:

* ``image circle``: no camera given: a circle fitted to the edge in the image
  (a sphere the lens squeezed is taken for a motion-smeared one there);
* ``before``: what the detector did before the lens-aware fit (commit
  d480fad): a circle through the steepest edge, then the centre of the cone
  through its edge points (`refine_limb` with the camera), and the roundness
  test in the image;
* ``silhouette``: the cone fitted through the lens (`silhouette.fit_sphere_silhouette`),
  roundness on the tangent plane.

Printed: mean and max centre error (px) per field angle, and how many
spheres each method turned away as not round (``min_circularity`` 0.7).
"""

from __future__ import annotations

import argparse

import numpy as np

from scara_view.detectors import candidates, contour
from scara_view.detectors.colour import to_hsv
from scara_view.detectors.synthetic import GREEN_BGR, LensSphere, render_frame
from scara_view.simulate.rig import camera_model

GREEN = np.array([[[40, 70, 45], [85, 255, 255]]], np.uint8)


def measure(img, cam, truth, mode, size):
    w, h = size
    x0, y0 = int(max(0, truth[0] - 70)), int(max(0, truth[1] - 70))
    x1, y1 = int(min(w, truth[0] + 70)), int(min(h, truth[1] + 70))
    hsv = to_hsv(img[y0:y1, x0:x1])
    kw = dict(diameter_px=(8, 140), image=img)
    if mode == "image circle":
        cands, _ = contour.find_candidates(hsv, GREEN, (x0, y0), camera=None, min_circularity=0.3,
                                           **kw)
        strict, _ = contour.find_candidates(hsv, GREEN, (x0, y0), camera=None, min_circularity=0.7,
                                            **kw)
    elif mode == "silhouette":
        cands, _ = contour.find_candidates(hsv, GREEN, (x0, y0), camera=cam, min_circularity=0.3,
                                           **kw)
        strict, _ = contour.find_candidates(hsv, GREEN, (x0, y0), camera=cam, min_circularity=0.7,
                                            **kw)
    else:  # before: image roundness, circle then the cone through its points
        # The steps live in detectors/candidates.py: turn them off where they are looked up.
        saved = candidates.lens_limb, candidates.rough_cone, candidates.motion_smear
        candidates.lens_limb = lambda *a, **k: None
        candidates.rough_cone = lambda *a, **k: None
        candidates.motion_smear = lambda *a, **k: None
        try:
            cands, _ = contour.find_candidates(hsv, GREEN, (x0, y0), camera=cam,
                                               min_circularity=0.3, **kw)
            strict, _ = contour.find_candidates(hsv, GREEN, (x0, y0), camera=cam,
                                                min_circularity=0.7, **kw)
        finally:
            candidates.lens_limb, candidates.rough_cone, candidates.motion_smear = saved
    err = np.hypot(*(cands[0].uv - truth)) if cands else np.nan
    return err, not strict


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="1920x1440")
    ap.add_argument("--fov", type=float, default=165.0)
    ap.add_argument("--distance", type=float, default=500.0, help="sphere distance, mm")
    a = ap.parse_args()
    size = tuple(int(v) for v in a.size.split("x"))
    cam = camera_model("fisheye", size, fov_deg=a.fov)
    modes = ("image circle", "before", "silhouette")
    print(f"| field angle | spheres | {' | '.join(f'{m} mean / max px' for m in modes)} | "
          f"{' | '.join(f'{m} not round' for m in modes)} |")
    print("|---:|---:|" + "---:|" * (2 * len(modes)))
    for field in (0, 20, 40, 50, 60, 65, 70, 75, 80):
        errs = {m: [] for m in modes}
        rejected = {m: 0 for m in modes}
        n = 0
        for k, phi in enumerate(np.linspace(0, 2 * np.pi, 6, endpoint=False)):
            t = np.radians(field)
            d = np.array([np.sin(t) * np.cos(phi), np.sin(t) * np.sin(phi), np.cos(t)])
            s = LensSphere(tuple(d * a.distance), 12.5, GREEN_BGR)
            truth = s.truth_uv(cam)
            if not (np.isfinite(truth).all() and cam.in_view(truth, margin=30)[0]):
                continue
            img = render_frame(size, camera=cam, lens_spheres=[s], seed=k, noise=2.0,
                               jpeg_quality=90)
            n += 1
            for m in modes:
                e, rej = measure(img, cam, truth, m, size)
                errs[m].append(e)
                rejected[m] += int(rej)
            if field == 0:
                break
        if not n:
            continue
        cells = [f"{np.nanmean(errs[m]):.2f} / {np.nanmax(errs[m]):.2f}" for m in modes]
        print(f"| {field} | {n} | {' | '.join(cells)} | "
              f"{' | '.join(str(rejected[m]) for m in modes)} |", flush=True)


if __name__ == "__main__":
    main()
