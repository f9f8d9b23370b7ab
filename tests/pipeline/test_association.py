import numpy as np
import pytest

from scara_view.detectors.base import MarkerObservation
from scara_view.pipeline.association import Constraint, choose


def _obs(cands, scores=None):
    cands = np.asarray(cands, dtype=float)
    scores = np.ones(len(cands)) if scores is None else np.asarray(scores, dtype=float)
    return MarkerObservation("tip", True, cands[0].copy(), float(scores[0]), "", cands, scores)


def test_the_candidate_on_the_circle_wins_over_a_better_scored_distractor():
    # The detector ranks a tomato first; only the second candidate is L2 from the elbow.
    world = np.array([[100.0, 600.0], [260.0 * np.sin(0.4), 350 + 260.0 * np.cos(0.4)]])
    obs = _obs([[10, 10], [20, 20]], scores=[0.99, 0.6])
    out = choose(obs, world, Constraint(np.array([0.0, 350.0]), 260.0, 20.0))
    assert out.found
    np.testing.assert_array_equal(out.uv, [20, 20])


def test_no_candidate_at_the_right_distance_is_a_geometry_miss():
    world = np.array([[0.0, 900.0]])
    out = choose(_obs([[5, 5]]), world, Constraint(np.array([0.0, 350.0]), 260.0, 20.0))
    assert not out.found
    assert out.reason_code == "rejected-geometry"
    assert "290 mm" in out.reason  # |900 - 350| - 260
    assert len(out.candidates) == 1  # kept for inspection


def test_prediction_breaks_ties_between_feasible_candidates():
    world = np.array([[0.0, 610.0], [0.0, 610.0]])
    obs = _obs([[100, 100], [300, 300]])
    c = Constraint(np.array([0.0, 350.0]), 260.0, 20.0)
    out = choose(obs, world, c, prior_uv=[290, 295], prior_sigma=20)
    np.testing.assert_array_equal(out.uv, [300, 300])


def test_excluded_candidates_are_not_taken():
    world = np.array([[0.0, 350.0], [0.0, 350.0]])
    obs = _obs([[1, 1], [2, 2]])
    c = Constraint(np.zeros(2), 350.0, 20.0)
    out = choose(obs, world, c, exclude=np.array([True, False]))
    np.testing.assert_array_equal(out.uv, [2, 2])


def test_without_calibration_the_prediction_decides():
    obs = _obs([[100, 100], [300, 300]])
    out = choose(obs, None, None, prior_uv=[310, 300], prior_sigma=30)
    np.testing.assert_array_equal(out.uv, [300, 300])


@pytest.mark.parametrize("side", [+1, -1], ids=["beyond", "short of"])
@pytest.mark.parametrize("k, feasible", [(0.95, True), (1.05, False)])
def test_the_gate_is_tol_wide_on_either_side_of_the_circle(side, k, feasible):
    tol, L2 = 20.0, 260.0
    elbow = np.array([0.0, 350.0])
    d = np.array([np.sin(0.4), np.cos(0.4)])
    world = (elbow + (L2 + side * k * tol) * d)[None, :]
    out = choose(_obs([[7, 7]]), world, Constraint(elbow, L2, tol))
    assert out.found is feasible
    assert (out.reason_code == "rejected-geometry") is not feasible

