"""Markers merged with things of their colour: the tip in front of tomatoes, the elbow on leaves.

    python benchmarks/merged.py                        # render (cached), replay, print
    python benchmarks/merged.py --sessions tomatoes-165 --seeds 21 22 --pipelines default

Sessions (1920x1440, rendered once into $SCARA_VIEW_BENCH_CACHE, default
~/.cache/scara-view-bench, replayed with the true calibration):

* ``tomatoes-165``: a 165-degree fisheye, wander over joint 1 +-125 and joint 2
  +-140 degrees, 72 frames, ``--distractors`` and ``--touching tip`` (tomatoes
  where the tip's image touches them, behind it and in front of it);
* ``leaves-165``: the same with ``--touching elbow`` (leaves);
* ``tomatoes-92``: the rig's own lens, joint 1 within +-50 and joint 2 within
  +-60 degrees (all in view), 72 frames, ``--distractors --touching tip``.

Per session and pipeline it prints: the share of frames measured among those
where the truth has every marker in view; for the touching marker, in the
frames where the truth has it in view and touching a thing of its colour
(``touching_<marker>``), how many were measured, how far from the truth
(mean and largest), and how many were turned away as ``merged`` or for
another reason; and the markers measured falsely anywhere in the session
(more than 3 radii from the truth, or measured where the truth has their centre
outside the image or nothing of them seen). A marker measured in the image
while under half of it is seen (the truth's ``visible`` cut, at 50 %; behind a
tomato, say) is counted apart, with its share seen and its error. The
evaluation reads only the replay's estimates and the truth, so it also runs
against an older checkout on the sessions this script rendered
(``PYTHONPATH=old/toolkit python benchmarks/merged.py``).
"""

from __future__ import annotations

import argparse
import csv
import os
from pathlib import Path

import numpy as np

from scara_view.pipeline.replay import build_pipelines, replay
from scara_view.pipeline.spec import parse_pipeline
from scara_view.session import Session

CACHE = Path(os.environ.get("SCARA_VIEW_BENCH_CACHE", Path.home() / ".cache" / "scara-view-bench"))
MARKERS = ("base", "elbow", "tip")
SESSIONS = {
    "tomatoes-165": (dict(experiment="wander", n_frames=72, fov_deg=165.0,
                          joint_range_deg=(125, 140), distractors=True, touching=("tip",)), "tip"),
    "leaves-165": (dict(experiment="wander", n_frames=72, fov_deg=165.0,
                        joint_range_deg=(125, 140), distractors=True, touching=("elbow",)),
                   "elbow"),
    "tomatoes-92": (dict(experiment="wander", n_frames=72, joint_range_deg=(50, 60),
                         distractors=True, touching=("tip",)), "tip"),
}


def rendered(name: str, seed: int) -> Path:
    """The session, rendered once with its true calibration (needs this checkout's simulator)."""
    out = CACHE / f"merged-{name}-{seed}"
    if not (out / "session.toml").is_file():
        from scara_view.simulate import write_session

        write_session(out, size=(1920, 1440), seed=seed, calibration="truth", n_intrinsics=0,
                      force=True, progress=print, **SESSIONS[name][0])
    return out


def evaluate(root: Path, pipelines) -> list[dict]:
    """Replay `root` through `pipelines` and score each against ``truth/frames.csv``."""
    with open(root / "truth" / "frames.csv", newline="") as fh:
        truth = {int(r["frame"]): r for r in csv.DictReader(fh)}
    rows = {p.spec.name: [] for p in pipelines}

    def consume(frame, estimates, enc):
        for est in estimates:
            rows[est.pipeline].append((frame.index, est.status, {
                m: (me.status, me.uv.copy(), me.reason) for m, me in est.markers.items()}))

    s = Session(root)
    replay(s, pipelines, consumers=[consume])
    out = []
    for name, per_frame in rows.items():
        out.append({"pipeline": name, **score(per_frame, truth, s.manifest.markers, s.image_size)})
    return out


def score(per_frame, truth, markers, size) -> dict:
    role = {m.role: m.name for m in markers}
    all_in = measured_all = 0
    false, hidden = [], []
    touch = {r: {"n": 0, "measured": 0, "merged": 0, "other": 0, "err": []} for r in MARKERS}
    for k, status, obs in per_frame:
        tr = truth[k]
        vis = {r: tr[f"visible_{r}"] == "1" for r in MARKERS}
        if all(vis.values()):
            all_in += 1
            measured_all += status == "measured"
        for r in MARKERS:
            st, uv, reason = obs[role[r]]
            t_uv = np.array([float(tr[f"u_{r}"] or "nan"), float(tr[f"v_{r}"] or "nan")])
            radius = float(tr[f"radius_px_{r}"] or "nan")
            err = float(np.hypot(*(uv - t_uv))) if st == "measured" else np.nan
            if st == "measured" and r != "base":
                seen = float(tr[f"fraction_{r}"] or 0.0)
                if not err <= 3 * radius or not seen > 0 or not in_image(t_uv, size):
                    false.append(f"{r}@{k}")
                elif not vis[r]:  # in the image, but under half of it seen (the truth's cut)
                    hidden.append(f"{r}@{k}: {100 * seen:.0f} % seen, {err:.2f} px")
            if vis[r] and tr.get(f"touching_{r}") == "1":
                t = touch[r]
                t["n"] += 1
                if st == "measured":
                    t["measured"] += 1
                    t["err"].append(err)
                elif reason.split(":")[0] == "merged" or ": merged" in reason:
                    t["merged"] += 1
                else:
                    t["other"] += 1
    return {"all_in": all_in, "measured_all": measured_all, "false": false, "hidden": hidden,
            "touch": touch}


def in_image(uv, size) -> bool:
    """Whether pixel `uv` lies in an image of `size` ``(w, h)``."""
    return bool(0 <= uv[0] < size[0] and 0 <= uv[1] < size[1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sessions", nargs="*", default=list(SESSIONS))
    ap.add_argument("--seeds", nargs="*", type=int, default=[21, 22, 23])
    ap.add_argument("--pipelines", nargs="*", default=["default", "contour+joints"])
    a = ap.parse_args()
    specs = [parse_pipeline(p) for p in a.pipelines]
    print("| session | seed | pipeline | measured, all in view | touching frames | measured | "
          "error mean / max px | merged | other | measured falsely | measured, mostly hidden |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name in a.sessions:
        marker = SESSIONS[name][1]
        for seed in a.seeds:
            root = rendered(name, seed)
            s = Session(root)
            for res in evaluate(root, build_pipelines(s, specs)):
                t = res["touch"][marker]
                e = np.array(t["err"])
                err = f"{e.mean():.2f} / {e.max():.2f}" if e.size else "-"
                share = 100.0 * res["measured_all"] / max(res["all_in"], 1)
                print(f"| {name} | {seed} | {res['pipeline']} | {res['measured_all']}/"
                      f"{res['all_in']} ({share:.1f} %) | {t['n']} | {t['measured']} | {err} | "
                      f"{t['merged']} | {t['other']} | {len(res['false'])}"
                      + (f" ({', '.join(res['false'][:6])})" if res["false"] else "") + " | "
                      + (f"{len(res['hidden'])} ({'; '.join(res['hidden'][:4])})"
                         if res["hidden"] else "0") + " |", flush=True)


if __name__ == "__main__":
    main()
