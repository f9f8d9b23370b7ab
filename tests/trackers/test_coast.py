"""`coast`: hold the last measurement, widen, give up."""

import numpy as np
import pytest

from scara_view.detectors.base import MarkerObservation
from scara_view.trackers import COASTED_OUT, LOST, MEASURED, PREDICTED, CoastTracker


def test_holds_widens_and_gives_up():
    tr = CoastTracker(["tip"], max_coast=3, sigma_px=2.0, growth_px=50.0)
    tr.predict(0.0)
    z = np.array([300.0, 400.0])
    post = tr.update({"tip": MarkerObservation("tip", True, uv=z)})["tip"]
    assert post.status == MEASURED and np.array_equal(post.uv, z)
    assert np.allclose(post.cov, 4.0 * np.eye(2))
    for k in (1, 2, 3):
        prior = tr.predict(float(k) * 1.7)["tip"]
        assert np.allclose(prior.cov, (4.0 + k * 2500.0) * np.eye(2))
        post = tr.update({"tip": MarkerObservation.miss("tip", "outside-view")})["tip"]
        assert post.status == PREDICTED and np.array_equal(post.uv, z)
        assert post.coasted == k
    assert tr.predict(9.0)["tip"].status == LOST
    post = tr.update({})["tip"]
    assert post.status == LOST and post.reason.startswith(COASTED_OUT)


def test_default_has_no_gate_and_options_are_checked():
    tr = CoastTracker(["tip"])
    assert tr.gate is None and tr.max_coast == 3
    with pytest.raises(TypeError):
        CoastTracker(["tip"], preset="cv")
    with pytest.raises(ValueError):
        CoastTracker(["tip"], growth_px=-1)


def test_gate_when_asked():
    tr = CoastTracker(["tip"], gate=3.0, growth_px=10.0)
    tr.predict(0.0)
    tr.update({"tip": MarkerObservation("tip", True, uv=np.array([0.0, 0.0]))})
    tr.predict(1.0)
    post = tr.update({"tip": MarkerObservation("tip", True, uv=np.array([100.0, 0.0]))})["tip"]
    assert post.status == PREDICTED and post.reason.startswith("jump-too-large")
