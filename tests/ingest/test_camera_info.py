"""ROS camera_info YAML both ways, and the rules that turn a CameraInfo into the session's camera."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from scara_view.cli.main import cli
from scara_view.geometry.camera import CameraModel
from scara_view.ingest import (
    from_camera,
    import_camera_info,
    read_ros_yaml,
    ros_yaml_text,
    to_camera,
    write_ros_yaml,
)
from scara_view.ingest.camera_info import CameraInfoError, RosCameraInfo
from scara_view.session import Session, SessionError, read_camera
from scara_view.session.handmade import manifest_text

# What ROS's camera_calibration writes as ost.yaml after a fisheye calibration: this text is the
# output of Calibrator.lryaml() of the Debian package python3-camera-calibration 1.17.0, run on the
# numbers below; the layout is that of the ost.yaml files that calibrator leaves in real repositories.
OST_FISHEYE = """\
image_width: 1280
image_height: 720
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [712.40318,   0.     , 641.27734,
           0.     , 711.95862, 355.81207,
           0.     ,   0.     ,   1.     ]
distortion_model: equidistant
distortion_coefficients:
  rows: 1
  cols: 4
  data: [-0.013544, 0.052180, -0.061327, 0.024909]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1., 0., 0.,
         0., 1., 0.,
         0., 0., 1.]
projection_matrix:
  rows: 3
  cols: 4
  data: [712.40318,   0.     , 641.27734,   0.     ,
           0.     , 711.95862, 355.81207,   0.     ,
           0.     ,   0.     ,   1.     ,   0.     ]
"""
# The same calibrator, pinhole (plumb_bob, k3 fixed at 0 as it does by default).
OST_PINHOLE = """\
image_width: 1280
image_height: 720
camera_name: usb_cam
camera_matrix:
  rows: 3
  cols: 3
  data: [702.11873,   0.     , 639.50416,
           0.     , 701.80062, 361.4453 ,
           0.     ,   0.     ,   1.     ]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.301225, 0.091377, 0.000412, -0.000865, 0.000000]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1., 0., 0.,
         0., 1., 0.,
         0., 0., 1.]
projection_matrix:
  rows: 3
  cols: 4
  data: [610.22913,   0.     , 640.88241,   0.     ,
           0.     , 655.31078, 360.06129,   0.     ,
           0.     ,   0.     ,   1.     ,   0.     ]
