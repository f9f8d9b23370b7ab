"""Frames: natural order, every suffix, lazy decoding, undecodable frames reported in place."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from scara_view.session import Session, SessionError, natural_key
from scara_view.session import frames as frames_module
from scara_view.session.frames import list_frame_files
from scara_view.session.handmade import frame_value, write_frames


def test_natural_sort():
    names = ["f10.png", "f2.png", "f1.png", "F3.png", "f01.png", "g0.png"]
    assert sorted(names, key=natural_key) == ["f01.png", "f1.png", "f2.png", "F3.png", "f10.png",
                                              "g0.png"]


def test_frames_natural_order_and_values(make_session):
    names = [f"frame_{i}.png" for i in range(12)]
    root = make_session(names=names)
    s = Session(root)
    assert s.files == names  # frame_2 before frame_10
    frames = list(s.frames())
    assert [f.index for f in frames] == list(range(12))
    assert [int(f.image[0, 0, 0]) for f in frames] == [frame_value(i) for i in range(12)]
    np.testing.assert_allclose([f.t for f in frames], np.arange(12) / 2.0)
    assert s.time_source.startswith("[camera] fps")


@pytest.mark.parametrize("suffix", [".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff",
                                    ".PNG", ".JPG", ".Tiff"])
def test_every_suffix_reads(tmp_path, suffix):
    write_frames(tmp_path / "frames", [f"a{i}{suffix}" for i in range(3)])
    (tmp_path / "frames" / "notes.txt").write_text("not a frame")
    (tmp_path / "frames" / "._a0.png").write_bytes(b"mac resource fork")
    (tmp_path / "frames" / "sub.png").mkdir()
    assert list_frame_files(tmp_path / "frames") == [f"a{i}{suffix}" for i in range(3)]


def test_jpeg_bytes_kept(make_session):
    s = Session(make_session(names=["a.jpg", "b.png"], n=2))
    a, b = s.frames()
    assert a.encoded is not None and a.encoded[:2] == b"\xff\xd8"
    assert b.encoded is None


def test_undecodable_frame_mid_session_is_yielded_with_error(make_session):
    root = make_session(n=6)
    (root / "frames" / "f2.png").write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    (root / "frames" / "f4.png").write_bytes(b"")
    frames = list(Session(root).frames())
    assert [f.index for f in frames] == list(range(6))
    bad = {f.index: f.error for f in frames if not f.ok}
    assert set(bad) == {2, 4}
    assert "f2.png" in bad[2] and "decode" in bad[2]
    assert "f4.png" in bad[4] and "empty" in bad[4]
    assert all(f.image is None for f in frames if f.index in bad)
    assert [int(f.image[0, 0, 0]) for f in frames if f.ok] == [frame_value(i) for i in (0, 1, 3, 5)]


def test_truncated_jpeg_is_an_error(make_session):
    root = make_session(names=[f"f{i}.jpg" for i in range(3)], n=3)
    img = (np.random.default_rng(1).random((48, 64, 3)) * 255).astype(np.uint8)
    data = cv2.imencode(".jpg", img)[1].tobytes()
    (root / "frames" / "f1.jpg").write_bytes(data[: len(data) // 2])
    frames = list(Session(root).frames())
    assert [f.ok for f in frames] == [True, False, True]


def test_file_removed_after_opening(make_session):
    root = make_session(n=3)
    s = Session(root)
    (root / "frames" / "f1.png").unlink()
    frames = list(s.frames())
    assert [f.ok for f in frames] == [True, False, True]
    assert "cannot be read" in frames[1].error


def test_start_stop_step_and_single_frame(make_session):
    s = Session(make_session(n=10))
    assert [f.index for f in s.frames(1, 8, 3)] == [1, 4, 7]
    f = s.frame(-1)
    assert f.index == 9 and int(f.image[0, 0, 0]) == frame_value(9)
    with pytest.raises(IndexError):
        s.frame(10)
    with pytest.raises(ValueError):
        list(s.frames(step=0))


@pytest.mark.parametrize("video", [False, True], ids=["folder", "video"])
def test_the_last_frame_is_never_dropped(make_session, video):
    """A stop at or past the end (``--frames 0:10``, ``--frames 7:99``) still yields the last frame."""
    s = Session(make_session(n=10, video=video))
    assert [f.index for f in s.frames()] == list(range(10))
    assert [f.index for f in s.frames(0, 10)] == list(range(10))
    assert [f.index for f in s.frames(7, 99)] == [7, 8, 9]
    assert [f.index for f in s.frames(1, 10, 4)] == [1, 5, 9]
    last = list(s.frames(9, 10))
    assert [f.file for f in last] == [s.files[9]] and last[0].ok
    assert abs(int(last[0].image[..., 0].mean().round()) - frame_value(9)) <= 3  # MJPG is lossy


def test_frames_are_lazy(make_session, monkeypatch):
    """Opening a session and listing its frames decodes nothing."""
    calls = []
    real = frames_module.decode
    monkeypatch.setattr(frames_module, "decode", lambda *a: calls.append(1) or real(*a))
    s = Session(make_session(n=4))
    assert len(s) == 4 and calls == []
    it = s.frames()
    next(it)
    assert len(calls) == 1


def test_missing_frames_folder(make_session):
    root = make_session(n=1)
    for p in (root / "frames").iterdir():
        p.unlink()
    with pytest.raises(SessionError, match="no images"):
        Session(root)
    (root / "frames").rmdir()
    with pytest.raises(SessionError, match="frames/ folder is missing"):
        Session(root)


def test_image_size_skips_undecodable_first_frame(make_session):
    root = make_session(n=3)
    (root / "frames" / "f0.png").write_bytes(b"junk")
    assert Session(root).image_size == (64, 48)


def test_grey_and_16bit_frames_become_bgr8(tmp_path, make_session):
    root = make_session(n=2)
    cv2.imwrite(str(root / "frames" / "f0.png"), np.full((48, 64), 7, np.uint8))
    cv2.imwrite(str(root / "frames" / "f1.png"), np.full((48, 64), 7 * 257, np.uint16))
    for f in Session(root).frames():
        assert f.image.shape == (48, 64, 3) and f.image.dtype == np.uint8
        assert int(f.image[0, 0, 0]) == 7
