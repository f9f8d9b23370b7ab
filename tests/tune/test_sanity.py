"""Colour sanity: ranges that take much of a frame, and still blobs of a marker's colour."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np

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
        chk.consume(SimpleNamespace(ok=True, image=img))
    chk.consume(SimpleNamespace(ok=False, image=None))  # unreadable: not offered
    # The first frames, then frames 4 and 8 of the 12 readable ones.
    assert chk.n == FIRST_FRAMES + 2
    lines = chk.lines()
    assert len(lines) == 1, lines
    assert f"in all {chk.n} frames looked at (one in 4)" in lines[0]