"""
K_FISH = [[712.40318, 0, 641.27734], [0, 711.95862, 355.81207], [0, 0, 1]]
D_FISH = [-0.013544, 0.052180, -0.061327, 0.024909]


def _session(tmp_path, model: str | None = "fisheye", size=(1280, 720), name="s"):
    """A one-frame session of a given frame size; `model` None leaves [camera] model out."""
    root = tmp_path / name
    (root / "frames").mkdir(parents=True)
    cv2.imwrite(str(root / "frames" / "f0.png"), np.zeros((size[1], size[0], 3), np.uint8))
    text = manifest_text()
    if model is None:
        text = text.replace('model = "fisheye"', "")
    else:
        text = text.replace('model = "fisheye"', f'model = "{model}"')
    (root / "session.toml").write_text(text)
    return root


def _write(tmp_path, text, name="ost.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_ost_yaml_of_a_fisheye_calibration_imports_to_the_same_K_and_D(tmp_path):
    root = _session(tmp_path)
    res = import_camera_info(_write(tmp_path, OST_FISHEYE), root)
    cam = read_camera(root / "calibration" / "camera.yaml")
    assert cam.model == "fisheye" and cam.image_size == (1280, 720)
    np.testing.assert_array_equal(cam.K, K_FISH)  # every printed digit, nothing rounded
    np.testing.assert_array_equal(cam.D, D_FISH)
    assert res.notes == [] and res.distortion_model == "equidistant"
    assert Session(root).camera == cam


def test_ost_yaml_of_a_pinhole_calibration(tmp_path):
    root = _session(tmp_path, model="pinhole")
    import_camera_info(_write(tmp_path, OST_PINHOLE), root)
    cam = Session(root).camera
    assert cam.model == "pinhole"
    np.testing.assert_array_equal(cam.D, [-0.301225, 0.091377, 0.000412, -0.000865, 0.0])
    assert cam.K[1, 2] == 361.4453


def test_the_session_decides_the_lens_and_says_so(tmp_path):
    # some tools write plumb_bob for a 4-coefficient fisheye fit
    text = OST_FISHEYE.replace("equidistant", "plumb_bob")
    root = _session(tmp_path, model="fisheye")
    res = import_camera_info(_write(tmp_path, text), root)
    assert Session(root).camera.model == "fisheye"
    assert res.notes == ["distortion_model is plumb_bob but session.toml [camera] model = fisheye: "
                         "the coefficients are read as a fisheye lens"]
    # a session that states pinhole reads an equidistant file as pinhole, and says so
    root = _session(tmp_path, model="pinhole", name="p")
    res = import_camera_info(_write(tmp_path, OST_FISHEYE, "f.yaml"), root)
    assert Session(root).camera.model == "pinhole" and "read as a pinhole lens" in res.notes[0]


def test_a_session_that_states_no_model_follows_the_file(tmp_path):
    root = _session(tmp_path, model=None)
    res = import_camera_info(_write(tmp_path, OST_PINHOLE), root)
    assert read_camera(root / "calibration/camera.yaml").model == "pinhole"
    assert any('add model = "pinhole" under [camera]' in n for n in res.notes)


def test_coefficients_that_cannot_be_the_sessions_lens(tmp_path):
    root = _session(tmp_path, model="fisheye")
    with pytest.raises(SessionError, match=r"ost.yaml: has 5 distortion coefficients; a fisheye "
                       r"lens has 4"):
        import_camera_info(_write(tmp_path, OST_PINHOLE), root)
    assert not (root / "calibration" / "camera.yaml").exists()


def test_size_force_and_the_plane(tmp_path):
    root = _session(tmp_path, size=(640, 360))
    with pytest.raises(SessionError, match=r"is for 1280x720 images but the frames of .* are 640x360"):
        import_camera_info(_write(tmp_path, OST_FISHEYE), root)
    root = _session(tmp_path, name="ok")
    ost = _write(tmp_path, OST_FISHEYE)
    import_camera_info(ost, root)
    with pytest.raises(SessionError, match="camera.yaml: already exists; use --force"):
        import_camera_info(ost, root)
    (root / "calibration" / "plane.yaml").write_text("%YAML:1.0\n")
    assert import_camera_info(ost, root, force=True).notes == []  # same camera: the plane still fits
    other = _write(tmp_path, OST_FISHEYE.replace("712.40318", "700.0"), "other.yaml")
    res = import_camera_info(other, root, force=True)
    assert res.replaced and any("plane.yaml was fitted with another camera" in n for n in res.notes)


@pytest.mark.parametrize("text,note", [
    # OpenCV FileStorage flavour: %YAML:1.0 header and !!opencv-matrix tags
    ("%YAML:1.0\nimage_width: 1280\nimage_height: 720\ncamera_matrix: !!opencv-matrix\n  rows: 3\n"
     "  cols: 3\n  dt: d\n  data: [712.40318, 0, 641.27734, 0, 711.95862, 355.81207, 0, 0, 1]\n"
     "distortion_model: equidistant\ndistortion_coefficients: !!opencv-matrix\n  rows: 1\n  cols: 4\n"
     "  dt: d\n  data: [-0.013544, 0.052180, -0.061327, 0.024909]\n", None),
    # bare lists, the misspelt key, the model under camera_model
    ("image_width: 1280\nimage_height: 720\ncamera_model: equidistant\ncamera_matrix: "
     "[[712.40318, 0, 641.27734], [0, 711.95862, 355.81207], [0, 0, 1]]\n"
     "distortion_coefficents: [-0.013544, 0.052180, -0.061327, 0.024909]\n", "misspelt"),
])
def test_files_of_other_writers_are_read(tmp_path, text, note):
    info, notes = read_ros_yaml(_write(tmp_path, text))
    cam, _ = to_camera(info)
    assert cam.model == "fisheye"
    np.testing.assert_array_equal(cam.K, K_FISH)
    np.testing.assert_array_equal(cam.D, D_FISH)
    assert (note is None and notes == []) or any(note in n for n in notes)


def test_no_distortion_model_is_plumb_bob_as_ros_reads_it(tmp_path):
    text = "\n".join(line for line in OST_PINHOLE.splitlines() if "distortion_model" not in line)
    info, notes = read_ros_yaml(_write(tmp_path, text))
    assert info.distortion_model == "plumb_bob" and "read as plumb_bob" in notes[0]


@pytest.mark.parametrize("edit,match", [
    (lambda t: t.replace("camera_matrix:", "cam_matrix:"), "missing required field 'camera_matrix'"),
    (lambda t: t.replace("cols: 4\n  data: [-0.0", "cols: 5\n  data: [-0.0"),
     r"'distortion_coefficients': rows x cols = 1 x 5 but data has 4 values"),
    (lambda t: t.replace("image_width: 1280", "image_width: wide"), "'image_width' must be a positive"),
    (lambda t: t.replace("0.052180", "nan"), "'distortion_coefficients' has values that are not finite"),
    (lambda t: "camera_matrix: [1, 2\n", "not valid YAML"),
    (lambda t: "- just\n- a list\n", "not a camera_info YAML"),
])
def test_broken_files_name_the_field(tmp_path, edit, match):
    p = _write(tmp_path, edit(OST_FISHEYE))
    with pytest.raises(SessionError, match=match) as e:
        read_ros_yaml(p)
    assert str(e.value).startswith(str(p)) and "\n" not in str(e.value)


CAMERAS = [
    CameraModel("fisheye", [[589.3487969402619, 0.0, 482.386508082474], [0, 589.5201552321748,
                357.07005907802244], [0, 0, 1]], [0.023261522499626625, -0.015016150105087027,
                0.015147088623249878, -0.007684019075918322], (960, 720)),
    CameraModel("pinhole", [[702.1, 0.3, 639.5], [0, 701.8, 361.4], [0, 0, 1]],
                [-0.3, 0.09, 4e-4, -8e-4, 0.01], (1280, 720)),
    CameraModel("pinhole", [[702.1, 0, 639.5], [0, 701.8, 361.4], [0, 0, 1]],
                [-0.3, 0.09, 4e-4, -8e-4, 0.01, 0.1, 0.02, 0.003], (1280, 720)),
]


@pytest.mark.parametrize("cam", CAMERAS, ids=["fisheye", "plumb_bob", "rational_polynomial"])
def test_written_ros_yaml_reads_back_to_the_same_camera(tmp_path, cam):
    p = tmp_path / "out.yaml"
    write_ros_yaml(p, from_camera(cam, "scara_cam"))
    info, notes = read_ros_yaml(p)
    back, more = to_camera(info)
    assert notes == [] and more == []
    assert back == cam  # exact: full precision, not the calibrator's 5 digits
    want = {"fisheye": "equidistant", 5: "plumb_bob", 8: "rational_polynomial"}
    assert info.distortion_model == want["fisheye" if cam.model == "fisheye" else cam.D.size]


def test_written_ros_yaml_has_camera_calibrations_layout():
    from ruamel.yaml import YAML

    text = ros_yaml_text(from_camera(CAMERAS[0], "narrow_stereo"))
    doc = YAML(typ="safe").load(text)
    assert list(doc) == ["image_width", "image_height", "camera_name", "camera_matrix",
                         "distortion_model", "distortion_coefficients", "rectification_matrix",
                         "projection_matrix"]
    for key, shape in [("camera_matrix", (3, 3)), ("distortion_coefficients", (1, 4)),
                       ("rectification_matrix", (3, 3)), ("projection_matrix", (3, 4))]:
        assert (doc[key]["rows"], doc[key]["cols"]) == shape and len(doc[key]["data"]) == np.prod(shape)
    # a fisheye's P is [K | 0], as the calibrator writes it at alpha 0
    np.testing.assert_array_equal(np.reshape(doc["projection_matrix"]["data"], (3, 4))[:, :3],
                                  CAMERAS[0].K)
    assert doc["rectification_matrix"]["data"] == [1, 0, 0, 0, 1, 0, 0, 0, 1]


def test_pinhole_P_is_the_optimal_new_camera_matrix():
    cam = CAMERAS[1]
    info = from_camera(cam)
    newK, _ = cv2.getOptimalNewCameraMatrix(cam.K, cam.D, cam.image_size, 0.0)
    np.testing.assert_allclose(info.P[:, :3], newK)
    assert not info.P[:, 3].any()


def _info(**kw):
    base = dict(width=64, height=48, distortion_model="equidistant", D=np.zeros(4),
                K=np.array([[30.0, 0, 32], [0, 30, 24], [0, 0, 1]]))
    base.update(kw)
    return RosCameraInfo(**base)


def test_camera_info_rules():
    with pytest.raises(CameraInfoError, match="K is all zero"):
        to_camera(_info(K=np.zeros((3, 3))))
    with pytest.raises(CameraInfoError, match="distortion_model 'mei' is not one scara-view knows"):
        to_camera(_info(distortion_model="mei"))
    cam, notes = to_camera(_info(distortion_model="mei"), "fisheye")
    assert cam.model == "fisheye" and "distortion_model is mei" in notes[0]
    cam, notes = to_camera(_info(D=np.array([0.1, 0.2, 0.3, 0.4, 0.0])))  # a driver's padded D
    np.testing.assert_array_equal(cam.D, [0.1, 0.2, 0.3, 0.4])
    assert notes == ["5 coefficients, the last 1 zero: kept k1..k4"]
    cam, notes = to_camera(_info(distortion_model="plumb_bob", D=np.zeros(0)))
    assert cam.D.size == 5 and "ideal pinhole" in notes[0]
    cam, notes = to_camera(_info(binning=(2, 2)))
    assert cam.image_size == (32, 24) and cam.K[0, 0] == 15 and cam.K[1, 2] == 12
    cam, notes = to_camera(_info(roi=(8, 4, 32, 24)))
    assert cam.image_size == (32, 24) and (cam.K[0, 2], cam.K[1, 2]) == (24, 20)
    _, notes = to_camera(_info(R=np.diag([1.0, -1.0, -1.0])))
    assert any("ignores R and P" in n for n in notes)


def test_cli_import_camera_info(tmp_path):
    root = _session(tmp_path)
    ost = _write(tmp_path, OST_FISHEYE)
    r = CliRunner().invoke(cli, ["import", "camera-info", str(ost), str(root)])
    assert r.exit_code == 0, r.output
    assert "fisheye 1280x720" in r.output and "(distortion_model equidistant)" in r.output
    assert "fx 712.40318  fy 711.95862  cx 641.27734  cy 355.81207" in r.output
    assert "D  -0.013544  0.05218  -0.061327  0.024909" in r.output
    r = CliRunner().invoke(cli, ["import", "camera-info", str(ost), str(root)])
    assert r.exit_code == 2 and "use --force" in r.output and "Traceback" not in r.output
    assert len(r.output.strip().splitlines()) == 1
