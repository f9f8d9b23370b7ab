"""The Kalman tracker: the paper's filter by hand, and the cv model on synthetic sweeps."""

import numpy as np
import pytest

from scara_view.detectors.base import MarkerObservation
from scara_view.geometry.kinematics import forward_kinematics
from scara_view.trackers import JUMP_TOO_LARGE, MEASURED, PREDICTED, CoastTracker, KalmanTracker
from trackers.tracker_synth import observations, run, sweep, to_px

SIGMA = 0.5   # measurement noise of the synthetic detector, px


def found(uv, name="tip"):
    return {name: MarkerObservation(name, True, uv=np.asarray(uv, dtype=float), score=1.0)}


def tip_px(joint1_deg, joint2_deg=20.0):
    return to_px(forward_kinematics(np.deg2rad(joint1_deg), np.deg2rad(joint2_deg))[1])


# -- paper ----------------------------------------------------------------------------

def test_paper_one_step_matches_the_equations():
    z0, z1 = np.array([400.0, 300.0]), np.array([412.0, 297.0])
    tr = KalmanTracker(["tip"], preset="paper")
    tr.predict(0.0)
    tr.update(found(z0))
    prior = tr.predict(7.3)["tip"]             # dt plays no part in the paper's filter
    post = tr.update(found(z1))["tip"]
    # by hand: A = I4, H = [I2 0], Q = 0.1 I4, R = 0.1 I2, x0 = [z0, 0, 0], P0 = 0.1 I4
    A, Q, R = np.eye(4), 0.1 * np.eye(4), 0.1 * np.eye(2)
    H = np.hstack([np.eye(2), np.zeros((2, 2))])
    x, P = np.r_[z0, 0.0, 0.0], 0.1 * np.eye(4)
    x, P = A @ x, A @ P @ A.T + Q
    assert np.allclose(prior.uv, x[:2]) and np.allclose(prior.cov, P[:2, :2])
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    x = x + K @ (z1 - H @ x)
    P = (np.eye(4) - K @ H) @ P
    assert np.allclose(post.uv, x[:2]) and np.allclose(post.cov, P[:2, :2])
    assert post.status == MEASURED


def test_paper_steady_state_is_the_documented_moving_average():
    # Riccati fixed point p- = p + q, p = (1 - K) p-, K = p- / (p- + r) with q = r = 0.1
    q = r = 0.1
    p_prior = (q + np.sqrt(q * q + 4 * q * r)) / 2
    K = p_prior / (p_prior + r)
    tr = KalmanTracker(["tip"], preset="paper")
    step = 10.0
    for k in range(60):                        # a marker moving `step` px per frame
        tr.predict(float(k))
        post = tr.update(found([step * k, 0.0]))["tip"]
    assert tr.filter_of("tip").kf.K[0, 0] == pytest.approx(K)
    assert step * 59 - post.uv[0] == pytest.approx(step * (1 - K) / K)   # it trails
    held = tr.predict(60.0)["tip"]             # and holds still when not measured
    assert np.allclose(held.uv, post.uv)


def test_paper_has_no_gate_by_default_and_accepts_overrides():
    tr = KalmanTracker(["tip"], preset="paper", q=2.0, r=3.0)
    assert tr.gate is None
    tr.predict(0.0)
    tr.update(found([0.0, 0.0]))
    f = tr.filter_of("tip").kf
    assert np.allclose(f.Q, 2.0 * np.eye(4)) and np.allclose(f.R, 3.0 * np.eye(2))
    tr.predict(1.0)
    assert tr.update(found([300.0, 0.0]))["tip"].status == MEASURED


# -- cv: accuracy when measured ---------------------------------------------------------

@pytest.mark.parametrize("deg_per_frame", [2.0, 5.0, 15.0])
def test_cv_measured_error_no_worse_than_measurement_and_no_lag(deg_per_frame):
    t, _, tip, _ = sweep(80, deg_per_frame)
    z, obs = observations(tip, SIGMA, np.random.default_rng(11))
    _, posts = run(KalmanTracker(["tip"]), t, obs)
    assert all(p["tip"].status == MEASURED for p in posts)
    est = np.array([p["tip"].uv for p in posts])
    err, raw = (est - tip)[3:], (z - tip)[3:]
    rms, rms_raw = np.sqrt(np.mean(err ** 2)), np.sqrt(np.mean(raw ** 2))
    assert rms <= 1.01 * rms_raw                           # within 1 % of the measurement's own
    assert rms <= SIGMA * 1.1
    # lag: the error along the direction of motion has no bias
    d = np.diff(tip, axis=0)[2:]
    moving = np.linalg.norm(d, axis=1) > 1.0
    along = np.sum(err[moving] * d[moving], axis=1) / np.linalg.norm(d[moving], axis=1)
    assert abs(along.mean()) < 3 * SIGMA / np.sqrt(moving.sum())


