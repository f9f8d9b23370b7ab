import numpy as np
import pytest

from scara_view.detectors.base import SearchHint
from scara_view.detectors.hsv_particle import HSVParticleDetector, clusters, systematic_resample
from scara_view.detectors.synthetic import GREEN_BGR, RED_BGR, RED_WRAP_BGR, Sphere, render_frame

from .conftest import as_frame

SIZE = (640, 480)
SOFT = dict(ambient=0.7, specular=0.2)  # evenly lit: the weighted mean is unbiased


def detector(markers, **kw):
    kw.setdefault("diameter_px", (10, 80))
    return HSVParticleDetector(markers, SIZE, **kw)


def hint(uv, r=40.0):
    return SearchHint(np.asarray(uv, float), r)


def test_converges_from_an_offset_start(markers):
    truth = np.array([300.4, 220.7])
    frame = as_frame(render_frame(SIZE, [Sphere(tuple(truth), 18, GREEN_BGR)], **SOFT))
    det = detector(markers, seed=3)
    start = {"elbow": hint(truth + [25, -20])}  # the marker is off the start pixel
    errs = []
    for _ in range(4):
        o = det.detect(frame, start, ["elbow"])["elbow"]
        assert o.found
        errs.append(np.hypot(*(o.uv - truth)))
    assert errs[-1] < 1.5
    assert o.extra["particles"].shape == (500, 2) and o.extra["weights"].shape == (500,)
    good = o.extra["weights"] >= 0.1
    assert np.all(np.hypot(*(o.extra["particles"][good] - truth).T) < 18 + 1)
    assert 12 < o.radius_px < 24
    assert 0 < o.score <= 1


def test_weighted_mean_favours_lit_side_refine_removes_it(markers):
    truth = np.array([300.4, 220.7])
    frame = as_frame(render_frame(SIZE, [Sphere(tuple(truth), 20, GREEN_BGR)], ambient=0.2,
                                  light=(-0.6, 0.0, -0.8)))
    plain = detector(markers).detect(frame, {"elbow": hint(truth)}, ["elbow"])["elbow"]
    refined = detector(markers, refine=True).detect(frame, {"elbow": hint(truth)},
                                                    ["elbow"])["elbow"]
    assert plain.uv[0] - truth[0] < -1.0  # pulled left, towards the light
    assert np.hypot(*(refined.uv - truth)) < 0.3


def test_deterministic_for_a_seed(markers):
    frame = as_frame(render_frame(SIZE, [Sphere((300.0, 220.0), 18, GREEN_BGR)]))
    runs = []
    for seed in (5, 5, 6):
        det = detector(markers, seed=seed)
        o = [det.detect(frame, {"elbow": hint((320, 200))}, ["elbow"])["elbow"] for _ in range(2)]
        runs.append(np.concatenate([o[-1].uv, o[-1].extra["particles"].ravel()]))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])


def test_reset_restarts_the_random_stream(markers):
    frame = as_frame(render_frame(SIZE, [Sphere((300.0, 220.0), 18, GREEN_BGR)]))
    det = detector(markers, seed=1)
    a = det.detect(frame, {"elbow": hint((320, 200))}, ["elbow"])["elbow"].uv
    det.detect(frame, None, ["elbow"])
    det.reset()
    assert det.particles == {}
    b = det.detect(frame, {"elbow": hint((320, 200))}, ["elbow"])["elbow"].uv
    np.testing.assert_array_equal(a, b)


def test_keeps_particles_between_frames_and_follows(markers):
    det = detector(markers, seed=0)
    uv = np.array([200.0, 240.0])
    for k in range(6):
        uv = uv + [8.0, 0.0]  # moves 8 px per frame, no hints after the first
        frame = as_frame(render_frame(SIZE, [Sphere(tuple(uv), 18, GREEN_BGR)], seed=k, **SOFT))
        o = det.detect(frame, {"elbow": hint(uv)} if k == 0 else None, ["elbow"])["elbow"]
        assert o.found
    assert np.hypot(*(o.uv - uv)) < 2.0


