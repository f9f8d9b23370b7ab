"""The per-marker bookkeeping every filtered tracker shares: statuses, reasons, the frame protocol."""

import numpy as np
import pytest

from scara_view.detectors.base import FRAME_UNREADABLE, OUTSIDE_VIEW, MarkerObservation
from scara_view.trackers import (
    COASTED_OUT,
    JUMP_TOO_LARGE,
    LOST,
    MEASURED,
    NO_OBSERVATION,
    PREDICTED,
    CoastTracker,
    KalmanTracker,
)
from trackers.tracker_synth import observations, run, sweep

FILTERED = [
    pytest.param(lambda **kw: KalmanTracker(["tip", "elbow"], **kw), id="kalman-cv"),
    pytest.param(lambda **kw: KalmanTracker(["tip", "elbow"], preset="paper", **kw),
                 id="kalman-paper"),
    pytest.param(lambda **kw: CoastTracker(["tip", "elbow"], **kw), id="coast"),
]


def found(name, uv):
    return MarkerObservation(name, True, uv=np.asarray(uv, dtype=float), score=1.0)


def miss(name, reason=OUTSIDE_VIEW + ": window off the image"):
    return MarkerObservation.miss(name, reason)


@pytest.mark.parametrize("make", FILTERED)
def test_lifecycle_statuses_and_reasons(make):
    tr = make(max_coast=2)
    t, _, tip, _ = sweep(12, 3.0)
    # frame 0, 1: never seen -> lost with the detector's reason, no position
    for k in range(2):
        prior = tr.predict(t[k])
        assert prior["tip"].status == LOST and np.all(np.isnan(prior["tip"].uv))
        post = tr.update({"tip": miss("tip"), "elbow": miss("elbow", "no-colour")})
        assert post["tip"].status == LOST
        assert post["tip"].reason.startswith(OUTSIDE_VIEW)
        assert post["elbow"].reason == "no-colour"
    # frames 2, 3: measured
    for k in (2, 3):
        tr.predict(t[k])
        post = tr.update({"tip": found("tip", tip[k])})
        assert post["tip"].status == MEASURED and post["tip"].reason == ""
        assert post["tip"].coasted == 0
        assert np.all(np.isfinite(post["tip"].cov))
    # frames 4, 5: missed -> predicted, counting, the detector's reason kept
    for k, n in ((4, 1), (5, 2)):
        prior = tr.predict(t[k])
        assert prior["tip"].status == PREDICTED and np.all(np.isfinite(prior["tip"].uv))
        post = tr.update({"tip": miss("tip")})
        assert post["tip"].status == PREDICTED
        assert post["tip"].coasted == n
        assert post["tip"].reason.startswith(OUTSIDE_VIEW)
    # frame 6: more than max_coast -> lost, coasted-out, the detector's reason as detail
    prior = tr.predict(t[6])
    assert prior["tip"].status == LOST and np.all(np.isnan(prior["tip"].uv))
    post = tr.update({"tip": miss("tip")})
    assert post["tip"].status == LOST
    assert post["tip"].reason.split(":", 1)[0] == COASTED_OUT
    assert OUTSIDE_VIEW in post["tip"].reason
    # frame 7: seen again -> a fresh track at the measurement, whatever the gate
    tr.predict(t[7])
    post = tr.update({"tip": found("tip", tip[7] + 500.0)})
    assert post["tip"].status == MEASURED
    assert np.allclose(post["tip"].uv, tip[7] + 500.0, atol=1e-6)


@pytest.mark.parametrize("make", FILTERED)
def test_max_coast_zero_never_predicts(make):
    tr = make(max_coast=0)
    tr.predict(0.0)
    tr.update({"tip": found("tip", [100, 100])})
    assert tr.predict(1.0)["tip"].status == LOST
    assert tr.update({})["tip"].reason == COASTED_OUT + ": " + NO_OBSERVATION


@pytest.mark.parametrize("make", FILTERED)
def test_unreadable_frame_coasts_with_its_reason(make):
    tr = make()
    tr.predict(0.0)
    tr.update({"tip": found("tip", [100, 100])})
    tr.predict(1.0)
    post = tr.update({m: miss(m, FRAME_UNREADABLE) for m in ("tip", "elbow")})
    assert post["tip"].status == PREDICTED and post["tip"].reason == FRAME_UNREADABLE
    assert post["elbow"].status == LOST and post["elbow"].reason == FRAME_UNREADABLE


@pytest.mark.parametrize("make", FILTERED)
def test_repeated_predict(make):
    tr = make(max_coast=3)
    tr.predict(0.0)
    tr.update({"tip": found("tip", [100, 100])})
    a = tr.predict(1.0)
    b = tr.predict(1.0)               # same frame asked twice: the same prior
    assert a["tip"].coasted == b["tip"].coasted == 1
    assert np.array_equal(a["tip"].uv, b["tip"].uv) and np.array_equal(a["tip"].cov, b["tip"].cov)
    c = tr.predict(2.5)               # a later frame: the open one closed as a miss
    assert c["tip"].status == PREDICTED and c["tip"].coasted == 2
    assert c["tip"].reason == NO_OBSERVATION
    assert np.all(np.diag(c["tip"].cov) > np.diag(a["tip"].cov))
    post = tr.update({"tip": found("tip", [101, 100])})
    assert post["tip"].status == MEASURED


@pytest.mark.parametrize("make", FILTERED)
def test_protocol_errors_and_reset(make):
    tr = make()
    with pytest.raises(RuntimeError, match="predict"):
        tr.update({})
    tr.predict(5.0)
    tr.update({"tip": found("tip", [100, 100])})
    with pytest.raises(ValueError, match="earlier"):
        tr.predict(4.0)
    with pytest.raises(ValueError, match="finite"):
        tr.predict(float("nan"))
    tr.predict(6.0)
    with pytest.raises(ValueError, match="finite"):
        tr.update({"tip": MarkerObservation("tip", True)})   # found, but uv NaN
    tr.reset()
    assert tr.predict(0.0)["tip"].status == LOST              # time and tracks forgotten


@pytest.mark.parametrize("make", FILTERED)
def test_missing_marker_key_is_no_observation(make):
    tr = make()
    tr.predict(0.0)
    post = tr.update({"tip": found("tip", [1, 2])})
    assert post["elbow"].status == LOST and post["elbow"].reason == NO_OBSERVATION


@pytest.mark.parametrize("make", FILTERED)
def test_deterministic(make):
    t, _, tip, _ = sweep(30, 5.0)

    def once():
        _, obs = observations(tip, 0.5, np.random.default_rng(3), missing=(10, 11))
        return np.array([p["tip"].uv for p in run(make(), t, obs)[1]])

    assert np.array_equal(once(), once())


def test_gate_rejection_keeps_coasting_and_says_why():
    tr = KalmanTracker(["tip"], max_coast=2)
    t, _, tip, _ = sweep(20, 3.0)
    _, obs = observations(tip, 0.5, np.random.default_rng(0))
    run(tr, t[:10], obs[:10])
    tr.predict(t[10])
    far = tip[10] + np.array([-1500.0, 900.0])                # a tomato across the image
    post = tr.update({"tip": found("tip", far)})
    assert post["tip"].status == PREDICTED
    assert post["tip"].reason.split(":", 1)[0] == JUMP_TOO_LARGE
    assert np.linalg.norm(post["tip"].uv - tip[10]) < 20.0    # the estimate ignored it
    tr.predict(t[11])
    post = tr.update(obs[11])
    assert post["tip"].status == MEASURED and post["tip"].coasted == 0
