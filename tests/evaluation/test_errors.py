import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from scara_view.evaluation.errors import ErrorStats, joint_errors_deg, tip_error_mm
from scara_view.evaluation.summary import summarize
from scara_view.geometry.kinematics import forward_kinematics

angle = st.floats(-np.pi, np.pi, allow_nan=False)


@given(angle, st.floats(-20, 20))
def test_joint_error_is_the_wrapped_difference(enc, d_deg):
    est = enc + np.radians(d_deg)
    e = joint_errors_deg(np.array([est, est]), np.array([enc, enc]))
    np.testing.assert_allclose(e, [d_deg, d_deg], atol=1e-9)


def test_errors_across_the_wrap_are_small():
    e = joint_errors_deg([np.radians(179.0), 0.0], [np.radians(-179.0), 0.0])
    np.testing.assert_allclose(e, [-2.0, 0.0], atol=1e-9)


def test_tip_error_is_zero_at_the_encoder_tip():
    enc = np.array([[0.3, -0.4], [1.0, 0.5]])
    _, tip = forward_kinematics(enc[:, 0], enc[:, 1], (350, 260))
    np.testing.assert_allclose(tip_error_mm(tip, enc, (350, 260)), 0, atol=1e-9)
    np.testing.assert_allclose(tip_error_mm(tip + [3, 4], enc, (350, 260)), 5, atol=1e-9)


def test_stats_ignore_nan_and_summaries_score_only_measured_frames():
    s = ErrorStats.of([1.0, -1.0, np.nan, 3.0])
    assert s.n == 3 and np.isclose(s.mean, 1.0) and np.isclose(s.mae, 5 / 3)
    enc = np.zeros((4, 2))
    joints = np.radians([[1, 0], [2, 0], [50, 0], [np.nan, np.nan]])
    summ = summarize("p", ["measured", "measured", "predicted", "none"], joints,
                     np.zeros((4, 2)), enc, (350, 260))
    assert (summ.measured, summ.predicted, summ.none) == (2, 1, 1)
    assert np.isclose(summ.joint1.mean, 1.5)  # the predicted 50 degrees is not scored
    assert summ.coverage == 0.5
