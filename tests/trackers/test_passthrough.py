"""`none`: observations as they are."""

import numpy as np
import pytest

from scara_view.detectors.base import MarkerObservation
from scara_view.trackers import LOST, MEASURED, PREDICTED, NoTracker
from trackers.tracker_synth import observations, run, sweep


def test_passes_observations_through_and_hints_at_the_last_position():
    t, _, tip, _ = sweep(20, 10.0)
    z, obs = observations(tip, 0.5, np.random.default_rng(1), missing=(0, 8, 9),
                          reason="rejected-size: 2 blobs")
    tr = NoTracker(["tip"], search_px=120.0)
    priors, posts = run(tr, t, obs)
    assert priors[0]["tip"].status == LOST and np.all(np.isnan(priors[0]["tip"].uv))
    for k in range(20):
        p = posts[k]["tip"]
        if k in (0, 8, 9):
            assert p.status == LOST and p.reason == "rejected-size: 2 blobs"
            assert np.all(np.isnan(p.uv))
        else:
            assert p.status == MEASURED and np.array_equal(p.uv, z[k])   # no smoothing
    for k in (8, 9, 10):                       # the detector keeps being pointed at frame 7
        pr = priors[k]["tip"]
        assert pr.status == PREDICTED and np.array_equal(pr.uv, z[7])
        assert np.allclose(pr.cov, 120.0 ** 2 * np.eye(2))
    assert [priors[k]["tip"].coasted for k in (8, 9, 10)] == [1, 2, 3]


def test_protocol_and_reset():
    tr = NoTracker(["tip"])
    with pytest.raises(RuntimeError):
        tr.update({})
    tr.predict(1.0)
    tr.update({"tip": MarkerObservation("tip", True, uv=np.array([5.0, 6.0]))})
    a, b = tr.predict(2.0), tr.predict(2.0)
    assert np.array_equal(a["tip"].uv, b["tip"].uv) and a["tip"].coasted == b["tip"].coasted
    with pytest.raises(ValueError):
        tr.predict(0.5)
    tr.reset()
    assert tr.predict(0.0)["tip"].status == LOST


def test_options():
    with pytest.raises(TypeError):
        NoTracker(["tip"], max_coast=3)
    with pytest.raises(ValueError):
        NoTracker(["tip"], search_px=0)
