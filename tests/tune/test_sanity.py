"""Colour sanity: ranges that take much of a frame, and still blobs of a marker's colour."""

from __future__ import annotations

import re
import shutil
from dataclasses import replace

import numpy as np
import pytest

from scara_view.detectors.synthetic import GREEN_BGR, RED_BGR, Sphere, render_frame
from scara_view.tune.sanity import ColourSanity


def test_still_blob_and_large_share(markers):
    sized = [replace(m, diameter_px=(20.0, 60.0)) for m in markers]
    chk = ColourSanity(sized, "S")
    for i in range(5):
        moving = Sphere((100.0 + 60 * i, 300.0), 18.0, RED_BGR)
        lamp = Sphere((560.0, 60.0), 15.0, RED_BGR)
        chk.add(render_frame((640, 480), [moving, lamp], seed=i))
    lines = chk.lines()
    assert len(lines) == 1, lines
    assert "tip: a blob of its colour" in lines[0]
    u, v = (int(x) for x in re.search(r"sits still at \((\d+), (\d+)\)", lines[0]).groups())
    assert abs(u - 560) <= 2 and abs(v - 60) <= 2
    assert "scara-view tune S" in lines[0]
    # a range that takes everything
    wide = [replace(m, hsv_ranges=(((0, 0, 0), (179, 255, 255)),)) if m.role == "tip" else m
            for m in sized]
    chk = ColourSanity(wide, "S")
    for i in range(3):
        chk.add(render_frame((640, 480), [Sphere((100.0 + 60 * i, 300.0), 18.0, GREEN_BGR)],
                             seed=i))
    lines = chk.lines()
    assert any("tip: its HSV ranges take 100.0 % of the frame" in x for x in lines)


def test_nothing_to_say_when_nothing_moves_or_nothing_is_still(markers):
    sized = [replace(m, diameter_px=(20.0, 60.0)) for m in markers]
    chk = ColourSanity(sized, "S")
    img = render_frame((640, 480), [Sphere((200.0, 200.0), 18.0, RED_BGR)], seed=0)
    for _ in range(4):
        chk.add(img)  # the same frame: the arm did not move, a still blob proves nothing
    assert chk.lines() == []
    chk = ColourSanity(sized, "S")
    for i in range(4):
        chk.add(render_frame((640, 480), [Sphere((100.0 + 80 * i, 300.0), 18.0, RED_BGR)],
                             seed=i))
    assert chk.lines() == []
    assert np.isfinite(chk.shares[0]).all()


def test_a_replay_of_large_frames_looks_at_one_frame_in_every(markers):
    from types import SimpleNamespace

    from scara_view.tune.sanity import FIRST_FRAMES, sample_every

    assert sample_every((640, 480)) == sample_every((960, 720)) == sample_every((1280, 960)) == 1
    assert sample_every((1920, 1440)) == 2
    sized = [replace(m, diameter_px=(20.0, 60.0)) for m in markers]
    chk = ColourSanity(sized, "S", every=4)
    lamp = Sphere((560.0, 60.0), 15.0, RED_BGR)
    for i in range(12):
        img = render_frame((640, 480), [Sphere((100.0 + 40 * i, 300.0), 18.0, RED_BGR), lamp],
                           seed=i)
        chk.consume(SimpleNamespace(ok=True, image=img, file=f"f{i}.png", t=float(i)))
    chk.consume(SimpleNamespace(ok=False, image=None, file="bad.png", t=12.0))  # unreadable: not offered
    # The first frames, then frames 4 and 8 of the 12 readable ones.
    assert chk.n == FIRST_FRAMES + 2
    lines = chk.lines()
    assert len(lines) == 1, lines
    assert f"in all {chk.n} frames looked at (one in 4)" in lines[0]


# -- the markers' own places (issue 24, finding 2) -------------------------------------------

def _sim_ii(root, distractors):
    """Experiment ii (joint 1 still: the elbow sits still), 8 frames at 480x360, no clicks."""
    from scara_view.simulate import write_session

    out = write_session(root, experiment="ii", n_frames=8, size=(480, 360), seed=0,
                        distractors=distractors, calibration="truth", n_intrinsics=0)
    (out / "annotations.csv").unlink()  # the clicks are a source of their own: tested apart
    return out


@pytest.fixture(scope="module")
def exp_ii(tmp_path_factory):
    return _sim_ii(tmp_path_factory.mktemp("sanity") / "ii", False)


