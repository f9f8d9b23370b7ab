"""`scara-view calibrate` on the project's simulator sessions, checked against their truth."""

import csv
import shutil

import numpy as np
import pytest
import rerun as rr
from click.testing import CliRunner

from scara_view import simulate
from scara_view.calibration.log import blueprint, log_calibration
from scara_view.calibration.run import calibrate_session
from scara_view.cli.main import cli
from scara_view.session import Session, SessionError
from scara_view.session.calibration_files import read_camera, read_plane

SIZE = (1280, 960)


def _sim(root, **kw):
    kw.setdefault("n_intrinsics", 10)
    return simulate.write_session(root, n_frames=2, size=SIZE, image_format="png", **kw)


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    """Fisheye + ChArUco (calibrated by the CLI), and plane-only variants that reuse its camera."""
    base = tmp_path_factory.mktemp("calib")
    fish = _sim(base / "fish", seed=11)
    res = CliRunner().invoke(cli, ["calibrate", str(fish), "-q", "--save",
                                   str(base / "fish.rrd"), "--ros-yaml", str(base / "ost.yaml")])
    assert res.exit_code == 0, res.output
    out = {"fish": fish, "fish_output": res.output, "fish_rrd": base / "fish.rrd",
           "fish_ost": base / "ost.yaml"}
    for name, kw in [("offset", dict(plane_offset_mm=15.0)),
                     ("chess", dict(plane_target_kind="chessboard"))]:
        s = _sim(base / name, seed=12, n_intrinsics=0, **kw)
        shutil.copy(fish / "calibration" / "camera.yaml", s / "calibration" / "camera.yaml")
        out[name] = s
    out["pinhole"] = _sim(base / "pinhole", seed=13, lens="pinhole", plane_offset_mm=15.0)
    return out


def _intrinsics_error(root):
    cam, true = read_camera(root / "calibration/camera.yaml"), read_camera(root / "truth/camera.yaml")
    K, Kt = cam.K, true.K
    return (abs(K[0, 0] / Kt[0, 0] - 1), abs(K[1, 1] / Kt[1, 1] - 1),
            np.abs(K[:2, 2] - Kt[:2, 2]).max(), cam.rms_px)


def _plane_errors(root):
    """World mm errors of the true marker pixels and of a grid over the arm's reach."""
    s = Session(root)
    cam, plane = s.camera, s.plane
    errs = []
    with open(root / "truth/frames.csv") as fh:
        for row in csv.DictReader(fh):
            for m in ("base", "elbow", "tip"):
                if row[f"u_{m}"] == "":
                    continue
                uv = np.array([[float(row[f"u_{m}"]), float(row[f"v_{m}"])]])
                if cam.in_view(uv)[0]:
                    xy = np.array([float(row[f"x_{m}"]), float(row[f"y_{m}"])])
                    errs.append(np.linalg.norm(plane.pixel_to_world(cam, uv)[0] - xy))
    tc, tp = read_camera(root / "truth/camera.yaml"), read_plane(root / "truth/plane.yaml")
    reach = sum(s.manifest.link_lengths_mm)
    X, Y = np.meshgrid(np.arange(-reach, reach + 1, 25.0), np.arange(-60.0, reach + 1, 25.0))
    P = np.stack([X.ravel(), Y.ravel()], 1)
    P = P[np.hypot(P[:, 0], P[:, 1]) <= reach]
    px = tp.world_to_pixel(tc, P)  # truth: the marker plane, offset included
    ok = tc.in_view(px, margin=1)
    grid = np.linalg.norm(plane.pixel_to_world(cam, px[ok]) - P[ok], axis=1)
    return np.array(errs), grid


def test_fisheye_intrinsics_match_the_truth(sessions):
    fx, fy, c, rms = _intrinsics_error(sessions["fish"])
    assert fx < 0.005 and fy < 0.005 and c < 2.0 and rms < 0.5
    assert "RMS" in sessions["fish_output"] and "coverage" in sessions["fish_output"]


