"""A video that crashes OpenCV's decoder refuses the session instead of killing the command."""

import pytest

from scara_view.session import Session, SessionError
from scara_view.session import frames as frames_mod
from scara_view.session.handmade import write_session


def test_a_decoder_that_aborts_is_one_line_naming_the_video(tmp_path, monkeypatch):
    root = write_session(tmp_path / "s", n=3, video=True)
    monkeypatch.setattr(frames_mod, "_PROBE_CODE", "import os; os.abort()")
    with pytest.raises(SessionError, match=r"run\.avi: the video decoder crashed on this file "
                                           r"\(SIGABRT\)"):
        Session(root)


def test_a_probe_that_hangs_is_refused(tmp_path, monkeypatch):
    root = write_session(tmp_path / "s", n=3, video=True)
    monkeypatch.setattr(frames_mod, "_PROBE_CODE", "import time; time.sleep(30)")
    monkeypatch.setattr(frames_mod, "PROBE_TIMEOUT_S", 0.5)
    with pytest.raises(SessionError, match="took more than 0.5 s"):
        Session(root)


def test_the_probe_reads_count_fps_and_size(tmp_path):
    root = write_session(tmp_path / "s", n=4, video=True)
    n, fps, size = frames_mod.probe_video(root / "run.avi")
    assert (n, size) == (4, (64, 48)) and fps == pytest.approx(5.0)