@pytest.fixture(scope="module")
def exp_ii_distractors(tmp_path_factory):
    return _sim_ii(tmp_path_factory.mktemp("sanity") / "iid", True)


def _copy(src, dst, drop=()):
    shutil.copytree(src, dst)
    for name in drop:
        (dst / name).unlink()
    return dst


def _info_lines(root):
    """What ``info`` looks at: every frame, without pipelines."""
    from scara_view.session import Session
    from scara_view.tune.sanity import for_session

    s = Session(root)
    chk = for_session(s)
    for f in s.frames():
        chk.consume(f)
    return chk.lines()


def test_a_still_elbow_is_its_own_place_not_a_distractor(exp_ii, tmp_path):
    from scara_view.jobs import resolve_specs, run_replay_job
    from scara_view.session import Session

    # replay: the pipeline and the encoders put the elbow where the still blob is
    assert run_replay_job(Session(exp_ii), resolve_specs()).colour == []
    # info: the encoders through the calibration
    assert _info_lines(exp_ii) == []
    # replay without encoders: the pipeline alone
    bare = _copy(exp_ii, tmp_path / "noenc", drop=["encoders.csv"])
    assert run_replay_job(Session(bare), resolve_specs()).colour == []
    # info without a calibration: nothing places the elbow, so the line says what it may be
    nocal = _copy(exp_ii, tmp_path / "nocal", drop=["calibration/camera.yaml",
                                                    "calibration/plane.yaml"])
    lines = _info_lines(nocal)
    assert lines and all("unless it is the base marker, which never moves; or the elbow "
                         "marker, still while joint 1 is" in x for x in lines), lines


def test_the_clicks_place_the_markers(tmp_path):
    from scara_view.simulate import write_session

    out = write_session(tmp_path / "ii", experiment="ii", n_frames=8, size=(480, 360), seed=0,
                        calibration="none", n_intrinsics=0)
    assert (out / "annotations.csv").is_file()
    assert _info_lines(out) == []
    (out / "annotations.csv").unlink()
    assert _info_lines(out)  # the same session without them: base and elbow may be blobs


def test_a_tuned_elbow_does_not_find_the_base(exp_ii, tmp_path):
    """After `tune` the base and the elbow have ranges of their own (two checks); the elbow's
    check sees the base marker, which sits still where the calibration puts it."""
    from scara_view.jobs import resolve_specs, run_replay_job
    from scara_view.session import Session

    root = _copy(exp_ii, tmp_path / "tuned")
    toml = root / "session.toml"
    text = toml.read_text()
    elbow = text.index('name = "elbow"')
    head, tail = text[:elbow], text[elbow:]
    tail = tail.replace("hsv_ranges = [[[40, 70, 45], [85, 255, 255]]]",
                        "hsv_ranges = [[[40, 60, 24], [75, 255, 255]]]", 1)  # what tune learnt
    toml.write_text(head + tail)
    s = Session(root)
    assert len({m.hsv_ranges for m in s.markers}) == 3
    assert run_replay_job(s, resolve_specs()).colour == []
    assert _info_lines(root) == []


def test_still_distractors_are_still_reported(exp_ii_distractors, monkeypatch):
    """Every tomato and leaf of truth/distractors.csv is reported, and nothing else."""
    import csv

    from scara_view.jobs import resolve_specs, run_replay_job
    from scara_view.session import Session
    from scara_view.tune import sanity

    monkeypatch.setattr(sanity, "MAX_BLOBS", 20)  # list them all
    truth = list(csv.DictReader((exp_ii_distractors / "truth" / "distractors.csv").open()))
    want = {("tip" if d["kind"] == "tomato" else "base/elbow", round(float(d["u"])),
             round(float(d["v"]))) for d in truth}
    replayed = run_replay_job(Session(exp_ii_distractors), resolve_specs()).colour
    # live's: the same frames looked at on a worker thread, in order: the same lines
    assert run_replay_job(Session(exp_ii_distractors), resolve_specs(),
                          sanity_worker=True).colour == replayed
    for lines in (replayed, _info_lines(exp_ii_distractors)):
        got = set()
        for x in lines:
            who, u, v = re.match(r"(\S+): a blob .* sits still at \((\d+), (\d+)\)", x).groups()
            got.add((who, int(u), int(v)))
        assert len(got) == len(want) == 4, lines
        for who, u, v in want:  # within 3 px of its true pixel (a leaf's blob is its colour)
            assert any(w == who and abs(u - a) <= 3 and abs(v - b) <= 3 for w, a, b in got), (
                who, u, v, lines)
