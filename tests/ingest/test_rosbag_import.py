"""`import_rosbag` on real bags written by rosbags: the session that comes out is the one that went in."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from scara_view.ingest import import_rosbag
from scara_view.pipeline.replay import build_pipelines, replay
from scara_view.pipeline.spec import parse_pipeline
from scara_view.session import Session, SessionError

from ._bagwriter import ENCODER_TAIL_S, JOINTS, KINDS, write_bag
from .conftest import N_FRAMES

JOINT_ARG = ",".join(JOINTS)


def _import(bag, out, **kw):
    kw.setdefault("joints", JOINT_ARG)
    return import_rosbag(bag, out, **kw)


def assert_same_session(orig: Session, got: Session, n: int):
    assert len(got) == n
    for a, b in zip(orig.files[:n], got.files, strict=True):
        assert (orig.frames_dir / a).read_bytes() == (got.frames_dir / b).read_bytes()
        assert b.endswith(".jpg")
    # frames.csv is relative to the first frame, whose time in the demo is 0
    np.testing.assert_array_equal(got.times, orig.times[:n] - orig.times[0])
    sent = orig.encoders.t <= orig.times[n - 1] + ENCODER_TAIL_S
    np.testing.assert_array_equal(got.encoders.t, orig.encoders.t[sent] - orig.times[0])
    np.testing.assert_allclose(got.encoders.joints, orig.encoders.joints[sent], rtol=0, atol=1e-15)
    assert got.camera == orig.camera
    assert got.camera.model == orig.manifest.camera_model


@pytest.mark.parametrize("kind", KINDS)
def test_each_kind_of_bag_imports_to_the_original_session(demo, bags, kind, tmp_path):
    res = _import(bags[kind], tmp_path / "out", manifest=demo)
    got = Session(tmp_path / "out")
    assert_same_session(Session(demo), got, N_FRAMES)
    assert res.frames == N_FRAMES and res.frame_formats == {".jpg": N_FRAMES}
    assert res.kind.startswith("ROS 1" if kind == "ros1" else "ROS 2")
    assert res.problems == [] and res.warnings == []
    # the manifest is the rig's, with where it came from
    m, dm = got.manifest, Session(demo).manifest
    assert m.markers == dm.markers and m.link_lengths_mm == dm.link_lengths_mm
    assert m.plane_target == dm.plane_target
    assert m.name == "out" and str(bags[kind].name) in m.description
    assert "/camera/image_raw/compressed" in m.description
    assert "# board coordinates (mm)" in (tmp_path / "out/session.toml").read_text()  # comments kept
    # nothing is left beside OUT
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.parametrize("kind", ["mcap", "sqlite3"])
def test_the_bare_storage_file_of_a_ros2_bag_imports_too(demo, bags, kind, tmp_path):
    (store,) = [p for p in bags[kind].iterdir() if p.suffix in (".mcap", ".db3")]
    res = _import(store, tmp_path / "out", manifest=demo)
    assert res.kind == ("MCAP file" if kind == "mcap" else "ROS 2 sqlite3 file")
    assert_same_session(Session(demo), Session(tmp_path / "out"), N_FRAMES)


@pytest.mark.parametrize("kind,compress", [("ros1", "lz4"), ("ros1", "bz2"), ("mcap", "message"),
                                            ("sqlite3", "file")])
def test_compressed_bags(demo, tmp_path, kind, compress):
    bag = write_bag(demo, tmp_path, kind, frames=2, compress=compress)
    _import(bag, tmp_path / "out", manifest=demo)
    assert_same_session(Session(demo), Session(tmp_path / "out"), 2)


def test_a_file_named_otherwise_is_read_by_its_bytes(demo, bags, tmp_path):
    odd = tmp_path / "run.bag.active"
    shutil.copy(bags["ros1"], odd)
    res = _import(odd, tmp_path / "out", manifest=demo)
    assert res.kind == "ROS 1 bag" and res.frames == N_FRAMES


def _replayed(session: Session, stop: int):
    pipes = build_pipelines(session, [parse_pipeline("contour+kalman")])
    res = replay(session, pipes, stop=stop)
    return res.traces[0].arrays()["joints"], res.encoder


@pytest.mark.parametrize("kind", ["ros1", "mcap"])
def test_replay_of_the_import_gives_the_original_angles_and_errors(demo, bags, kind, tmp_path):
    """The joint angles replay computes, and the encoders they are compared with, are the original's."""
    _import(bags[kind], tmp_path / "out", manifest=demo)
    shutil.copy(demo / "calibration" / "plane.yaml", tmp_path / "out" / "calibration")
    est_a, enc_a = _replayed(Session(demo), N_FRAMES)
    est_b, enc_b = _replayed(Session(tmp_path / "out"), N_FRAMES)
    assert np.isfinite(est_a).sum() >= 4
    np.testing.assert_array_equal(est_a, est_b)
    np.testing.assert_array_equal(enc_a, enc_b)


