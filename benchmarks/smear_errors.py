"""Where the joint errors of a blurred session come from: each marker's pixel against the truth.

    python benchmarks/smear_errors.py                          # jumps, contour+kalman
    python benchmarks/smear_errors.py --sessions jumps hard --pipelines default contour+joints
    python benchmarks/smear_errors.py --csv /tmp/jumps.csv     # every measurement, one row
    python benchmarks/smear_errors.py --sessions --root SIMULATED_SESSION --exposure-ms 33
    PYTHONPATH=/tmp/old/toolkit python benchmarks/smear_errors.py --no-spy   # an older checkout

The sessions are `beyond.py`'s (rendered once into $SCARA_VIEW_BENCH_CACHE,
calibrated from their own photos; render them with `beyond.py` first). Each
pipeline is replayed once with the contour detector's centre step spied on
(`candidates.smeared_centre`, `candidates.lens_limb`): for every blob it
measured, the smear model's share, the smear its edge's ramps show
(`smear.ramp_smear`), its outline's axis ratio and edge softness (the
older test), and both models' centres (the disc's, `limb.refine_limb`, and
the smear's, `smear.refine_blurred` with the ramps' smear, or the
outline's moments' where the ramps cannot tell), whichever the detector
used. Each marker's measurement (the association's choice,
before the tracker) is then matched to the blob it came from, and set
against the truth (`truth/frames.csv`: the projection of the sphere's centre
at mid-exposure) and against the true smear: the marker's pixels at the
start and end of the exposure, from the truth's joint angles and times
(the simulator's `Motion`: a PCHIP through them) through the true lens and
plane.

Printed:

* the joint errors against the truth and against the encoders (what
  `report` shows; the encoders' own error against the truth is the floor of
  those: 2000 counts a turn is 0.18 degree a count): the pipeline's output,
  the angles from the measured pixels, and from the true pixels through the
  session's calibration (the calibration's share);
* per marker and smear length: the pixel error of the measurement, along
  and across the smear, and what each model would have given;
* the frames with the largest joint-2 errors, each marker's error, smear and
  model;
* each marker's share of the joint errors (its measured pixel with the
  others' true ones).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from beyond import SESSIONS, rendered  # noqa: E402
from common import calibrated_copy  # noqa: E402

from scara_view.detectors import candidates, smear  # noqa: E402
from scara_view.detectors.limb import refine_limb  # noqa: E402
from scara_view.geometry.kinematics import forward_kinematics, joint_angles  # noqa: E402
from scara_view.pipeline.replay import build_pipelines, replay  # noqa: E402
from scara_view.pipeline.spec import parse_pipeline  # noqa: E402
from scara_view.session import Session  # noqa: E402
from scara_view.session.calibration_files import read_camera, read_plane  # noqa: E402
from scara_view.simulate.trajectories import Motion  # noqa: E402

MARKERS = ("base", "elbow", "tip")
LENGTH_BINS = (0.0, 2.0, 5.0, 9.0, np.inf)


def truth_table(src: Path, exposure_ms: float) -> dict:
    """Per frame: true joints, pixels and each marker's smear (start and end pixels)."""
    with open(src / "truth" / "frames.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    t = np.array([float(r["t"]) for r in rows])
    q = np.array([[float(r["joint1"]), float(r["joint2"])] for r in rows])
    cam = read_camera(src / "truth" / "camera.yaml")
    plane = read_plane(src / "truth" / "plane.yaml")
    L = Session(src).manifest.link_lengths_mm
    rates = Motion(t, q).rate(t)
    half = 0.5 * exposure_ms / 1000.0

    def pixels(qq):
        e, p = forward_kinematics(qq[:, 0], qq[:, 1], L)
        xy = np.stack([np.zeros_like(e), e, p], axis=1)  # (n, 3 markers, 2)
        return plane.world_to_pixel(cam, xy)

    start, end, mid = pixels(q - rates * half), pixels(q + rates * half), pixels(q)
    def num(x):
        return float(x) if x not in ("", None) else np.nan

    uv = np.array([[[num(r[f"u_{m}"]), num(r[f"v_{m}"])] for m in MARKERS] for r in rows])
    vis = np.array([[r[f"visible_{m}"] == "1" for m in MARKERS] for r in rows])
    # The truth's pixels are the lens's own projection; ours go through the written yaml files.
    check = np.nanmax(np.abs(mid - uv)[vis])
    return dict(frames=np.array([int(r["frame"]) for r in rows]), t=t, q=q, uv=uv, visible=vis,
                start=start, end=end, check_px=float(check),
                radius=np.array([[num(r[f"radius_px_{m}"]) for m in MARKERS] for r in rows]))


class Spy:
    """Records every blob the contour detector gave a centre: its models and their centres."""

    def __init__(self):
        self.calls: list[dict] = []
        self._orig = (candidates.smeared_centre, candidates.lens_limb)

    def __enter__(self):
        orig_centre, orig_lens = self._orig

        def centre(image, outline, uv, radius, camera=None, **kw):
            out = orig_centre(image, outline, uv, radius, camera=camera, **kw)
            m = smear._smear_moments(outline)
            rec = dict(uv=np.asarray(out[0], float), r=float(out[1]), share=out[2], model="centre",
                       ratio=np.nan, q=np.nan, length=np.nan, angle=np.nan, r_moments=np.nan,
                       ramp_length=np.nan,
                       disc=np.asarray(refine_limb(image, uv, radius, camera=camera)[0], float),
                       blur=np.full(2, np.nan))
            if m is not None:
                seen = smear.ramp_smear(image, m[1], m[2])
                length, angle = seen if seen is not None else m[3:]
                rec.update(ratio=m[0], r_moments=m[2], length=m[3], angle=m[4],
                           ramp_length=np.nan if seen is None else seen[0],
                           q=smear.edge_softness(image, *m[1:]),
                           blur=np.asarray(smear.refine_blurred(image, m[1], m[2], length, angle,
                                                                camera=camera)[0], float))
            self.calls.append(rec)
            return out

        def lens(image, camera, axis, half_angle):
            fit = orig_lens(image, camera, axis, half_angle)
            if fit is not None:
                self.calls.append(dict(uv=np.asarray(fit["uv"], float), r=fit["radius_px"],
                                       share=np.nan, model="lens"))
            return fit

        candidates.smeared_centre, candidates.lens_limb = centre, lens
        return self

    def __exit__(self, *exc):
        candidates.smeared_centre, candidates.lens_limb = self._orig

    def take(self) -> list[dict]:
        out, self.calls = self.calls, []
        return out


def model_name(rec) -> str:
    if rec is None:
        return "other"
    if rec["model"] == "lens":
        return "lens"
    w = rec["share"]
    return "disc" if w <= 0 else "smear" if w >= 1 else "blend"


def run(src: Path, spec, truth, spied: bool = True, calibrate: bool = True) -> list[dict]:
    """Replay one pipeline with the spy (or without: an older checkout's detector, whose centre
    step is not `smeared_centre`); one row per frame and marker."""
    root = calibrated_copy(src) if calibrate else src
    s = Session(root)
    (pipe,) = build_pipelines(s, [spec])
    cam, plane = s.camera, s.plane
    rows = []
    spy = Spy() if spied else None

    def consume(frame, estimates, enc):
        calls = spy.take() if spy is not None else []
        est = estimates[0]
        k = frame.index
        base_w = pipe._base_world()
        for j, m in enumerate(MARKERS):
            me = est.markers.get(m)
            obs = None if me is None else me.observation
            found = obs is not None and obs.found
            uv = np.asarray(obs.uv, float) if found else np.full(2, np.nan)
            rec = None
            if found:
                d = [np.hypot(*(c["uv"] - uv)) for c in calls]
                if d and min(d) < 1e-6:
                    rec = calls[int(np.argmin(d))]
            a, b = truth["start"][k, j], truth["end"][k, j]
            sm = b - a
            length = float(np.hypot(*sm))
            e = uv - truth["uv"][k, j]
            along = (np.array([sm[0], sm[1]]) / length) if length > 1e-9 else np.array([1.0, 0.0])
            row = dict(frame=k, marker=m, visible=bool(truth["visible"][k, j]), found=found,
                       status=None if me is None else me.status, smear_px=length,
                       err_px=float(np.hypot(*e)), err_along=float(e @ along),
                       err_across=float(e[0] * -along[1] + e[1] * along[0]),
                       model=model_name(rec), radius_true=float(truth["radius"][k, j]),
                       uv=uv, post=np.asarray(me.uv, float) if me is not None else np.full(2, np.nan))
            if rec is not None and rec["model"] == "centre":
                row.update(share=rec["share"], ratio=rec["ratio"], softness=rec["q"],
                           length_moments=rec["length"], length_ramps=rec["ramp_length"],
                           radius=rec["r"],
                           radius_moments=rec["r_moments"],
                           err_disc=float(np.hypot(*(rec["disc"] - truth["uv"][k, j]))),
                           err_smear=float(np.hypot(*(rec["blur"] - truth["uv"][k, j]))))
            rows.append(row)
        # Joint angles from the measured pixels and from the true ones, through this calibration.
        def angles(uvs):
            w = [base_w] + [plane.pixel_to_world(cam, u) for u in uvs]
            return np.array(joint_angles(*w))

        meas = [r["uv"] for r in rows[-2:]]
        tru = [truth["uv"][k, 1], truth["uv"][k, 2]]
        post = [r["post"] for r in rows[-2:]]
        rows[-1].update(
            j_out=np.array([est.joint1, est.joint2]), j_meas=angles(meas), j_post=angles(post),
            j_calib=angles(tru), j_elbow=angles([meas[0], tru[1]]), j_tip=angles([tru[0], meas[1]]),
            status_j=est.joint_status, enc=np.asarray(enc, float))

    if spy is None:
        replay(s, [pipe], consumers=[consume])
    else:
        with spy:
            replay(s, [pipe], consumers=[consume])
    return rows


def _deg(x):
    return np.degrees(np.abs((np.asarray(x) + np.pi) % (2 * np.pi) - np.pi))


def _summary(x, centre, digits: int) -> str:
    """``centre / p95 / max`` of the finite values of `x`, or "-"."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if not x.size:
        return "-"
    return f"{centre(x):.{digits}f} / {np.percentile(x, 95):.{digits}f} / {x.max():.2f}"


def stats(err_deg) -> str:
    """Angle errors (degrees): mean / p95 / max."""
    return _summary(err_deg, np.mean, 3)


def pstats(x) -> str:
    """Pixel errors: median / p95 / max."""
    return _summary(x, np.median, 2)


def print_report(name, spec, truth, rows, top: int):
    print(f"\n## {name}, {spec.name}  (truth pixels through the true yaml files: "
          f"{truth['check_px']:.3f} px off the simulator's)\n")
    last = [r for r in rows if r["marker"] == "tip"]
    both = np.array([r["status_j"][1] == "measured" for r in last])
    q = truth["q"][[r["frame"] for r in last]]
    enc = np.array([r["enc"] for r in last])
    print("Joint errors, MAE / p95 / max (deg), over the frames joint 2 was measured "
          f"({int(both.sum())} of {len(last)}):\n")
    print("| angles | j1 vs truth | j2 vs truth | j1 vs encoders | j2 vs encoders |")
    print("|---|---|---|---|---|")
    for label, key in [("pipeline output", "j_out"), ("tracker posterior pixels", "j_post"),
                       ("measured pixels", "j_meas"), ("true pixels, this calibration", "j_calib"),
                       ("measured elbow, true tip", "j_elbow"), ("true elbow, measured tip", "j_tip")]:
        a = np.array([r[key] for r in last])[both]
        cells = [stats(_deg(a[:, i] - q[both, i])) for i in range(2)]
        cells += [stats(_deg(a[:, i] - enc[both, i])) for i in range(2)]
        print(f"| {label} | " + " | ".join(cells) + " |")
    cells = [stats(_deg(enc[both, i] - q[both, i])) for i in range(2)]
    print(f"| the encoders themselves | {cells[0]} | {cells[1]} | - | - |")

    print("\nPixel error of each marker's measurement against its smear, median / p95 / max px "
          "(models: disc = limb fit, smear = mid-exposure fit, blend = between the bands; "
          "'disc model'/'smear model': what each would have given on the same blobs):\n")
    print("| marker | smear px | n | disc / blend / smear / lens / other | error | along smear "
          "| across | disc model | smear model |")
    print("|---|---|---:|---|---|---|---|---|---|")
    for m in ("elbow", "tip"):
        mr = [r for r in rows if r["marker"] == m and r["found"] and r["visible"]]
        for lo, hi in zip(LENGTH_BINS[:-1], LENGTH_BINS[1:], strict=True):
            b = [r for r in mr if lo <= r["smear_px"] < hi]
            if not b:
                continue
            counts = "/".join(str(sum(r["model"] == k for r in b))
                              for k in ("disc", "blend", "smear", "lens", "other"))
            print(f"| {m} | {lo:g}-{hi:g} | {len(b)} | {counts} | "
                  f"{pstats([r['err_px'] for r in b])} | "
                  f"{pstats(np.abs([r['err_along'] for r in b]))} | "
                  f"{pstats(np.abs([r['err_across'] for r in b]))} | "
                  f"{pstats([r.get('err_disc', np.nan) for r in b])} | "
                  f"{pstats([r.get('err_smear', np.nan) for r in b])} |")

    print(f"\nThe {top} frames with the largest joint-2 error (measured pixels, vs truth):\n")
    print("| frame | j2 err | j1 err | marker | smear px | ramps px | model | share | axis ratio "
          "| softness | error px | along | across | disc model | smear model |")
    print("|---:|---:|---:|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    j2 = np.array([_deg(r["j_meas"][1] - truth["q"][r["frame"], 1]) for r in last])
    j1 = np.array([_deg(r["j_meas"][0] - truth["q"][r["frame"], 0]) for r in last])
    for i in np.argsort(-np.where(np.isfinite(j2), j2, -1))[:top]:
        k = last[i]["frame"]
        for r in rows:
            if r["frame"] != k or r["marker"] == "base":
                continue

            def f(key, fmt=".2f", r=r):
                v = r.get(key, np.nan)
                return "-" if v is None or not np.isfinite(v) else format(v, fmt)

            print(f"| {k} | {j2[i]:.3f} | {j1[i]:.3f} | {r['marker']} | {r['smear_px']:.1f} | "
                  f"{f('length_ramps', '.1f')} | {r['model']} | {f('share')} | "
                  f"{f('ratio', '.3f')} | {f('softness')} | "
                  f"{r['err_px']:.2f} | {r['err_along']:+.2f} | {r['err_across']:+.2f} | "
                  f"{f('err_disc')} | {f('err_smear')} |")


def write_csv(path: Path, all_rows):
    keys = ["session", "pipeline", "frame", "marker", "visible", "found", "status", "smear_px",
            "err_px", "err_along", "err_across", "model", "share", "ratio", "softness",
            "length_moments", "length_ramps", "radius", "radius_moments", "radius_true",
            "err_disc", "err_smear"]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for r in all_rows:
            w.writerow([r.get(k, "") if not isinstance(r.get(k), float) else f"{r[k]:.4f}"
                        for k in keys])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sessions", nargs="*", default=["jumps"])
    ap.add_argument("--pipelines", nargs="*", default=["default"])
    ap.add_argument("--top", type=int, default=10, help="frames listed with the largest errors")
    ap.add_argument("--csv", type=Path, help="write every measurement here")
    ap.add_argument("--root", type=Path, nargs="*", default=[],
                    help="also these simulated session folders, replayed with their own calibration")
    ap.add_argument("--exposure-ms", type=float, default=50.0, help="the --root sessions' exposure")
    ap.add_argument("--no-spy", action="store_true",
                    help="pixel errors only, no models (an older checkout: PYTHONPATH=old/toolkit)")
    a = ap.parse_args()
    all_rows = []
    for name in a.sessions:
        src = rendered(name)
        truth = truth_table(src, float(SESSIONS[name].get("exposure_ms", 50.0)))
        for p in a.pipelines:
            spec = parse_pipeline(p)
            rows = run(src, spec, truth, spied=not a.no_spy)
            print_report(name, spec, truth, rows, a.top)
            all_rows += [dict(r, session=name, pipeline=spec.name) for r in rows]
    for root in a.root:
        truth = truth_table(root, a.exposure_ms)
        for p in a.pipelines:
            spec = parse_pipeline(p)
            rows = run(root, spec, truth, spied=not a.no_spy, calibrate=False)
            print_report(root.name, spec, truth, rows, a.top)
            all_rows += [dict(r, session=root.name, pipeline=spec.name) for r in rows]
    if a.csv:
        write_csv(a.csv, all_rows)


if __name__ == "__main__":
    main()
