"""`jobs.selection`: which frames (--frames) and which pipelines a job runs."""

import pytest

from scara_view.jobs import parse_frame_range, resolve_specs


@pytest.mark.parametrize("text, n, want", [
    (None, 12, (0, 12, 1)),
    ("", 12, (0, 12, 1)),
    ("2:5", 12, (2, 5, 1)),
    ("::3", 12, (0, 12, 3)),
    ("4:", 12, (4, 12, 1)),
    ("9", 12, (9, 10, 1)),       # one frame
    ("0", 1, (0, 1, 1)),
])
def test_frame_ranges(text, n, want):
    r = parse_frame_range(text, n)
    assert (r.start, r.stop, r.step) == want
    assert r.note == ""
    assert list(r.indices) == list(range(*want)) and len(r) == len(range(*want))


def test_a_stop_past_the_end_is_clamped_and_said():
    r = parse_frame_range("0:100", 12)
    assert (r.start, r.stop) == (0, 12)
    assert "12 frames" in r.note and "0-11" in r.note
    r = parse_frame_range("1:100:5", 12)
    assert "1-11" in r.note  # the last frame actually replayed, not the stop


@pytest.mark.parametrize("text, words", [
    ("9:3", "START < STOP"),
    ("12:20", "only 12 frames"),
    ("12", "12 frames (0-11)"),
    ("-1", "12 frames"),
    ("a:b", "whole numbers"),
    ("x", "frame number"),
    ("1:2:3:4", "START:STOP"),
    ("0:5:0", "STEP >= 1"),
])
def test_bad_frame_ranges_say_what_is_valid(text, words):
    with pytest.raises(ValueError, match="--frames") as e:
        parse_frame_range(text, 12)
    assert words in str(e.value)


def test_specs_are_checked_before_any_frame():
    assert [s.name for s in resolve_specs()] == ["contour+kalman"]
    assert [s.name for s in resolve_specs([], ["joints"])] == ["contour+joints"]
    assert [s.name for s in resolve_specs([], ["paper-kf", "paper-pf"])] == ["paper-kf", "paper-pf"]
    with pytest.raises(ValueError, match="available:"):
        resolve_specs(["nonesuch+kalman"])
    with pytest.raises(ValueError, match="given twice"):
        resolve_specs(["contour+kalman"], ["default"])
