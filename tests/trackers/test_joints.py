"""The joint-space tracker (UKF over the joints) on observations whose truth is known."""

from __future__ import annotations

import numpy as np
import pytest

from scara_view.detectors.base import MarkerObservation
from scara_view.geometry import PlaneHomography
from scara_view.simulate.rig import Rig, camera_model
from scara_view.trackers.arm_view import ArmView
from scara_view.trackers.base import LOST, MEASURED, PREDICTED, TrackerContext
from scara_view.trackers.joints import JointTracker

D = np.pi / 180


class Rig960:
    """The simulator's rig at 960x720: camera, plane, and true pixels of a pose."""

    def __init__(self):
        self.rig = Rig()
        self.camera = camera_model("fisheye", (960, 720))
        self.plane = PlaneHomography(self.rig.world_to_normalized())

    def context(self, limits=None, base=(0.0, 0.0)):
        return TrackerContext(camera=self.camera, plane=self.plane, link_lengths_mm=(350.0, 260.0),
                              roles={"base": "base", "elbow": "elbow", "tip": "tip"},
                              joint_limits=limits, base_world=lambda: np.asarray(base, float),
                              image_size=(960, 720))

    def pixels(self, a, b):
        return self.plane.world_to_pixel(self.camera, self.rig.marker_positions(a, b)[1:, :2])


@pytest.fixture(scope="module")
def rig():
    return Rig960()


def _tracker(rig, **kw):
    limits = kw.pop("limits", None)
    t = JointTracker(["elbow", "tip"], **kw)
    t.bind(rig.context(limits))
    return t


def _obs(uv, which=("elbow", "tip"), noise=0.0, rng=None):
    out = {}
    for i, m in enumerate(("elbow", "tip")):
        if m in which:
            p = uv[i] + (rng.normal(0, noise, 2) if noise else 0.0)
            out[m] = MarkerObservation(m, True, uv=np.asarray(p, float))
        else:
            out[m] = MarkerObservation.miss(m, "no-colour: test")
    return out


def _step(t, time, obs):
    t.predict(time)
    return t.update(obs)


def test_jumps_of_15_degrees_are_followed_to_the_measurement(rig):
    """Noise-free pixels: the iterated update lands on the true angles, however far the prior."""
    t = _tracker(rig)
    rng = np.random.default_rng(0)
    q = np.zeros(2)
    for k in range(25):
        q = q + rng.uniform(-15, 15, 2) * D
        q = np.clip(q, [-50 * D, -60 * D], [50 * D, 60 * D])
        states = _step(t, 2.0 * k, _obs(rig.pixels(*q)))
        je = t.joint_estimate
        assert je.status == (MEASURED, MEASURED)
        assert states["elbow"].status == MEASURED and states["tip"].status == MEASURED
        np.testing.assert_allclose(je.q, q, atol=0.02 * D)  # the prior pulls by (R/P) of the jump
        # Its markers are the image of its joints.
        np.testing.assert_allclose(states["tip"].uv, rig.pixels(*je.q)[1], atol=1e-6)


def test_noise_is_averaged_not_amplified(rig):
    """0.5 px noise per marker: the joints are no worse than the paper's angles from the same pixels."""
    t = _tracker(rig)
    rng = np.random.default_rng(1)
    errs, ik = [], []
    for k in range(40):
        q = np.array([20 * np.sin(k / 5), -30 * np.cos(k / 7)]) * D
        obs = _obs(rig.pixels(*q), noise=0.5, rng=rng)
        _step(t, 2.0 * k, obs)
        errs.append(np.abs(t.joint_estimate.q - q))
        e, tp = obs["elbow"].uv, obs["tip"].uv
        ik.append(np.abs([t.view.joint1_from_elbow(e) - q[0], t.view.joint2_from_pair(e, tp) - q[1]]))
    ukf, direct = np.degrees(np.mean(errs, axis=0)), np.degrees(np.mean(ik, axis=0))
    assert (ukf <= 1.05 * direct).all(), (ukf, direct)
    assert ukf.max() < 0.3


def test_an_elbow_alone_updates_joint_1_and_keeps_joint_2(rig):
    t = _tracker(rig)
    q = np.array([10.0, -20.0]) * D
    _step(t, 0.0, _obs(rig.pixels(*q)))
    q2 = np.array([18.0, -20.0]) * D
    states = _step(t, 2.0, _obs(rig.pixels(*q2), which=("elbow",)))
    je = t.joint_estimate
    assert je.status == (MEASURED, PREDICTED)
    assert abs(np.degrees(je.q[0] - q2[0])) < 1e-4
    assert abs(np.degrees(je.q[1] - q[1])) < 1e-3      # not moved by an elbow
    assert states["tip"].status == PREDICTED and states["tip"].reason.startswith("no-colour")
    # Joint 2 is less certain than joint 1 now.
    assert je.cov[1, 1] > 100 * je.cov[0, 0]


