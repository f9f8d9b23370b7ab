"""Wrong set-ups that used to pass silently (issue 13, items 1-3 and 5-7): each is said."""

from __future__ import annotations

import os
import shutil
import stat
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from scara_view.cli.main import cli
from scara_view.evaluation.errors import ErrorStats
from scara_view.geometry import PlaneHomography
from scara_view.session import SessionError
from scara_view.session.calibration_files import read_plane, write_camera, write_plane
from scara_view.session.handmade import manifest_text
from scara_view.session.manifest import load_manifest

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo"


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


@pytest.fixture
def demo_copy(tmp_path):
    root = tmp_path / "demo"
    shutil.copytree(DEMO, root, ignore=shutil.ignore_patterns("truth", "intrinsics"))
    return root


def set_plane_squares(root: Path, squares: str) -> None:
    toml = root / "session.toml"
    head, tail = toml.read_text().split("[calibration.plane]")
    toml.write_text(head + "[calibration.plane]" + tail.replace("squares = [11, 8]",
                                                                f"squares = {squares}", 1))


# 1. a plane calibration that cannot be right
def test_calibrate_refuses_a_plane_fit_from_the_wrong_board(demo_copy):
    set_plane_squares(demo_copy, "[10, 8]")  # the photo shows an 11x8 board
    before = (demo_copy / "calibration" / "plane.yaml").read_bytes()
    r = invoke("calibrate", demo_copy, "--force", "--no-log")
    assert r.exit_code == 2, r.output
    assert "plane.jpg" in r.output and "RMS" in r.output and "'squares'" in r.output
    assert "Nothing was written" in r.output and "Traceback" not in r.output
    assert (demo_copy / "calibration" / "plane.yaml").read_bytes() == before


def _scaled_plane(root: Path, scale: float, rms_mm=None) -> None:
    path = root / "calibration" / "plane.yaml"
    p = read_plane(path)
    H = p.world_to_normalized @ np.diag([scale, scale, 1.0])
    write_plane(path, PlaneHomography(H, p.rms_mm if rms_mm is None else rms_mm))


def test_info_and_replay_flag_a_plane_whose_own_rms_is_absurd(demo_copy, tmp_path):
    _scaled_plane(demo_copy, 1.0, rms_mm=132.765)
    r = invoke("info", demo_copy, "--no-decode")
    assert r.exit_code == 1
    assert "RMS is 132.8 mm" in r.output and "calibrate --force" in r.output
    r = invoke("replay", demo_copy, "--frames", "0:2", "--no-images", "--save", tmp_path / "r.rrd")
    assert r.exit_code == 0 and "RMS is 132.8 mm" in r.output


def test_replay_says_when_the_markers_land_far_off_the_arm(demo_copy, tmp_path):
    _scaled_plane(demo_copy, 1.6)  # a plausible-looking file that maps every distance wrongly
    r = invoke("replay", demo_copy, "--no-images", "--save", tmp_path / "r.rrd")
    assert r.exit_code == 0, r.output
    line = next(ln for ln in r.output.splitlines() if "far off the arm's circles" in ln)
    assert "elbow" in line and "gate 21 mm" in line and "calibration" in line
    assert "tol_mm=" not in r.output  # a wider gate is not the fix for a wrong plane
    # The right plane gives no such line.
    ok = invoke("replay", DEMO, "--no-images", "--save", tmp_path / "ok.rrd")
    assert ok.exit_code == 0 and "far off the arm" not in ok.output


# 2. encoders in degrees
def test_encoders_in_degrees_are_flagged(make_session, tmp_path):
    root = make_session(encoders_csv="t,joint1,joint2\n0,25.39,-3\n3,40.2,-1.5\n")
    r = invoke("info", root)
    assert r.exit_code == 1
    assert "encoders.csv: joint1 runs from 25.39 to 40.2" in r.output
    assert "degrees" in r.output and "joint2" not in r.output.split("problems")[1]
    r = invoke("replay", root, "--no-images", "--save", tmp_path / "r.rrd")
    assert r.exit_code == 0 and "joint1 runs from 25.39 to 40.2" in r.output