def test_acquisition_without_hint_finds_both_green_markers(markers):
    frame = as_frame(render_frame(SIZE, [Sphere((150.0, 240.0), 18, GREEN_BGR),
                                         Sphere((480.0, 200.0), 18, GREEN_BGR),
                                         Sphere((320.0, 100.0), 15, RED_BGR)], **SOFT))
    obs = detector(markers).detect(frame)
    o = obs["elbow"]
    assert o.found and len(o.candidates) == 2
    assert np.all(np.diff(o.candidate_scores) <= 0)
    xs = sorted(o.candidates[:, 0])
    assert abs(xs[0] - 150) < 2 and abs(xs[1] - 480) < 2
    assert obs["tip"].found and np.hypot(*(obs["tip"].uv - (320, 100))) < 2


def test_red_hue_wrap(markers):
    frame = as_frame(render_frame(SIZE, [Sphere((300.0, 220.0), 18, RED_WRAP_BGR)], **SOFT))
    o = detector(markers).detect(frame, {"tip": hint((310, 230))}, ["tip"])["tip"]
    assert o.found and np.hypot(*(o.uv - (300, 220))) < 2


def test_hint_restricts_search(markers):
    frame = as_frame(render_frame(SIZE, [Sphere((150.0, 240.0), 18, GREEN_BGR),
                                         Sphere((480.0, 240.0), 18, GREEN_BGR)], **SOFT))
    o = detector(markers).detect(frame, {"elbow": hint((160, 235))}, ["elbow"])["elbow"]
    assert len(o.candidates) == 1 and abs(o.uv[0] - 150) < 2
    assert np.all(np.abs(o.extra["particles"][o.extra["weights"] > 0, 0] - 160) <= 40 + 1)


def test_no_colour_and_outside_view(markers):
    frame = as_frame(render_frame(SIZE, [Sphere((480.0, 240.0), 18, GREEN_BGR)]))
    det = detector(markers)
    o = det.detect(frame, {"elbow": hint((100, 100))}, ["elbow"])["elbow"]
    assert not o.found and o.reason_code == "no-colour"
    assert o.extra["weights"].max() < 0.1
    o = det.detect(frame, None, ["tip"])["tip"]
    assert not o.found and o.reason_code == "no-colour"
    o = det.detect(frame, {"elbow": hint((-200, 100))}, ["elbow"])["elbow"]
    assert not o.found and o.reason_code == "outside-view"


def test_lost_marker_is_reacquired_by_a_hintless_call(markers):
    det = detector(markers)
    empty = as_frame(render_frame(SIZE, []))
    assert not det.detect(empty, {"elbow": hint((300, 200))}, ["elbow"])["elbow"].found
    frame = as_frame(render_frame(SIZE, [Sphere((100.0, 400.0), 18, GREEN_BGR)], **SOFT))
    o = det.detect(frame, None, ["elbow"])["elbow"]
    assert o.found and np.hypot(*(o.uv - (100, 400))) < 2


def test_systematic_resample_follows_weights():
    rng = np.random.default_rng(0)
    w = np.array([0.0, 0.1, 0.0, 0.3, 0.6])
    idx = systematic_resample(w, rng)
    counts = np.bincount(idx, minlength=5)
    # Systematic resampling draws each index floor or ceil of N w_i times.
    assert counts[0] == counts[2] == 0
    assert counts.sum() == 5 and counts[4] == 3 and counts[3] in (1, 2) and counts[1] in (0, 1)


def test_clusters_split_far_groups():
    pts = np.array([[0, 0], [1, 1], [50, 50], [51, 49], [2, 0]], float)
    w = np.array([0.5, 0.9, 0.2, 0.3, 0.4])
    groups = clusters(pts, w, radius=10)
    assert [sorted(g.tolist()) for g in groups] == [[0, 1, 4], [2, 3]]


def test_options_are_checked(markers):
    with pytest.raises(ValueError, match="n_particles"):
        HSVParticleDetector(markers, SIZE, n_particles=2)
    with pytest.raises(TypeError, match="unknown options"):
        HSVParticleDetector(markers, SIZE, particles=100)


def test_paper_preset_is_one_round_per_frame(markers):
    det = HSVParticleDetector(markers, SIZE, preset="paper")
    assert det.iterations == 1 and not det.refine
    assert HSVParticleDetector(markers, SIZE, preset="paper", iterations=4).iterations == 4
    with pytest.raises(ValueError, match="preset"):
        HSVParticleDetector(markers, SIZE, preset="fast")
