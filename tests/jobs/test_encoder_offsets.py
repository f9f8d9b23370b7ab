"""What a job applies: given, declared or estimated encoder offsets, and which pipeline's estimate."""

from types import SimpleNamespace

import numpy as np
import pytest

from scara_view.jobs.encoder_offsets import (
    OffsetRequest,
    estimate,
    known,
    parse_angle_offset,
    parse_time_offset,
)
from scara_view.pipeline.replay import PipelineTrace, ReplayResult
from scara_view.session.encoders import EncoderTrack
from scara_view.simulate.trajectories import Motion, encoder_samples, experiment_poses, frame_times

OFFSET = np.radians([2.0, -1.5])


def session(declared_deg=None, declared_s=None, shift=0.15):
    t = frame_times(40, 0.5, np.random.default_rng([1, 2]))
    motion = Motion(t, experiment_poses("wander", 40, np.random.default_rng([1, 1])))
    te, counts = encoder_samples(motion, offset_rad=OFFSET, time_shift_s=shift)
    manifest = SimpleNamespace(encoder_offset_deg=declared_deg, encoder_time_offset_s=declared_s)
    off = np.radians(declared_deg) if declared_deg is not None else np.zeros(2)
    return SimpleNamespace(encoders=EncoderTrack(te, counts * 2 * np.pi / 2000),
                           manifest=manifest, encoder_offsets=(off, declared_s or 0.0),
                           times=t), motion


def trace(name, t, q):
    tr = PipelineTrace(name, name)
    for i, (ti, qi) in enumerate(zip(t, q, strict=True)):
        tr.frames.append(i)
        tr.t.append(float(ti))
        tr.joints.append(tuple(qi))
        tr.status.append("measured")
        tr.joint_status.append(("measured", "measured"))
        tr.tip.append((0.0, 0.0))
    return tr


def result(s, motion, noises=(0.05, 0.15)):
    rng = np.random.default_rng(0)
    traces = [trace(f"p{k}", s.times, motion.at(s.times) + np.radians(rng.normal(0, n, (40, 2))))
              for k, n in enumerate(noises)]
    return ReplayResult(s, traces, np.full((40, 2), np.nan), [])


def test_parsing_the_options():
    assert parse_angle_offset(None) is None and parse_time_offset(None) is None
    assert parse_angle_offset(" 2, -1.5 ") == (2.0, -1.5) and parse_time_offset("-0.2") == -0.2
    assert OffsetRequest.parse("auto", None).auto and not OffsetRequest.parse("1,2", "0.1").auto
    for bad in ("2", "a,b", "nan,1", "190,0"):
        with pytest.raises(ValueError, match="--encoder-offset"):
            parse_angle_offset(bad)
    for bad in ("later", "inf"):
        with pytest.raises(ValueError, match="--encoder-time-offset"):
            parse_time_offset(bad)


def test_known_offsets_come_from_the_options_before_the_manifest():
    s, _ = session(declared_deg=(1.0, 1.0), declared_s=0.1)
    k = known(s, OffsetRequest())
    assert (k.angle_from, k.time_from) == ("session.toml", "session.toml")
    assert k.applied.time_offset_s == 0.1
    k = known(s, OffsetRequest((0.0, 0.0), 0.0))
    assert (k.angle_from, k.time_from) == ("--encoder-offset", "--encoder-time-offset")
    assert k.applied.is_zero
    k = known(session()[0], OffsetRequest("auto", "auto"))  # placeholders until estimated
    assert (k.angle_from, k.time_from) == ("none", "none") and k.applied.is_zero


def test_auto_applies_the_estimate_of_the_pipeline_that_pins_it_best():
    s, motion = session()
    res = result(s, motion)
    out = estimate(res, OffsetRequest("auto", "auto"), known(s, OffsetRequest("auto", "auto")))
    assert out.angle_from == out.time_from == "auto from p0"  # the less noisy one
    assert abs(out.applied.time_offset_s - 0.15) < 0.01
    np.testing.assert_allclose(out.applied.offset_deg, [2.0, -1.5], atol=0.05)
    # Each pipeline has its own estimate; the noisy one is less sure.
    e0, e1 = out.estimates
    assert e0.time_sigma_s < e1.time_sigma_s
    assert not out.notes


def test_without_auto_everything_is_estimated_and_nothing_applied():
    s, motion = session(declared_s=0.1)
    res = result(s, motion)
    out = estimate(res, OffsetRequest(), known(s, OffsetRequest()))
    assert out.applied.time_offset_s == 0.1 and out.time_from == "session.toml"
    assert all(abs(e.time_offset_s - 0.15) < 0.02 for e in out.estimates)
    assert "time offset +0.100 s (session.toml)" in out.applied_text()


def test_a_time_offset_alone_is_estimated_with_the_angle_offsets_free():
    """An unknown angle offset must not spoil the time offset (nor be applied)."""
    s, motion = session()
    res = result(s, motion)
    out = estimate(res, OffsetRequest(None, "auto"), known(s, OffsetRequest(None, "auto")))
    assert abs(out.applied.time_offset_s - 0.15) < 0.01 and out.time_from == "auto from p0"
    assert out.angle_from == "none" and not np.any(out.applied.offset_rad)


def test_an_offset_that_cannot_be_estimated_keeps_the_known_one_and_says_why():
    s, motion = session(declared_s=0.05, shift=0.0)
    still = Motion(s.times, np.tile([0.3, -0.2], (40, 1)))
    te, counts = encoder_samples(still, offset_rad=OFFSET)
    s.encoders = EncoderTrack(te, counts * 2 * np.pi / 2000)
    res = result(s, still)
    out = estimate(res, OffsetRequest("auto", "auto"), known(s, OffsetRequest("auto", "auto")))
    assert out.time_from == "session.toml" and out.applied.time_offset_s == 0.05
    assert out.angle_from == "auto from p0"
    (note,) = out.notes
    assert note.startswith("--encoder-time-offset auto: not estimated") and "did not move" in note
    assert "+0.050 s (session.toml)" in note


def test_no_encoders_no_estimate():
    s, motion = session()
    s.encoders = None
    out = estimate(result(s, motion), OffsetRequest("auto", None), known(s, OffsetRequest()))
    assert out.estimates == [None, None] and "no encoders.csv" in out.notes[0]


def test_a_long_trace_is_estimated_from_frames_spread_over_it():
    from scara_view.jobs.encoder_offsets import _sample

    t = np.arange(5000) * 2.0
    q = np.zeros((5000, 2))
    tr = trace("p", t, q)
    s = _sample(tr, most=400)
    assert len(s.t) == 400 and s.measured.all()
    gaps = np.diff(s.t)
    assert gaps.min() >= 24.0 and gaps.max() <= 26.0  # evenly over the whole trace
    assert s.t[0] == 0.0 and s.t[-1] == t[-1]
    assert len(_sample(tr, most=10_000).t) == 5000  # a shorter one: every frame
