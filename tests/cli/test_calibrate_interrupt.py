"""Ctrl-C during `scara-view calibrate`: stop between photos, write nothing half-done, say so."""

import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from scara_view import simulate
from scara_view.calibration.run import calibrate_session


@pytest.fixture(scope="module")
def photos(tmp_path_factory):
    """A session with 8 intrinsics photos (640x480) and no plane photo."""
    root = simulate.write_session(tmp_path_factory.mktemp("cal") / "s", n_frames=2,
                                  size=(640, 480), image_format="png", n_intrinsics=8, seed=3)
    (root / "calibration" / "plane.png").unlink()
    return root


def _copy(photos, tmp_path):
    return Path(shutil.copytree(photos, tmp_path / "s"))


def test_a_stopped_run_writes_nothing_and_says_where_it_stopped(photos, tmp_path):
    root = _copy(photos, tmp_path)
    asked = []

    def stop_after_3():
        asked.append(1)
        return len(asked) > 3

    run = calibrate_session(root, should_stop=stop_after_3)
    assert run.stopped.startswith("after photo 3 of 8 (charuco_02.png)")
    assert run.written == [] and run.not_written == ["camera.yaml"]
    assert run.intrinsics is None
    assert not (root / "calibration" / "camera.yaml").exists()


def test_a_stop_after_the_fit_keeps_the_old_camera(photos, tmp_path):
    root = _copy(photos, tmp_path)
    old = root / "calibration" / "camera.yaml"
    old.write_text("the old file\n")
    calls = []

    def stop_at_the_write():
        calls.append(1)
        return len(calls) > 8  # every photo, then asked once more before camera.yaml

    run = calibrate_session(root, force=True, should_stop=stop_at_the_write)
    assert "before camera.yaml was written" in run.stopped
    assert old.read_text() == "the old file\n"  # left as it was, not half-replaced


def test_a_signal_between_photos(photos, tmp_path):
    sig, status = signal.SIGINT, 130  # SIGTERM takes the same path (tests/jobs/test_interrupt.py)
    root = _copy(photos, tmp_path)
    exe = Path(sys.executable).with_name("scara-view")
    proc = subprocess.Popen([str(exe), "calibrate", str(root)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    first = proc.stdout.readline()  # the first photo's line: the handlers are in place
    assert "charuco_00.png" in first, first
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == status, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert f"interrupted by {signal.Signals(sig).name}: stopped after photo" in last
    assert "wrote nothing" in last and "not written: calibration/camera.yaml" in last
    assert not (root / "calibration" / "camera.yaml").exists()
    assert not list(tmp_path.glob("*.rrd*"))  # no recording, not even a partial one