def test_cv_static_marker_is_smoother_than_its_measurements():
    n = 80
    truth = np.tile([700.0, 500.0], (n, 1))
    z, obs = observations(truth, SIGMA, np.random.default_rng(5))
    _, posts = run(KalmanTracker(["tip"]), np.arange(n, dtype=float), obs)
    est = np.array([p["tip"].uv for p in posts])[10:]
    rms = np.sqrt(np.mean((est - truth[10:]) ** 2))
    assert rms < np.sqrt(np.mean((z[10:] - truth[10:]) ** 2))
    assert rms < 1.0                                       # sub-pixel


def test_cv_irregular_dt_coasts_on_the_velocity():
    v = np.array([40.0, -15.0])                            # px/s
    t = np.cumsum(np.random.default_rng(2).uniform(0.4, 2.5, 30))
    truth = np.array([300.0, 900.0]) + t[:, None] * v
    _, obs = observations(truth, SIGMA, np.random.default_rng(3))
    tr = KalmanTracker(["tip"])
    run(tr, t, obs)
    t_next = t[-1] + 3.7
    prior = tr.predict(t_next)["tip"]
    y = truth[-1] + 3.7 * v - prior.uv
    assert np.linalg.norm(y) < 0.2 * 3.7 * np.linalg.norm(v)   # far better than holding still
    assert y @ np.linalg.solve(prior.cov, y) < 9.0              # and inside the reported spread


# -- cv: coasting -----------------------------------------------------------------------

def test_cv_coasting_through_three_missed_frames_stays_near_the_truth():
    t, _, tip, _ = sweep(60, 5.0)
    miss = (30, 31, 32)                                    # at full speed, ~80 px per frame
    _, obs = observations(tip, SIGMA, np.random.default_rng(7), missing=miss)
    _, kal = run(KalmanTracker(["tip"]), t, obs)
    _, hold = run(CoastTracker(["tip"]), t, obs)
    for k in miss:
        assert kal[k]["tip"].status == PREDICTED
        e_kal = np.linalg.norm(kal[k]["tip"].uv - tip[k])
        e_hold = np.linalg.norm(hold[k]["tip"].uv - tip[k])
        assert e_kal < 0.25 * e_hold                        # far better than holding still
        # the truth lies inside the reported uncertainty
        y = tip[k] - kal[k]["tip"].uv
        assert y @ np.linalg.solve(kal[k]["tip"].cov, y) < 9.0
    assert kal[33]["tip"].status == MEASURED               # picked up again through the gate
    assert np.linalg.norm(kal[33]["tip"].uv - tip[33]) < 3 * SIGMA
    covs = [np.trace(kal[k]["tip"].cov) for k in miss]
    assert covs[0] < covs[1] < covs[2]


def test_cv_velocity_does_not_over_react_to_noise():
    # A straight line at 50 px/frame, one missed frame: the prediction rests on the
    # velocity estimate. (The discrete white-noise Q, with its velocity gain near 2/dt,
    # misses by ~7 px here; the continuous one by ~2 px.)
    t = np.arange(40.0)
    truth = np.c_[100.0 + 50.0 * t, 300.0 + 10.0 * t]
    errs = []
    for seed in range(10):
        _, obs = observations(truth, SIGMA, np.random.default_rng(seed), missing=(30,))
        _, posts = run(KalmanTracker(["tip"]), t, obs)
        errs.append(np.linalg.norm(posts[30]["tip"].uv - truth[30]))
    assert np.mean(errs) < 6 * SIGMA


# -- cv: gate -----------------------------------------------------------------------------

def _settled_at(uv, n=20):
    tr = KalmanTracker(["tip"])
    rng = np.random.default_rng(0)
    for k in range(n):
        tr.predict(float(k))
        tr.update(found(uv + rng.normal(0, SIGMA, 2)))
    return tr


@pytest.mark.parametrize("jump_deg", [15.0, -15.0])
def test_cv_gate_accepts_a_15_degree_jump_from_rest(jump_deg):
    tr = _settled_at(tip_px(0.0))
    tr.predict(20.0)
    target = tip_px(jump_deg)
    assert np.linalg.norm(target - tip_px(0.0)) > 200.0
    post = tr.update(found(target))["tip"]
    assert post.status == MEASURED
    assert np.linalg.norm(post.uv - target) < 0.1           # followed, no lag