def test_without_manifest_the_contract_example_comes_with_a_line_to_edit(bags, tmp_path):
    res = _import(bags["mcap"], tmp_path / "out")
    text = (tmp_path / "out/session.toml").read_text()
    assert text.startswith("# Written by scara-view from the session contract's example values")
    assert "Edit [arm] link_lengths_mm" in text
    assert any("edit it to match yours" in n for n in res.notes)
    m = Session(tmp_path / "out").manifest
    assert m.camera_model == "fisheye" and m.name == "out"


def test_topics_are_found_when_the_bag_has_one_of_each(bags, tmp_path):
    res = import_rosbag(bags["mcap"], tmp_path / "out", joints=JOINT_ARG)
    assert (res.image_topic, res.joint_topic, res.camera_info_topic) == (
        "/camera/image_raw/compressed", "/joint_states", "/camera/camera_info")
    assert sum("not given: using" in n for n in res.notes) == 3


def test_two_joint_names_need_no_joints_option(demo, tmp_path):
    bag = write_bag(demo, tmp_path, "mcap", frames=2, joints=("a", "b"))
    # the writer adds a third joint ("gripper"): the names must be given
    with pytest.raises(SessionError, match=r"--joints NAME1,NAME2 is needed: /joint_states names 3 "
                       r"joints \(gripper, b, a\)"):
        import_rosbag(bag, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    res = import_rosbag(bag, tmp_path / "out", joints="a,b")
    assert res.joints == ("a", "b")


def test_joint_order_follows_the_names_not_the_message(demo, tmp_path):
    bag = write_bag(demo, tmp_path, "ros1", frames=2)
    import_rosbag(bag, tmp_path / "swapped", joints=f"{JOINTS[1]},{JOINTS[0]}", manifest=demo)
    orig, got = Session(demo).encoders, Session(tmp_path / "swapped").encoders
    np.testing.assert_allclose(got.joints, orig.joints[: len(got), ::-1], atol=1e-15)
    assert len(got) > 40


def test_start_and_duration_cut_frames_and_keep_the_encoders_around_them(demo, tmp_path):
    bag = write_bag(demo, tmp_path, "mcap", frames=10)
    orig = Session(demo)
    # demo frames are ~2 s apart; the bag starts with encoder samples at t = -0.25 s
    res = import_rosbag(bag, tmp_path / "out", joints=JOINT_ARG, manifest=demo,
                        start=0.25 + 3.0, duration=4.0)
    got = Session(tmp_path / "out")
    want = (orig.times[:10] >= 3.0) & (orig.times[:10] < 7.0)
    assert len(got) == want.sum() == res.frames == 2
    np.testing.assert_allclose(got.times, orig.times[:10][want] - orig.times[:10][want][0],
                               atol=1e-9)
    assert got.encoders.covers(got.times).all()
    assert not np.isnan(got.encoder_angles()).any()
    np.testing.assert_allclose(got.encoder_angles(), orig.encoder_angles()[:10][want], atol=1e-12)
    assert "bag time 3.25 s to 7.25" in got.manifest.description


def test_an_existing_out_needs_force_and_is_replaced_whole(bags, demo, tmp_path):
    out = tmp_path / "out"
    _import(bags["mcap"], out, manifest=demo)
    (out / "frames" / "stale.jpg").write_bytes(b"old")
    with pytest.raises(SessionError, match="already exists; use --force"):
        _import(bags["mcap"], out, manifest=demo)
    assert (out / "frames" / "stale.jpg").exists()
    _import(bags["mcap"], out, manifest=demo, force=True)
    assert not (out / "frames" / "stale.jpg").exists() and len(Session(out)) == N_FRAMES
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_force_never_replaces_a_folder_that_is_not_a_session(bags, tmp_path):
    out = tmp_path / "home"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    with pytest.raises(SessionError, match="not a session folder"):
        _import(bags["mcap"], out, force=True)
    assert (out / "thesis.tex").read_text() == "precious"


def test_out_may_not_hold_the_bag(bags, tmp_path):
    out = tmp_path / "rig"
    out.mkdir()
    (out / "session.toml").write_text("")
    bag = shutil.copy(bags["ros1"], out / "run.bag")
    with pytest.raises(SessionError, match="holds the bag"):
        _import(bag, out, force=True)
    assert (out / "run.bag").exists()


def test_a_failure_midway_leaves_nothing_under_out(demo, bags, tmp_path, monkeypatch):
    from scara_view.session import writing

    calls = {"n": 0}
    real = writing.FrameWriter.add

    def add(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt  # what Ctrl-C does in the middle of the bag
        return real(self, *a, **k)

    monkeypatch.setattr(writing.FrameWriter, "add", add)
    with pytest.raises(KeyboardInterrupt):
        _import(bags["ros1"], tmp_path / "out", manifest=demo)
    assert list(tmp_path.iterdir()) == []


def test_a_stopped_import_is_a_partial_session_that_says_so(demo, bags, tmp_path):
    from scara_view.ingest import import_rosbag
    from scara_view.session import Session

    frames = {"n": 0}

    def stop_after_two_frames():
        frames["n"] = len(list((tmp_path / ".").glob(".out.partial-*/frames/*")))
        return frames["n"] >= 2

    res = import_rosbag(bags["mcap"], tmp_path / "out", manifest=demo, joints=JOINT_ARG,
                        should_stop=stop_after_two_frames)
    assert res.stopped and res.frames == 2
    s = Session(tmp_path / "out")  # a session every command reads
    assert len(s) == 2 and "PARTIAL" in s.manifest.description
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_ctrl_c_during_an_import_exits_130_with_a_partial_session(demo, bags, tmp_path):
    import os
    import subprocess
    import sys

    # A slow reader: the signal arrives while the bag is being read.
    script = (
        "import os, signal, sys, time\n"
        "from scara_view.ingest import topics\n"
        "real = topics.FrameTopic.take\n"
        "def take(self, *a, **k):\n"
        "    real(self, *a, **k)\n"
        "    if self.count == 2: os.kill(os.getpid(), signal.SIGINT)\n"
        "topics.FrameTopic.take = take\n"
        "from scara_view.cli.main import main\n"
        "sys.argv = ['scara-view', 'import', 'rosbag', sys.argv[1], sys.argv[2], '-q',"
        " '--manifest', sys.argv[3], '--joints', sys.argv[4]]\n"
        "main()\n")
    r = subprocess.run([sys.executable, "-c", script, str(bags["ros1"]), str(tmp_path / "out"),
                        str(demo), JOINT_ARG], capture_output=True, text=True, timeout=120,
                       env={**os.environ})
    assert r.returncode == 130, r.stderr
    assert "interrupted by SIGINT" in r.stderr and "first 2 frames" in r.stderr
    assert "Traceback" not in r.stderr
    assert len(list((tmp_path / "out" / "frames").iterdir())) == 2
