"""How well the encoders' clock offset comes back, by encoder rate, jitter and sign of the shift.

    python benchmarks/encoder_offsets.py [--seeds 5 6 7 8] [--size 960x720]
    python benchmarks/encoder_offsets.py --interpolation SESSION   # a rendered session

Each seed's `wander` session is rendered once (cached, 40 frames, true
calibration) and replayed once by the default pipeline; its encoders are then
rewritten (`simulate.rewrite_encoders`: the same motion, other offsets, rates
and jitter) and the offsets estimated from the same vision angles. Printed:
the largest and the rms clock error per encoder rate, and the scatter of the
estimate over noise draws against its stated uncertainty (on arrays).

``--interpolation SESSION`` compares, on a simulated session, the encoders read
linearly (as the session format does), read through `EncoderCurve` (the
estimate's smoothing spline) and the truth, against the default pipeline.
"""

from __future__ import annotations

import argparse
import csv
import shutil
import tempfile
from pathlib import Path

import numpy as np
from common import simulated_session

from scara_view.evaluation.encoder_alignment import (
    Alignment,
    EncoderCurve,
    aligned_encoder,
    estimate_alignment,
)
from scara_view.evaluation.errors import joint_errors_deg
from scara_view.pipeline.replay import build_pipelines, replay
from scara_view.pipeline.spec import parse_pipeline
from scara_view.session import Session
from scara_view.session.encoders import read_encoders
from scara_view.simulate import rewrite_encoders
from scara_view.simulate.trajectories import Motion, encoder_samples, experiment_poses, frame_times

RATES = (20.0, 5.0, 2.0, 1.0)
SHIFTS = (0.15, -0.15)
JITTERS = (0.0, 0.3)  # of a sample interval


def vision_of(session: Path):
    s = Session(session)
    res = replay(s, build_pipelines(s, [parse_pipeline("default")]))
    a = res.traces[0].arrays()
    return a["t"], a["joints"], np.asarray(a["joint_status"]) == "measured"


def sweep(seeds, size):
    errors: dict[float, list[float]] = {r: [] for r in RATES}
    ratios: dict[float, list[float]] = {r: [] for r in RATES}
    refused = {r: 0 for r in RATES}
    for seed in seeds:
        src = simulated_session("wander", 40, size, seed=seed)
        t, q, m = vision_of(src)
        with tempfile.TemporaryDirectory() as tmp:
            work = Path(tmp) / "s"
            shutil.copytree(src, work, ignore=shutil.ignore_patterns("frames"))
            for hz in RATES:
                for shift in SHIFTS:
                    for jit in JITTERS:
                        rewrite_encoders(work, offset_deg=(2.0, -1.5), time_shift_s=shift,
                                         hz=hz, jitter_s=jit / hz, seed=seed)
                        enc = read_encoders(work / "encoders.csv", (2000, 2000))
                        a = estimate_alignment(t, q, m, EncoderCurve(enc.t, enc.joints))
                        if a.time_estimated:
                            errors[hz].append(a.time_offset_s - shift)
                            ratios[hz].append(abs(a.time_offset_s - shift) / a.time_sigma_s)
                        else:
                            refused[hz] += 1
        print(f"seed {seed} done", flush=True)
    print("| encoder rate | estimates | largest clock error | rms | largest error / stated +- "
          "| not estimated |")
    print("|---|---|---|---|---|---|")
    for hz in RATES:
        e = np.abs(errors[hz])
        print(f"| {hz:g} Hz | {len(e)} | {1000 * e.max():.1f} ms | "
              f"{1000 * np.sqrt(np.mean(e ** 2)):.1f} ms | {max(ratios[hz]):.1f} | {refused[hz]} |")


def honesty(draws=40):
    """Scatter of the clock estimate over noise draws, against the stated uncertainty."""
    print("| motion seed | scatter of 40 estimates | mean stated +- | mean error |")
    print("|---|---|---|---|")
    for seed in (1, 3, 7):
        t = frame_times(40, 0.5, np.random.default_rng([seed, 2]))
        motion = Motion(t, experiment_poses("wander", 40, np.random.default_rng([seed, 1])))
        te, counts = encoder_samples(motion, offset_rad=np.radians([2.0, -1.5]), time_shift_s=0.15)
        curve = EncoderCurve(te, counts * 2 * np.pi / 2000)
        est, sig = [], []
        for k in range(draws):
            noise = np.radians(np.random.default_rng([seed, k]).normal(0.0, 0.05, (40, 2)))
            a = estimate_alignment(t, motion.at(t) + noise, np.ones((40, 2), bool), curve)
            est.append(a.time_offset_s)
            sig.append(a.time_sigma_s)
        print(f"| {seed} | {1000 * np.std(est, ddof=1):.2f} ms | {1000 * np.mean(sig):.2f} ms | "
              f"{1000 * (np.mean(est) - 0.15):+.2f} ms |")


def interpolation(session: Path):
    s = Session(session)
    t, q, m = vision_of(session)
    with open(session / "truth" / "frames.csv", newline="") as fh:
        truth = np.array([[float(r["joint1"]), float(r["joint2"])] for r in csv.DictReader(fh)])
    off, tau = s.encoder_offsets
    print(f"{session}: encoder offsets read from session.toml: {np.degrees(off)} deg, {tau} s")
    enc = s.encoders
    true = Alignment(off, tau)
    for name, at in (("linear (the session format)", enc.at),
                     ("EncoderCurve", EncoderCurve(enc.t, enc.joints).at)):
        e = aligned_encoder(at, t, true)
        vs_truth = np.nanmean(np.abs(np.degrees(e - truth)), axis=0)
        err = np.nanmean(np.abs(np.where(m, joint_errors_deg(q, e), np.nan)), axis=0)
        print(f"  {name}: encoders off the truth by {vs_truth.round(3)} deg; "
              f"vision MAE against them {err.round(3)}")
    err = np.nanmean(np.abs(np.where(m, joint_errors_deg(q, truth), np.nan)), axis=0)
    print(f"  vision MAE against the truth {err.round(3)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", nargs="*", type=int, default=[5, 6, 7, 8])
    ap.add_argument("--size", default="960x720")
    ap.add_argument("--interpolation", type=Path, metavar="SESSION",
                    help="a simulated session whose session.toml declares its true offsets")
    a = ap.parse_args()
    if a.interpolation is not None:
        interpolation(a.interpolation)
        return
    sweep(a.seeds, a.size)
    honesty()


if __name__ == "__main__":
    main()