def test_radians_and_counts_are_not_flagged(make_session):
    root = make_session(encoders_csv="t,joint1,joint2\n0,-3.1,3.1\n3,1.5,-1.5\n")
    assert invoke("info", root).exit_code == 0
    root = make_session("counts", extra="", encoders_csv="t,joint1_counts,joint2_counts\n"
                        "0,0,0\n3,5000,-200\n",
                        manifest=manifest_text().replace(
                            "link_lengths_mm = [350.0, 260.0]",
                            "link_lengths_mm = [350.0, 260.0]\ncounts_per_rev = [2000, 2000]"))
    r = invoke("info", root)
    assert "degrees" not in r.output, r.output


# 5. file modes
def test_calibration_files_follow_the_umask(tmp_path, demo_copy):
    from scara_view.session.calibration_files import read_camera

    old = os.umask(0o022)
    try:
        cam = read_camera(demo_copy / "calibration" / "camera.yaml")
        write_camera(tmp_path / "camera.yaml", cam)
        write_plane(tmp_path / "plane.yaml", read_plane(demo_copy / "calibration" / "plane.yaml"))
    finally:
        os.umask(old)
    for name in ("camera.yaml", "plane.yaml"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644, name


# 6. plugins
def test_plugins_lists_options_with_defaults_in_plain_text():
    r = invoke("plugins")
    assert r.exit_code == 0
    out = r.output
    assert "min_circularity=0.7" in out and "max_coast=3" in out and "growth_px=150.0" in out
    assert "One of: limb, circle, centroid, ellipse, enclosing" in out
    assert "``" not in out and "docstring" not in out and ":func:" not in out
    assert "tol_mm=auto" in out and "base=fixed" in out  # where pipeline options go
    assert "paper-pf       hsv-particle(preset=paper)+none(base=origin)" in out


def test_an_unknown_option_lists_the_valid_ones(tmp_path):
    r = invoke("replay", DEMO, "-p", "contour(min_circ=0.5)+kalman(gait=3)", "--frames", "0:1",
               "--save", tmp_path / "r.rrd")
    assert r.exit_code == 2
    assert "unknown options: min_circ; valid:" in r.output and "min_circularity" in r.output
    r = invoke("replay", DEMO, "-p", "contour+kalman(gait=3)", "--frames", "0:1",
               "--save", tmp_path / "r.rrd")
    assert "unknown options: gait; valid:" in r.output and "gate" in r.output


# 7. smaller ones
def test_a_hue_in_degrees_gets_a_hint(tmp_path):
    (tmp_path / "session.toml").write_text(manifest_text().replace("[[0, 90, 60], [10, 255, 255]]",
                                                                   "[[340, 90, 60], [359, 255, 255]]"))
    with pytest.raises(SessionError, match="hue of 340 degrees is 170 here"):
        load_manifest(tmp_path)


def test_std_of_one_sample_is_undefined():
    assert np.isnan(ErrorStats.of([0.3]).std) and ErrorStats.of([0.3]).mae == pytest.approx(0.3)
    assert ErrorStats.of([0.1, 0.3]).std == pytest.approx(np.std([0.1, 0.3], ddof=1))


def test_spawn_without_a_display_exits_2(monkeypatch, tmp_path):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    r = invoke("replay", DEMO, "--frames", "0:1", "--spawn")
    assert r.exit_code == 2 and "needs a display" in r.output


@pytest.mark.parametrize("size", ["1280x96", "96x1280", "40x30"])
def test_simulate_refuses_sizes_the_rig_cannot_render(size, tmp_path):
    r = invoke("simulate", tmp_path / "s", "--size", size, "-n", "2")
    assert r.exit_code == 2 and "--size" in r.output
    assert not (tmp_path / "s").exists()


# 4. the same cause for all pipelines without calibration
def test_without_calibration_every_pipeline_says_no_calibration(demo_copy, tmp_path):
    for f in ("camera.yaml", "plane.yaml"):
        (demo_copy / "calibration" / f).unlink()
    r = invoke("compare", demo_copy, "--preset", "paper-kf", "--preset", "paper-pf",
               "--preset", "default", "--no-images", "--frames", "0:5", "--save", tmp_path / "c.rrd")
    assert r.exit_code == 0, r.output
    lines = [ln for ln in r.output.splitlines() if "without a measurement" in ln]
    assert len(lines) == 3
    for ln in lines:
        assert "no calibration 5" in ln and "unknown" not in ln, ln