@pytest.mark.parametrize("name", ["fish", "offset", "chess"])
def test_marker_plane_within_a_millimetre(sessions, name):
    root = sessions[name]
    if name != "fish":
        run = calibrate_session(root)
        assert run.intrinsics is None and any("intrinsics" in s for s in run.skipped)
        assert run.plane is not None
    markers, grid = _plane_errors(root)
    assert len(markers) >= 3 and markers.max() < 1.0
    assert len(grid) > 300 and grid.max() < 1.0
    assert read_plane(root / "calibration/plane.yaml").rms_mm < 1.0


def test_pinhole_session_with_offset(sessions):
    root = sessions["pinhole"]
    run = calibrate_session(root)
    assert run.camera.model == "pinhole" and len(run.camera.D) == 5
    fx, fy, c, rms = _intrinsics_error(root)
    assert fx < 0.005 and fy < 0.005 and c < 2.0 and rms < 0.5
    markers, grid = _plane_errors(root)
    assert markers.max() < 1.0 and grid.max() < 1.0
    assert run.plane.offset_mm == 15.0


def test_ros_yaml_holds_the_calibrated_camera(sessions, tmp_path):
    from scara_view.ingest import import_camera_info, read_ros_yaml, to_camera

    cam = read_camera(sessions["fish"] / "calibration/camera.yaml")
    assert f"ROS camera_info: {sessions['fish_ost']} (the new fisheye camera)" in sessions["fish_output"]
    info, _ = read_ros_yaml(sessions["fish_ost"])
    assert info.distortion_model == "equidistant" and info.camera_name == "sim-i"
    assert to_camera(info)[0] == cam
    # and back into another session of the rig, through scara-view import camera-info
    other = shutil.copytree(sessions["offset"], tmp_path / "other")
    import_camera_info(sessions["fish_ost"], other, force=True)
    assert read_camera(other / "calibration/camera.yaml") == cam


def test_existing_files_need_force(sessions):
    root = sessions["fish"]
    before = (root / "calibration/camera.yaml").read_bytes()
    res = CliRunner().invoke(cli, ["calibrate", str(root), "--no-log"])
    assert res.exit_code == 2
    assert "already exist" in res.output and "--force" in res.output
    assert (root / "calibration/camera.yaml").read_bytes() == before
    with pytest.raises(SessionError, match="--force"):
        calibrate_session(root)


def test_plane_only_without_camera_says_what_is_missing(sessions, tmp_path):
    root = shutil.copytree(sessions["offset"], tmp_path / "s")
    for f in ("camera.yaml", "plane.yaml"):
        (root / "calibration" / f).unlink(missing_ok=True)
    with pytest.raises(SessionError, match="needs the camera"):
        calibrate_session(root)


def test_wrong_dictionary_is_named(sessions, tmp_path):
    root = shutil.copytree(sessions["fish"], tmp_path / "s")
    toml = root / "session.toml"
    toml.write_text(toml.read_text().replace('"DICT_5X5_100"', '"DICT_6X6_250"'))
    (root / "calibration/plane.png").unlink()
    res = CliRunner().invoke(cli, ["calibrate", str(root), "--force", "--no-log"])
    assert res.exit_code == 2
    assert "none of 10 photos" in res.output and "'dictionary'" in res.output


def test_wrong_squares_are_named(sessions, tmp_path):
    # 7x5 boards in the photos, 5x3 in the manifest: corners are found from ids 0-6, but they
    # never form the manifest's board, so nothing is calibrated on them.
    root = shutil.copytree(sessions["fish"], tmp_path / "s")
    toml = root / "session.toml"
    text = toml.read_text()
    assert text.count("squares = [7, 5]") == 1
    toml.write_text(text.replace("squares = [7, 5]", "squares = [5, 3]"))
    (root / "calibration/plane.png").unlink()
    before = (root / "calibration/camera.yaml").read_bytes()
    res = CliRunner().invoke(cli, ["calibrate", str(root), "--force", "--no-log"])
    assert res.exit_code == 2
    assert "do not form a 5x3 board" in res.output and "'squares'" in res.output
    assert "[calibration.intrinsics]" in res.output
    assert (root / "calibration/camera.yaml").read_bytes() == before


