"""Markers touching things of their colour, on the simulator: measured near the truth, or merged.

The oracle is the session's ``truth/frames.csv``: per frame each marker's true
pixel, radius, whether it is visible and whether it touches a distractor of its
colour (``touching_<marker>``).
"""

import csv

import numpy as np
import pytest

from scara_view.pipeline.replay import build_pipelines, replay
from scara_view.pipeline.spec import parse_pipeline
from scara_view.session import Session

simulate = pytest.importorskip("scara_view.simulate")

ROLES = ("base", "elbow", "tip")


def outcomes(root, marker, pipeline="default"):
    """Per frame: the truth row and the pipeline's (status, uv, reason) of every marker."""
    with open(root / "truth" / "frames.csv", newline="") as fh:
        truth = {int(r["frame"]): r for r in csv.DictReader(fh)}
    got = []

    def consume(frame, estimates, enc):
        est = estimates[0]
        got.append((truth[frame.index], est.status,
                    {m: (me.status, me.uv.copy(), me.reason) for m, me in est.markers.items()}))

    s = Session(root)
    replay(s, build_pipelines(s, [parse_pipeline(pipeline)]), consumers=[consume])
    return got


def in_image(tr, m, size):
    u, v = float(tr[f"u_{m}"] or "nan"), float(tr[f"v_{m}"] or "nan")
    return 0 <= u < size[0] and 0 <= v < size[1]


def check(got, marker, bound_px, size):
    """Every touching frame measured within `bound_px` or merged; nothing measured falsely."""
    touching = measured = merged = 0
    for tr, _, obs in got:
        for m in ("elbow", "tip"):
            st, uv, reason = obs[m]
            t = np.array([float(tr[f"u_{m}"] or "nan"), float(tr[f"v_{m}"] or "nan")])
            err = np.hypot(*(uv - t))
            if st == "measured":  # never where the marker is not (the test: 3 radii)
                assert in_image(tr, m, size) and err <= 3 * float(tr[f"radius_px_{m}"]), \
                    (tr["frame"], m, err, reason)
            if m != marker or tr[f"visible_{m}"] != "1" or tr[f"touching_{m}"] != "1":
                continue
            touching += 1
            if st == "measured":
                measured += 1
                assert err < bound_px, (tr["frame"], m, err)
            else:
                merged += reason.split(":")[0] == "merged"
    return touching, measured, merged


@pytest.fixture(scope="module")
def wide_tomatoes(tmp_path_factory):
    return simulate.write_session(
        tmp_path_factory.mktemp("merged") / "wide", experiment="wander", n_frames=24,
        size=(960, 720), seed=1, fov_deg=165.0, joint_range_deg=(125, 140), distractors=True,
        touching=("tip",), calibration="truth", n_intrinsics=0)


@pytest.fixture(scope="module")
def leaves(tmp_path_factory):
    return simulate.write_session(
        tmp_path_factory.mktemp("merged") / "leaves", experiment="wander", n_frames=24,
        size=(960, 720), seed=6, joint_range_deg=(50, 60), distractors=True,
        touching=("elbow",), calibration="truth", n_intrinsics=0)


def test_a_tip_touching_tomatoes_through_a_165_degree_lens(wide_tomatoes):
    # Seeds 1-3 of this session (960x720, the tip 4.7-5.2 px in radius): the largest error of
    # a tip measured while touching a tomato was 0.8 px; the bound is 2 px. A merged blob's
    # centre lies 5-40 px from the tip.
    got = outcomes(wide_tomatoes, "tip")
    touching, measured, merged = check(got, "tip", 2.0, (960, 720))
    assert touching >= 8
    assert measured >= 0.75 * touching
    all_in = [st for tr, st, _ in got if all(tr[f"visible_{m}"] == "1" for m in ROLES)]
    assert np.mean([st == "measured" for st in all_in]) >= 0.85


def test_an_elbow_touching_leaves(leaves):
    # Seeds 5-7 (the elbow 6.7-11.7 px in radius, dark links behind it): the largest error of an
    # elbow measured while touching a leaf was 3.1 px; the bound is 4.5 px.
    touching, measured, merged = check(outcomes(leaves, "elbow"), "elbow", 4.5, (960, 720))
    assert touching >= 4
    assert measured + merged >= 0.8 * touching


def test_the_pipeline_gives_its_detector_the_markers_sizes_anywhere(wide_tomatoes):
    # A whole-frame search has no window to carry the size (`SearchHint.marker_radius_px`):
    # the detector asks `marker_radii`, what the pipeline keeps of a candidate at a pixel.
    from scara_view.detectors.sizes import UNSURE_FACTOR, expected_radius

    s = Session(wide_tomatoes)
    p = build_pipelines(s, [parse_pipeline("default")])[0]
    uv = np.array([480.0, 300.0])
    exp = expected_radius(p._spec["tip"], uv, p.camera, p.plane)
    # Before the tip's own scale is learnt: the calibration's size within a factor of 2.
    unsure = p.detector.marker_radii("tip", uv)
    assert unsure == pytest.approx((exp / UNSURE_FACTOR, exp * UNSURE_FACTOR))
    replay(s, [p])
    scale = p._size_scale["tip"].value
    assert scale is not None and 0.8 < scale < 1.25
    lo, hi = p.detector.marker_radii("tip", uv)
    assert lo < exp * scale < hi and hi - lo < 0.75 * (unsure[1] - unsure[0])  # narrower
    # The sizes change across the image: a tip near the camera (the image's bottom edge, where
    # the plane passes below the lens) looks five times as large.
    near = p.detector.marker_radii("tip", np.array([480.0, 700.0]))
    assert near is not None and near[0] > 2 * hi
    # The pipeline keeps exactly what these bounds say (`sizes.drop_misfits`).
    from scara_view.detectors.base import MarkerObservation
    from scara_view.detectors.sizes import drop_misfits

    radii = np.array([lo - 0.01, lo + 0.01, hi - 0.01, hi + 0.01])
    obs = MarkerObservation("tip", True, uv.copy(), 1.0, candidates=np.tile(uv, (4, 1)),
                            candidate_scores=np.ones(4), radius_px=float(radii[0]),
                            extra={"candidate_radii": radii})
    kept = drop_misfits(obs, p._spec["tip"], p.camera, p.plane, scale)
    np.testing.assert_allclose(kept.extra["candidate_radii"], radii[1:3])
