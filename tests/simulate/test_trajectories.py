import numpy as np
import pytest

from scara_view.simulate.trajectories import (
    Motion,
    encoder_samples,
    experiment_poses,
    frame_times,
)


def test_experiments_sweep_the_paper_ranges():
    d = np.pi / 180
    q = experiment_poses("i", 41)
    assert q[:, 1].max() == 0 and q[:, 1].min() == 0
    assert q[:, 0].max() == pytest.approx(90 * d) and q[:, 0].min() == pytest.approx(-90 * d)
    q = experiment_poses("ii", 41)
    assert np.all(q[:, 0] == 0) and q[:, 1].max() == pytest.approx(90 * d)
    q = experiment_poses("iii", 41)
    np.testing.assert_allclose(q[:, 0], -45 * d)
    assert q[:, 1].min() == pytest.approx(-90 * d)


def test_wander_jumps_at_most_15_degrees_and_follows_the_seed():
    a = experiment_poses("wander", 200, np.random.default_rng(1))
    b = experiment_poses("wander", 200, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    steps = np.abs(np.diff(a, axis=0))
    assert steps.max() <= np.deg2rad(15) + 1e-12
    assert steps.max() > np.deg2rad(10)
    assert np.abs(a[:, 0]).max() <= np.deg2rad(100) + 1e-12


def test_motion_passes_through_the_frames_and_encoders_interpolate_back():
    q = experiment_poses("wander", 12, np.random.default_rng(3))
    t = frame_times(12, 0.5, np.random.default_rng(0))
    assert np.all(np.diff(t) > 0)
    m = Motion(t, q)
    np.testing.assert_allclose(m.at(t), q, atol=1e-12)
    te, counts = encoder_samples(m)
    assert te[0] < t[0] and te[-1] > t[-1]
    ang = counts * 2 * np.pi / 2000
    interp = np.stack([np.interp(t, te, ang[:, j]) for j in range(2)], 1)
    assert np.abs(interp - q).max() < np.deg2rad(0.25)


def test_wander_jump_and_range_are_options():
    q = experiment_poses("wander", 300, np.random.default_rng(2), max_jump_deg=5.0,
                         joint_range_deg=(40.0, 20.0))
    assert np.abs(np.diff(q, axis=0)).max() <= np.deg2rad(5) + 1e-12
    assert np.abs(q[:, 0]).max() <= np.deg2rad(40) + 1e-12
    assert np.abs(q[:, 1]).max() <= np.deg2rad(20) + 1e-12
    assert np.abs(q[:, 1]).max() > np.deg2rad(15)  # it does reach towards the limit
    with pytest.raises(ValueError, match="joint range"):
        experiment_poses("wander", 5, joint_range_deg=(0.0, 10.0))
