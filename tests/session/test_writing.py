"""Streaming session writers and the staged folder that takes OUT's name only when complete."""

import numpy as np
import pytest

from scara_view.session import SessionError
from scara_view.session.encoders import read_encoders
from scara_view.session.frames import read_frame_times
from scara_view.session.writing import EncoderWriter, FrameWriter, staged_folder


def test_staged_folder_appears_whole_or_not_at_all(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(RuntimeError):
        with staged_folder(out) as tmp:
            (tmp / "session.toml").write_text("half")
            assert not out.exists()
            raise RuntimeError("crash")
    assert list(tmp_path.iterdir()) == []
    with staged_folder(out) as tmp:
        (tmp / "session.toml").write_text("one")
    assert (out / "session.toml").read_text() == "one"
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_staged_folder_replaces_only_with_force_and_only_a_session(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "session.toml").write_text("old")
    (out / "extra.txt").write_text("old")
    with pytest.raises(SessionError, match="already exists; use --force"):
        with staged_folder(out):
            pass
    with staged_folder(out, force=True) as tmp:
        (tmp / "session.toml").write_text("new")
    assert sorted(p.name for p in out.iterdir()) == ["session.toml"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]
    other = tmp_path / "docs"
    other.mkdir()
    (other / "a.txt").write_text("keep")
    with pytest.raises(SessionError, match="not a session folder"):
        with staged_folder(other, force=True):
            pass
    (tmp_path / "file").write_text("x")
    with pytest.raises(SessionError, match="is not a folder"):
        with staged_folder(tmp_path / "file", force=True):
            pass


def test_frame_writer_writes_bytes_as_they_are_and_times_that_read_back(tmp_path):
    times = [0.0, 1.998900001, 3.5]
    with FrameWriter(tmp_path) as fw:
        names = [fw.add(bytes([i]) * 5, ".JPG", t) for i, t in enumerate(times)]
        with pytest.raises(ValueError, match="not after the last one"):
            fw.add(b"x", ".jpg", 3.5)
        with pytest.raises(ValueError, match="not a frame image suffix"):
            fw.add(b"x", ".gif", 9.0)
    assert names == ["frame_000000.jpg", "frame_000001.jpg", "frame_000002.jpg"]
    assert (tmp_path / "frames" / names[1]).read_bytes() == b"\x01" * 5
    np.testing.assert_array_equal(read_frame_times(tmp_path / "frames.csv", names), times)


def test_encoder_writer_keeps_every_digit(tmp_path):
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.01, 0.1, 50)) - 0.25
    j = rng.uniform(-np.pi, np.pi, (50, 2))
    with EncoderWriter(tmp_path) as w:
        for ti, (a, b) in zip(t, j, strict=True):
            w.add(float(np.round(ti, 9)), float(a), float(b))
        with pytest.raises(ValueError, match="not after the last one"):
            w.add(-1.0, 0.0, 0.0)
    enc = read_encoders(tmp_path / "encoders.csv")
    np.testing.assert_array_equal(enc.t, np.round(t, 9))
    np.testing.assert_array_equal(enc.joints, j)