def test_a_tip_alone_updates_both_joints(rig):
    t = _tracker(rig)
    _step(t, 0.0, _obs(rig.pixels(10 * D, -20 * D)))
    q = np.array([14.0, -25.0]) * D
    states = _step(t, 2.0, _obs(rig.pixels(*q), which=("tip",)))
    assert states["elbow"].status == PREDICTED and states["tip"].status == MEASURED
    # Seen from behind the base, the tip's motion in depth barely moves its pixel: a tip
    # alone fixes the joints to a few degrees, and the prior still pulls a little.
    np.testing.assert_allclose(t.joint_estimate.q, q, atol=0.2 * D)
    assert np.sqrt(t.joint_estimate.cov[0, 0]) > 0.5 * D


def test_the_gate_turns_away_what_the_arm_cannot_do(rig):
    """A red thing on the right circle but 60 degrees of joint 2 away, one frame later."""
    t = _tracker(rig)
    for k in range(4):
        _step(t, 0.5 * k, _obs(rig.pixels(5 * D, 10 * D)))
    fake = rig.pixels(5 * D, 70 * D)
    true = rig.pixels(5 * D, 10 * D)
    states = _step(t, 2.0, {"elbow": MarkerObservation("elbow", True, uv=true[0]),
                            "tip": MarkerObservation("tip", True, uv=fake[1])})
    assert states["tip"].status == PREDICTED
    assert states["tip"].reason.startswith("jump-too-large: joint 2 would move +60.0 deg")
    assert abs(np.degrees(t.joint_estimate.q[1]) - 10) < 0.01
    # Without a gate it is taken.
    t = _tracker(rig, gate=None)
    for k in range(4):
        _step(t, 0.5 * k, _obs(rig.pixels(5 * D, 10 * D)))
    _step(t, 2.0, {"elbow": MarkerObservation("elbow", True, uv=true[0]),
                   "tip": MarkerObservation("tip", True, uv=fake[1])})
    # (the prior, 2 degrees wide, still pulls a 28-sigma jump by a degree or two)
    assert abs(np.degrees(t.joint_estimate.q[1]) - 70) < 3


def test_a_long_gap_allows_a_larger_move(rig):
    """The same 60-degree move is possible after 20 s: the gate is in sigmas of the motion model."""
    t = _tracker(rig, max_coast=100)
    for k in range(4):
        _step(t, 0.5 * k, _obs(rig.pixels(5 * D, 10 * D)))
    states = _step(t, 30.0, _obs(rig.pixels(5 * D, 70 * D)))
    assert states["tip"].status == MEASURED


def test_joint_limits_refuse_and_hold(rig):
    limits = np.radians([[-30.0, 30.0], [-90.0, 90.0]])
    t = _tracker(rig, limits=limits, gate=None)
    _step(t, 0.0, _obs(rig.pixels(20 * D, 0.0)))
    states = _step(t, 2.0, _obs(rig.pixels(40 * D, 0.0), which=("elbow",)))
    assert states["elbow"].status == PREDICTED
    assert states["elbow"].reason.startswith("outside-joint-limits: joint 1 would be at 40.0 deg")
    # A prior driven beyond a limit stops at it.
    t = _tracker(rig, limits=limits, max_coast=10)
    for k, a in enumerate((0, 10, 20, 28)):
        _step(t, 2.0 * k, _obs(rig.pixels(a * D, 0.0)))
    t.predict(20.0)
    assert np.degrees(t._prior_x[0]) <= 30 + 1e-9


def test_coasting_then_lost_then_found_again(rig):
    t = _tracker(rig, max_coast=2)
    _step(t, 0.0, _obs(rig.pixels(0.0, 0.0)))
    for k in (1, 2):
        states = _step(t, 2.0 * k, _obs(rig.pixels(0.0, 0.0), which=("elbow",)))
        assert states["tip"].status == PREDICTED and states["tip"].coasted == k
    states = _step(t, 6.0, _obs(rig.pixels(0.0, 0.0), which=("elbow",)))
    assert states["tip"].status == LOST and states["tip"].reason.startswith("coasted-out")
    assert t.joint_estimate.status == (MEASURED, LOST) and np.isnan(t.joint_estimate.q[1])
    # The tip comes back far from where it was: no gate for a lost joint.
    q = np.array([0.0, 80.0]) * D
    states = _step(t, 8.0, _obs(rig.pixels(*q)))
    assert states["tip"].status == MEASURED
    np.testing.assert_allclose(t.joint_estimate.q, q, atol=1e-4 * D)