def test_mixed_sizes_and_no_photos(sessions, tmp_path):
    import cv2

    root = shutil.copytree(sessions["fish"], tmp_path / "s")
    photos = sorted((root / "calibration/intrinsics").iterdir())
    img = cv2.imread(str(photos[0]))
    cv2.imwrite(str(photos[0]), cv2.resize(img, (640, 480)))
    with pytest.raises(SessionError, match="must come from one camera"):
        calibrate_session(root, force=True)
    shutil.rmtree(root / "calibration/intrinsics")
    (root / "calibration/plane.png").unlink()
    with pytest.raises(SessionError, match="nothing to calibrate"):
        calibrate_session(root)


def _logged(reader, entity, column):
    (chunk,) = reader.stream().filter(content=entity).to_chunks()
    return chunk.to_record_batch().column(column).to_pylist()[0]


def test_rerun_log(sessions, tmp_path):
    import cv2
    from rerun.chunk import RrdReader

    from scara_view.calibration.log import RESIDUAL_SCALE

    rr.set_strict_mode(True)
    run = calibrate_session(sessions["fish"], force=True, write=False)
    rec = rr.RecordingStream("test-calibrate")
    rec.save(tmp_path / "c.rrd", default_blueprint=blueprint(run))
    log_calibration(rec, run)
    rec.flush()
    rec.disconnect()
    reader = RrdReader(tmp_path / "c.rrd")
    assert reader.blueprints()
    cam = run.camera
    fits = {f.name: f for f in run.intrinsics.views}
    assert len(fits) == len(run.photos) == 10
    for photo in run.photos:
        base = f"/calibration/intrinsics/{photo.stem}/raw"
        assert bytes(_logged(reader, f"{base}/image", "EncodedImage:blob")[0]) == photo.read_bytes()
        fit = fits[photo.name]
        # corners where they were found (Rerun's pixel centres are at +0.5)
        corners = np.array(_logged(reader, f"{base}/corners", "Points2D:positions"))
        np.testing.assert_allclose(corners - 0.5, fit.view.image_points, atol=1e-3)
        # arrows from where the fitted camera puts the corners, recomputed here with OpenCV
        proj, _ = cv2.fisheye.projectPoints(fit.view.object_points.reshape(-1, 1, 3), fit.rvec,
                                            fit.tvec, cam.K, cam.D)
        origins = np.array(_logged(reader, f"{base}/residuals", "Arrows2D:origins"))
        vectors = np.array(_logged(reader, f"{base}/residuals", "Arrows2D:vectors"))
        np.testing.assert_allclose(origins - 0.5, proj.reshape(-1, 2), atol=1e-3)
        np.testing.assert_allclose(origins + vectors / RESIDUAL_SCALE, corners, atol=1e-3)
    rms = np.array(_logged(reader, "/calibration/intrinsics/rms", "BarChart:values")[0]["buffer"])
    np.testing.assert_allclose(rms, [fits[p.name].rms_px for p in run.photos], rtol=1e-6)
    plane_corners = np.array(_logged(reader, "/calibration/plane/raw/corners", "Points2D:positions"))
    np.testing.assert_allclose(plane_corners - 0.5, run.plane.image_points, atol=1e-3)
    # the world axes start at the origin and point along +x and +y
    axes = _logged(reader, "/calibration/plane/raw/axes", "LineStrips2D:strips")
    ends = [np.array(a) - 0.5 for a in axes]
    for strip, d in zip(ends, ([100.0, 0.0], [0.0, 100.0]), strict=True):
        world = run.plane.plane.pixel_to_world(cam, strip[[0, -1]])
        np.testing.assert_allclose(world, [[0.0, 0.0], d], atol=0.05)

    paths = set(RrdReader(str(sessions["fish_rrd"])).store().schema().entity_paths())
    photo = run.photos[0].stem
    for p in (f"/calibration/intrinsics/{photo}/raw/image",
              f"/calibration/intrinsics/{photo}/raw/corners",
              f"/calibration/intrinsics/{photo}/raw/residuals",
              f"/calibration/intrinsics/{photo}/undistorted/image",
              "/calibration/plane/raw/target_grid", "/calibration/plane/raw/workspace",
              "/calibration/summary"):
        assert p in paths
