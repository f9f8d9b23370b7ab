import struct

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from scara_view.evaluation.gaps import find_gaps  # noqa: E402
from scara_view.evaluation.plots import plot_errors, plot_joints, safe_name  # noqa: E402
from scara_view.geometry.kinematics import forward_kinematics  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == PNG
    w, h = struct.unpack(">II", data[16:24])
    return w, h


@pytest.fixture
def series():
    n = 30
    t = np.arange(n) * 2.0
    enc = np.stack([np.radians(80 * np.sin(t / 10)), np.zeros(n)], axis=1)
    est = enc + np.radians(np.random.default_rng(0).normal(0, 2, (n, 2)))
    status = np.array(["measured"] * n, dtype=object)
    status[8:12] = "predicted"
    status[20:22] = "none"
    est[20:22] = np.nan
    _, tip = forward_kinematics(est[:, 0], est[:, 1], (350, 260))
    reasons = np.array([""] * n, dtype=object)
    reasons[8:12] = "outside-view: predicted at (2000, 10)"
    reasons[20:22] = "no-colour"
    ms = np.where(status == "measured", "measured", "lost")
    gaps = find_gaps(np.arange(n), status, {"tip": list(ms)}, {"tip": list(reasons)}, t=t)
    return t, status, est, tip, enc, gaps


def test_plots_are_pngs_of_a_sensible_size(tmp_path, series):
    t, status, est, tip, enc, gaps = series
    assert [g.cause for g in gaps] == ["outside view", "colour test failed"]
    p1 = plot_joints(t, status, est, enc, tmp_path / "a" / "joints.png", gaps=gaps, title="joints")
    p2 = plot_errors(t, status, est, tip, enc, (350, 260), tmp_path / "errors.png", gaps=gaps)
    for p in (p1, p2):
        w, h = png_size(p)
        assert 600 <= w <= 1200 and 400 <= h <= 900
        assert 5_000 < p.stat().st_size < 300_000


def test_a_plot_without_encoders_or_gaps_is_still_drawn(tmp_path, series):
    t, status, est, _, enc, _ = series
    p = plot_joints(t, status, est, np.full_like(enc, np.nan), tmp_path / "j.png")
    assert png_size(p)[0] >= 600


def test_gaps_change_the_picture(tmp_path, series):
    t, status, est, tip, enc, gaps = series
    a = plot_errors(t, status, est, tip, enc, (350, 260), tmp_path / "with.png", gaps=gaps)
    b = plot_errors(t, status, est, tip, enc, (350, 260), tmp_path / "without.png", gaps=[])
    assert a.read_bytes() != b.read_bytes()


def test_safe_name():
    assert safe_name("contour(min_area=4)+kalman") == "contour-min_area-4-kalman"
    assert safe_name("///") == "x"


def test_each_joint_is_drawn_with_its_own_status_and_gaps(tmp_path, series):
    t, status, est, tip, enc, gaps = series
    js = np.stack([np.full(len(t), "measured", dtype=object), status], axis=1)
    est1 = est.copy()
    est1[20:22, 0] = enc[20:22, 0]  # joint 1 measured where joint 2 is not
    per = plot_errors(t, js, est1, tip, enc, (350, 260), tmp_path / "per.png",
                      gaps={"joint1": [], "joint2": gaps})
    both = plot_errors(t, status, est1, tip, enc, (350, 260), tmp_path / "both.png", gaps=gaps)
    assert per.read_bytes() != both.read_bytes()