def test_a_tip_alone_cannot_start_the_arm(rig):
    t = _tracker(rig)
    states = _step(t, 0.0, _obs(rig.pixels(0.0, 30 * D), which=("tip",)))
    assert states["tip"].status == LOST and "waiting-for-elbow" in states["tip"].reason
    assert t.joint_estimate is None


def test_angles_wrap_through_180(rig):
    """Joint 2 folding through +-180 degrees: residuals and means are wrapped."""
    ctx_rig = rig
    t = _tracker(ctx_rig, gate=None)
    for k, b in enumerate((170.0, 175.0, 179.0, -178.0, -174.0)):
        q = np.array([0.0, b]) * D
        _step(t, 1.0 * k, _obs(ctx_rig.pixels(*q)))
        assert abs(np.degrees(np.angle(np.exp(1j * (t.joint_estimate.q[1] - q[1]))))) < 1e-3


def test_prior_uncertainty_grows_with_time_and_sizes_the_search(rig):
    t = _tracker(rig)
    _step(t, 0.0, _obs(rig.pixels(0.0, 0.0)))
    _step(t, 0.5, _obs(rig.pixels(0.0, 0.0)))
    near = t.predict(1.0)["tip"].cov
    t.update(_obs(rig.pixels(0.0, 0.0)))
    far = t.predict(5.0)["tip"].cov
    assert np.trace(far) > 20 * np.trace(near)


def test_outlines_map_the_joint_ellipse_through_the_lens(rig):
    t = _tracker(rig)
    for k in range(6):
        _step(t, 0.5 * k, _obs(rig.pixels(k * D, k * D)))
    je = t.joint_estimate
    view = ArmView(rig.context())
    for name in ("elbow", "tip"):
        o = je.outlines[name]
        assert o.shape[1] == 2 and len(o) > 10
    # The elbow's outline is an arc of the L1 circle: every point maps back 350 mm from the base.
    r = np.linalg.norm(view.to_world(je.outlines["elbow"]), axis=1)
    np.testing.assert_allclose(r, 350.0, atol=1e-6)
    # The tip's encloses the prior's tip pixel.
    c = view.pixels(je.prior_q, ("tip",))[0]
    o = je.outlines["tip"]
    assert o[:, 0].min() < c[0] < o[:, 0].max() and o[:, 1].min() < c[1] < o[:, 1].max()


def test_bad_options_and_binding():
    with pytest.raises(ValueError, match="q must be a positive"):
        JointTracker(["elbow", "tip"], q=0)
    with pytest.raises(ValueError, match="gate"):
        JointTracker(["elbow", "tip"], gate=-1)
    with pytest.raises(TypeError, match="unknown options: wobble"):
        JointTracker(["elbow", "tip"], wobble=1)
    t = JointTracker(["elbow", "tip"])
    with pytest.raises(RuntimeError, match="bind"):
        t.predict(0.0)
    r = Rig960()
    ctx = r.context()
    with pytest.raises(ValueError, match="base=fixed"):
        JointTracker(["base", "elbow", "tip"]).bind(ctx)
    from dataclasses import replace

    with pytest.raises(ValueError, match="calibration"):
        JointTracker(["elbow", "tip"]).bind(replace(ctx, plane=None))


def test_a_jump_the_rig_makes_is_never_refused_however_short_the_interval(rig):
    """Frames 0.2 s apart: 20 degrees is 10+ sigma of the motion model but within `jump`."""
    t = _tracker(rig)
    for k in range(5):
        _step(t, 0.2 * k, _obs(rig.pixels(0.0, 0.0)))
    states = _step(t, 1.0, _obs(rig.pixels(20 * D, -20 * D)))
    assert states["elbow"].status == MEASURED and states["tip"].status == MEASURED
    t = _tracker(rig, jump=0)
    for k in range(5):
        _step(t, 0.2 * k, _obs(rig.pixels(0.0, 0.0)))
    states = _step(t, 1.0, _obs(rig.pixels(20 * D, -20 * D)))
    assert states["elbow"].status == PREDICTED and "jump-too-large" in states["elbow"].reason
