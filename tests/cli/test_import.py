"""`scara-view import rosbag` from the terminal: what it prints, and one-line errors with exit 2."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from scara_view.cli.main import cli

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo"


@pytest.fixture(scope="module")
def mcap_bag(tmp_path_factory):
    from ingest._bagwriter import write_bag

    return write_bag(DEMO, tmp_path_factory.mktemp("cli-bag"), "mcap", frames=3)


def _run(*args):
    return CliRunner().invoke(cli, ["import", "rosbag", *map(str, args)])


def test_import_prints_what_it_wrote_and_what_to_do_next(mcap_bag, tmp_path):
    out = tmp_path / "run1"
    r = _run(mcap_bag, out, "--image-topic", "/camera/image_raw/compressed", "--joint-topic",
             "/joint_states", "--joints", "scara_joint_1,scara_joint_2", "--camera-info-topic",
             "/camera/camera_info", "--manifest", DEMO / "session.toml")
    assert r.exit_code == 0, r.output
    assert f"session {out} from {mcap_bag} (ROS 2 bag (mcap))" in r.output
    assert "frames:   3 of /camera/image_raw/compressed (3 .jpg, bytes unchanged)" in r.output
    assert "(joint1), scara_joint_2 (joint2) from /joint_states" in r.output
    assert "camera:   fisheye 960x720 from /camera/camera_info -> calibration/camera.yaml" in r.output
    assert "scara-view calibrate" in r.output
    info = CliRunner().invoke(cli, ["info", str(out)])
    assert info.exit_code == 0, info.output  # no problems


@pytest.mark.parametrize("args,message", [
    (["--image-topic", "/nope"], "--image-topic /nope: no such topic; the bag has /camera/camera_info"),
    (["--joints", "x,y"], "--joints x,y: no JointState message of /joint_states has both"),
    (["--start", "1000"], "--start 1000 s is past the end of the bag"),
])
def test_errors_are_one_line_with_exit_2(mcap_bag, tmp_path, args, message):
    r = _run(mcap_bag, tmp_path / "out", *args)
    assert r.exit_code == 2, r.output
    assert message in r.output and "Traceback" not in r.output
    lines = [line for line in r.output.splitlines() if line != "reading the bag"]  # the bar's label
    assert len(lines) == 1 and lines[0].startswith("Error: ")
    assert not (tmp_path / "out").exists()


def test_not_a_bag(tmp_path):
    p = tmp_path / "notes.txt"
    p.write_text("shopping list\n")
    r = _run(p, tmp_path / "out")
    assert r.exit_code == 2
    assert r.output.strip() == f"Error: {p}: not a ROS bag: neither a ROS 1 .bag, a ROS 2 bag " \
                               "folder (with metadata.yaml), an .mcap nor a .db3 file"


def test_out_is_kept_without_force(mcap_bag, tmp_path):
    out = tmp_path / "run1"
    args = ["--joints", "scara_joint_1,scara_joint_2", "-q"]
    assert _run(mcap_bag, out, *args).exit_code == 0
    r = _run(mcap_bag, out, *args)
    assert r.exit_code == 2 and "already exists; use --force" in r.output
    assert _run(mcap_bag, out, *args, "--force").exit_code == 0


def test_help_explains_the_formats():
    r = CliRunner().invoke(cli, ["import", "rosbag", "--help"])
    assert r.exit_code == 0
    for word in ("ROS 1 .bag", "MCAP", "header.stamp", "--joints NAME1,NAME2", "--force"):
        assert word in r.output