def test_cv_gate_accepts_a_15_degree_sweep_and_its_reversal():
    steps = np.r_[np.zeros(5), np.full(6, 15.0), np.full(6, -15.0)]   # rest, sweep, turn back
    a = np.cumsum(steps) - 45.0
    tip = np.array([tip_px(d) for d in a])
    z, obs = observations(tip, SIGMA, np.random.default_rng(4))
    _, posts = run(KalmanTracker(["tip"]), np.arange(len(a), dtype=float), obs)
    assert [p["tip"].status for p in posts] == [MEASURED] * len(a)
    est = np.array([p["tip"].uv for p in posts])
    assert np.abs(est - z).max() < 0.1                      # the posterior sits on the measurement


@pytest.mark.parametrize("jump_deg", [70.0, -70.0])
def test_cv_gate_rejects_an_implausible_jump(jump_deg):
    tr = _settled_at(tip_px(0.0))
    tr.predict(20.0)
    post = tr.update(found(tip_px(jump_deg)))["tip"]
    assert post.status == PREDICTED
    assert post.reason.startswith(JUMP_TOO_LARGE)
    assert np.linalg.norm(post.uv - tip_px(0.0)) < 5.0


def test_cv_gate_none_accepts_anything():
    tr = KalmanTracker(["tip"], gate=None)
    tr.predict(0.0)
    tr.update(found([0.0, 0.0]))
    tr.predict(0.1)
    assert tr.update(found([5000.0, 0.0]))["tip"].status == MEASURED


def test_cv_prior_cov_is_the_filters_position_covariance():
    tr = _settled_at(np.array([500.0, 500.0]))
    prior = tr.predict(20.0)["tip"]
    kf = tr.filter_of("tip").kf
    assert np.allclose(prior.cov, kf.P[:2, :2])
    assert np.allclose(kf.F[:2, 2:], np.eye(2))            # dt = 1 s between these frames


# -- options --------------------------------------------------------------------------

def test_cv_noise_overrides_reach_the_filter():
    tr = KalmanTracker(["tip"], q=50.0, r=2.0, v0=10.0)
    tr.predict(0.0)
    tr.update(found([0.0, 0.0]))
    tr.predict(2.0)
    kf = tr.filter_of("tip").kf
    assert np.allclose(kf.R, 2.0 * np.eye(2))
    assert kf.Q[0, 0] == pytest.approx(50.0 * 2.0 ** 3 / 3)      # continuous white noise
    assert kf.Q[0, 2] == pytest.approx(50.0 * 2.0 ** 2 / 2)
    assert kf.Q[2, 2] == pytest.approx(50.0 * 2.0)


@pytest.mark.parametrize("bad", [dict(preset="kf"), dict(q=-1.0), dict(r=0.0),
                                 dict(max_coast=-1), dict(max_coast=1.5), dict(gate=0.0),
                                 dict(preset="paper", v0=3.0)])
def test_bad_options_raise_value_error(bad):
    with pytest.raises(ValueError):
        KalmanTracker(["tip"], **bad)


def test_unknown_option_raises_type_error():
    with pytest.raises(TypeError, match="window"):
        KalmanTracker(["tip"], window=3)


# -- camera rate (issue 26) -------------------------------------------------------------

def _context(size):
    from scara_view.trackers.base import TrackerContext
    return TrackerContext(camera=None, plane=None, link_lengths_mm=(350.0, 260.0),
                          roles={"base": "base", "elbow": "elbow", "tip": "tip"},
                          joint_limits=None, base_world=lambda: np.zeros(2), image_size=size,
                          base_mode="fixed")


