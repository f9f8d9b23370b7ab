"""`write_session` writes a session that the session reader accepts, with consistent truth."""

import csv

import numpy as np
import pytest

from scara_view.geometry import joint_angles
from scara_view.session import Session
from scara_view.session.calibration_files import read_camera, read_plane
from scara_view.simulate import write_session
from scara_view.simulate.rig import Rig, camera_model


def read_truth(root):
    with open(root / "truth" / "frames.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_session_opens_and_has_everything(sim_session):
    s = Session(sim_session)
    assert len(s) == 10
    assert s.image_size == (480, 360)
    assert s.manifest.camera_model == "fisheye" and s.manifest.fps == 0.5
    assert s.time_source == "frames.csv"
    assert np.all(np.diff(s.times) > 1.5)  # frames are seconds apart
    assert [m.role for m in s.markers] == ["base", "elbow", "tip"]
    assert len(s.intrinsics_photos()) == 2 and s.plane_photo() is not None
    assert s.camera is not None and s.plane is not None  # calibration="truth"
    frames = list(s.frames())
    assert all(f.ok and f.encoded is not None for f in frames)


def test_encoders_cover_the_frames_and_match_the_truth(sim_session):
    s = Session(sim_session)
    t0, t1 = s.encoders.span
    assert t0 < s.times[0] and t1 > s.times[-1]
    assert np.median(np.diff(s.encoders.t)) == pytest.approx(0.05)
    truth = read_truth(sim_session)
    q = np.array([[float(r["joint1"]), float(r["joint2"])] for r in truth])
    err = np.abs(s.encoder_angles() - q)
    # 2000 counts/rev quantize to 0.18 deg; interpolation between 20 Hz samples adds little.
    assert err.max() < np.deg2rad(0.2)


def test_annotations_follow_visible_markers(sim_session):
    s = Session(sim_session)
    truth = read_truth(sim_session)
    off = []
    for row in truth:
        ann = s.annotations.get(row["file"], {})
        for name in ("base", "elbow", "tip"):
            if row[f"visible_{name}"] == "1":
                true = np.array([float(row[f"u_{name}"]), float(row[f"v_{name}"])])
                off.append(np.linalg.norm(ann[name] - true))
            else:
                assert name not in ann
    assert len(off) >= 20
    # Clicks at 480x360: 0.6 px per axis (2 px for one in 16); seed 3 gives a median of
    # 0.8 px and at most 1.7 px. Human noise, not the truth copied.
    assert 0.4 < np.median(off) < 1.3 and max(off) < 3.0
    # Experiment i sweeps to +-90 degrees: some frames lose the tip.
    assert any(r["visible_tip"] == "0" for r in truth)


def test_truth_is_consistent_with_the_geometry(sim_session):
    cam = read_camera(sim_session / "truth" / "camera.yaml")
    plane = read_plane(sim_session / "truth" / "plane.yaml")
    for row in read_truth(sim_session):
        world = {n: np.array([float(row[f"x_{n}"]), float(row[f"y_{n}"])])
                 for n in ("base", "elbow", "tip")}
        j1, j2 = joint_angles(world["base"], world["elbow"], world["tip"])
        assert j1 == pytest.approx(float(row["joint1"]), abs=1e-5)
        assert j2 == pytest.approx(float(row["joint2"]), abs=1e-5)
        for n in ("base", "elbow", "tip"):
            if row[f"visible_{n}"] == "1":
                uv = np.array([[float(row[f"u_{n}"]), float(row[f"v_{n}"])]])
                # plane.yaml is the marker plane: pixels of centres map back to their world xy.
                np.testing.assert_allclose(plane.pixel_to_world(cam, uv)[0], world[n], atol=0.05)


def test_manifest_targets_and_distractors(sim_session):
    s = Session(sim_session)
    it, pt = s.manifest.intrinsics_target, s.manifest.plane_target
    assert (it.kind, it.squares, it.dictionary) == ("charuco", (7, 5), "DICT_5X5_100")
    assert pt.kind == "charuco" and pt.board_to_world.shape == (2, 3)
    rows = list(csv.DictReader(open(sim_session / "truth" / "distractors.csv")))
    assert {r["kind"] for r in rows} == {"tomato", "leaf"}


def test_refuses_to_overwrite_without_force(sim_session, tmp_path):
    with pytest.raises(FileExistsError, match="--force"):
        write_session(sim_session, n_frames=2, size=(64, 48))
    out = tmp_path / "again"
    write_session(out, n_frames=2, size=(64, 48), n_intrinsics=0)
    (out / "notes.txt").write_text("mine")
    write_session(out, n_frames=3, size=(64, 48), n_intrinsics=0, force=True,
                  image_format="png")
    assert len(Session(out)) == 3 and (out / "notes.txt").exists()
    assert not (out / "calibration" / "camera.yaml").exists()  # calibration="none"


def test_same_seed_same_session(tmp_path):
    kw = dict(experiment="wander", n_frames=3, size=(96, 72), n_intrinsics=1, seed=11)
    a = write_session(tmp_path / "a", **kw)
    b = write_session(tmp_path / "b", **kw)
    c = write_session(tmp_path / "c", **{**kw, "seed": 12})
    for rel in ("frames/frame_0002.jpg", "encoders.csv", "annotations.csv", "truth/frames.csv",
                "calibration/intrinsics/charuco_00.png", "calibration/plane.png"):
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel
    assert (a / "truth/frames.csv").read_bytes() != (c / "truth/frames.csv").read_bytes()


def test_plane_offset_and_chessboard(tmp_path):
    out = write_session(tmp_path / "s", n_frames=2, size=(160, 120), n_intrinsics=0,
                        plane_offset_mm=15.0, plane_target_kind="chessboard", lens="pinhole")
    m = Session(out).manifest
    assert m.camera_model == "pinhole"
    pt = m.plane_target
    assert pt.kind == "chessboard" and pt.marker_plane_offset_mm == 15.0
    assert pt.corner0_near_px is not None
    # The truth plane stays the marker plane Z = 0, not the target's.
    H = read_plane(out / "truth" / "plane.yaml").world_to_normalized
    H0 = Rig().world_to_normalized(0.0)
    np.testing.assert_allclose(H / H[2, 2], H0 / H0[2, 2], atol=1e-9)


def test_wide_lens_and_long_exposure(tmp_path):
    out = write_session(tmp_path / "w", experiment="wander", n_frames=3, size=(160, 120),
                        n_intrinsics=0, fov_deg=165.0, exposure_ms=200.0, joint_range_deg=(30, 30),
                        max_jump_deg=10.0)
    cam = read_camera(out / "truth" / "camera.yaml")
    assert cam.K[0, 0] < 0.6 * camera_model("fisheye", (160, 120)).K[0, 0]  # far wider
    s = Session(out)
    assert "165-degree fisheye" in s.manifest.description and "200 ms" in s.manifest.description
    truth = np.genfromtxt(out / "truth" / "frames.csv", delimiter=",", names=True)
    assert np.abs(np.degrees(truth["joint1"])).max() <= 30 + 1e-6


def test_bad_input_says_what_is_valid(tmp_path):
    with pytest.raises(ValueError, match="i, ii, iii, wander"):
        write_session(tmp_path / "x", experiment="iv")
    with pytest.raises(ValueError, match="none, truth"):
        write_session(tmp_path / "x", calibration="guess")
    assert not (tmp_path / "x").exists()