def _thrown(fps, n=40, seed=0):
    """A ball held still, then thrown: 25 px/frame up at 30 frames/s, falling at 4 px/frame^2
    (gravity at a tennis ball's scale, 28 px for 67 mm), scaled with the rate; 0.8 px noise."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / fps
    t = np.arange(n) * dt
    release = t[n // 4]
    v0, g = 25.0 * 30, 4.0 * 900            # px/s, px/s^2
    s = np.clip(t - release, 0, None)
    uv = np.column_stack([300 + 300 * s, 400 - v0 * s + 0.5 * g * s ** 2])
    return t, uv + rng.normal(0, 0.8, uv.shape)


def _jumps(tracker, t, uv):
    out = []
    for ti, z in zip(t, uv, strict=True):
        tracker.predict(ti)
        st = tracker.update(found(z))["tip"]
        if st.reason.startswith(JUMP_TOO_LARGE):
            out.append(st.reason)
    return out


@pytest.mark.parametrize("fps", [30.0, 60.0])
def test_cv_rate_floor_follows_a_throw_at_camera_rate(fps):
    for seed in range(5):
        t, uv = _thrown(fps, seed=seed)
        fixed = KalmanTracker(["tip"], step_px=None)        # the process noise of frames s apart
        assert _jumps(fixed, t, uv), "the fixed q should turn the throw away (the issue's bug)"
        tr = KalmanTracker(["tip"])
        tr.bind(_context((960, 540)))                       # floor 1 % of 1101 px = 11 px
        assert _jumps(tr, t, uv) == []


def test_cv_rate_floor_leaves_frames_seconds_apart_as_they_were():
    from scara_view.trackers.kalman import CV_Q, cv_process_noise, rate_q
    tr = KalmanTracker(["tip"])
    tr.bind(_context((1920, 1440)))
    assert tr._step == pytest.approx(24.0)
    for dt in (0.4, 0.5, 2.0):   # the simulator's 0.5 frames/s, and up to 2.5
        assert rate_q(dt, CV_Q, tr._step) == CV_Q
        F, Q = tr.step_noise(dt)
        assert np.array_equal(Q, cv_process_noise(dt, CV_Q))
    assert rate_q(0.38, CV_Q, tr._step) > CV_Q   # the floor acts from 2.6 frames/s
    F, Q = tr.step_noise(1 / 30)
    assert np.sqrt(Q[0, 0]) == pytest.approx(24.0)          # one step's position sigma
    with pytest.raises(ValueError, match="step_px"):
        KalmanTracker(["tip"], step_px=-1)
    with pytest.raises(ValueError, match="preset 'cv' only"):
        KalmanTracker(["tip"], preset="paper", step_px=5.0)


def test_cv_rate_floor_follows_the_motion_the_track_shows():
    """A shaking camera: every frame jumps a few pixels more than the floor explains; the
    followed motion raises the floor (up to FOLLOW_CAP times), a still track leaves it."""
    from scara_view.trackers.kalman import FOLLOW_CAP
    rng = np.random.default_rng(1)
    t = np.arange(60) / 30.0
    shake = rng.normal(0, 12.0, (60, 2)) + [400, 300]
    tr = KalmanTracker(["tip"], step_px=4.0)
    plain = KalmanTracker(["tip"], step_px=4.0, follow=False)
    assert len(_jumps(tr, t, shake)) < len(_jumps(plain, t, shake))
    f = tr.filter_of("tip")
    step = np.sqrt(tr.step_noise(1 / 30, f.motion)[1][0, 0])
    assert 4.0 < step <= FOLLOW_CAP * 4.0 + 1e-9
    still = KalmanTracker(["tip"], step_px=4.0)
    _jumps(still, t, rng.normal(0, 0.5, (60, 2)) + [400, 300])
    g = still.filter_of("tip")
    assert np.sqrt(still.step_noise(1 / 30, g.motion)[1][0, 0]) == pytest.approx(4.0)


def test_cv_predicts_the_image_velocity_the_pipeline_tells_the_detector():
    """A marker moving 10 px a frame at 30 fps: the `cv` prior carries its velocity (px/s) and
    covariance, which the pipeline turns into a hint's motion over the frame interval
    (`SearchHint.motion_px`, what a smear may span); the paper's filter has none."""
    from scara_view.pipeline.run import _motion

    tr = KalmanTracker(["tip"])
    paper = KalmanTracker(["tip"], preset="paper")
    for k in range(12):
        t = k / 30.0
        for f in (tr, paper):
            f.predict(t)
            f.update({"tip": MarkerObservation("tip", True, np.array([100.0 + 10.0 * k, 50.0]))})
    prior = tr.predict(12 / 30.0)["tip"]
    np.testing.assert_allclose(prior.velocity, [300.0, 0.0], atol=15.0)
    motion, sd = _motion(prior, 1 / 30.0)
    np.testing.assert_allclose(motion, [10.0, 0.0], atol=0.5)
    assert 0 < sd < 3.0
    p = paper.predict(12 / 30.0)["tip"]
    assert not np.isfinite(p.velocity).any() and _motion(p, 1 / 30.0)[0] is None
    assert _motion(prior, None)[0] is None  # the first frame: no interval yet
