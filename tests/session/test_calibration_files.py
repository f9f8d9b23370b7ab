"""camera.yaml / plane.yaml: OpenCV 4.x %YAML:1.0 files read, written files read back, bad files named."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from scara_view.geometry import CameraModel, PlaneHomography
from scara_view.session import SessionError
from scara_view.session.calibration_files import read_camera, read_plane, write_camera, write_plane
from scara_view.session.handmade import CONTRACT_CAMERA_YAML, CONTRACT_PLANE_YAML


def test_reads_opencv4_yaml_with_quoted_model(tmp_path):
    (tmp_path / "camera.yaml").write_text(CONTRACT_CAMERA_YAML)
    cam = read_camera(tmp_path / "camera.yaml")
    assert cam.model == "fisheye" and cam.image_size == (64, 48)
    np.testing.assert_array_equal(cam.K, [[41, 0, 31.5], [0, 41, 23.5], [0, 0, 1]])
    np.testing.assert_array_equal(cam.D, [-0.03, 0.01, -0.004, 0.0005])
    assert cam.rms_px == 0.15
    (tmp_path / "plane.yaml").write_text(CONTRACT_PLANE_YAML)
    plane = read_plane(tmp_path / "plane.yaml")
    assert plane.world_to_normalized[1, 1] == -8.0e-04 and plane.rms_mm == 0.8


@pytest.mark.parametrize("model, D", [("fisheye", [-0.03, 0.01, -0.004, 0.0005]),
                                      ("pinhole", [-0.28, 0.09, 1e-3, -5e-4, -0.012])])
def test_write_read_round_trip(tmp_path, model, D):
    K = np.array([[1401.25, 0.5, 960.125], [0, 1399.75, 719.5], [0, 0, 1]])
    cam = CameraModel(model, K, D, (1920, 1440), 0.1234)
    write_camera(tmp_path / "calibration" / "camera.yaml", cam, extra={"views": 12})
    back = read_camera(tmp_path / "calibration" / "camera.yaml")
    assert back == cam and back.rms_px == 0.1234
    assert [p.name for p in (tmp_path / "calibration").iterdir()] == ["camera.yaml"]  # no temp left
    H = np.array([[1e-3, 2e-5, 0.01], [3e-6, -9e-4, 0.2], [1e-6, 4e-4, 1.0]])
    write_plane(tmp_path / "plane.yaml", PlaneHomography(H, 0.5))
    back = read_plane(tmp_path / "plane.yaml")
    np.testing.assert_array_equal(back.world_to_normalized, H)
    assert back.rms_mm == 0.5


class _CtrlC:
    """`extra` fields whose writing is interrupted after the first one (Ctrl-C)."""

    def items(self):
        yield "views_used", 12
        raise KeyboardInterrupt


@pytest.mark.parametrize("extra, error", [
    ({"views_used": 12, "broken": object()}, cv2.error),  # OpenCV cannot write the field
    (_CtrlC(), KeyboardInterrupt),
], ids=["failed", "interrupted"])
def test_an_existing_calibration_survives_a_write_that_stops_halfway(tmp_path, extra, error):
    (tmp_path / "camera.yaml").write_text(CONTRACT_CAMERA_YAML)
    (tmp_path / "plane.yaml").write_text(CONTRACT_PLANE_YAML)
    cam = CameraModel("pinhole", np.diag([900.0, 900.0, 1.0]), np.zeros(5), (640, 480), 0.3)
    with pytest.raises(error):
        write_camera(tmp_path / "camera.yaml", cam, extra=extra)
    with pytest.raises(error):
        write_plane(tmp_path / "plane.yaml", PlaneHomography(np.diag([1e-3, -1e-3, 1.0])),
                    extra=extra)
    assert (tmp_path / "camera.yaml").read_text() == CONTRACT_CAMERA_YAML
    assert (tmp_path / "plane.yaml").read_text() == CONTRACT_PLANE_YAML
    assert sorted(p.name for p in tmp_path.iterdir()) == ["camera.yaml", "plane.yaml"]


def test_unknown_rms_not_written(tmp_path):
    cam = CameraModel("fisheye", np.diag([100.0, 100.0, 1.0]), np.zeros(4), (64, 48))
    write_camera(tmp_path / "camera.yaml", cam)
    assert "rms_px" not in (tmp_path / "camera.yaml").read_text()
    assert np.isnan(read_camera(tmp_path / "camera.yaml").rms_px)


def test_model_missing_uses_default_or_coefficient_count(tmp_path):
    text = CONTRACT_CAMERA_YAML.replace('camera_model: "fisheye"\n', "")
    (tmp_path / "camera.yaml").write_text(text)
    assert read_camera(tmp_path / "camera.yaml").model == "fisheye"
    assert read_camera(tmp_path / "camera.yaml", default_model="pinhole").model == "pinhole"


BAD_CAMERA = {
    "model": ('camera_model: "fisheye"', 'camera_model: "omni"', ["camera_model", "omni"]),
    "no width": ("image_width: 64\n", "", ["image_width"]),
    "width text": ("image_width: 64", "image_width: wide", ["image_width", "positive integer"]),
    "no matrix": ("camera_matrix:", "camera_matrixx:", ["camera_matrix", "missing"]),
    "matrix shape": ("   rows: 3\n   cols: 3", "   rows: 1\n   cols: 9", ["camera_matrix", "3x3"]),
    "coefficient count": ("   cols: 4\n   dt: d\n   data: [ -3.0e-02, 1.0e-02, -4.0e-03, 5.0e-04 ]",
                          "   cols: 5\n   dt: d\n   data: [ -3.0e-02, 1.0e-02, -4.0e-03, 5.0e-04, 0 ]",
                          ["fisheye", "4 distortion coefficients"]),
    "not a camera matrix": ("0., 0., 1. ]", "0., 1., 1. ]", ["camera matrix", "fx"]),
    "rms text": ("rms_px: 0.15", "rms_px: good", ["rms_px", "number"]),
    "not yaml": (CONTRACT_CAMERA_YAML, "\x00\x01 garbage ::: [", ["camera.yaml"]),
    "empty": (CONTRACT_CAMERA_YAML, "", ["empty"]),
}


def assert_camera_error(path, words):
    """Reading `path` is a one-line SessionError naming the file and holding `words`."""
    with pytest.raises(SessionError) as info:
        read_camera(path)
    msg = str(info.value)
    assert path.name in msg and "\n" not in msg
    for w in words:
        assert w in msg, f"{w!r} not in {msg!r}"


@pytest.mark.parametrize("case", list(BAD_CAMERA), ids=list(BAD_CAMERA))
def test_bad_camera_yaml(tmp_path, case):
    old, new, words = BAD_CAMERA[case]
    assert old in CONTRACT_CAMERA_YAML
    (tmp_path / "camera.yaml").write_text(CONTRACT_CAMERA_YAML.replace(old, new))
    assert_camera_error(tmp_path / "camera.yaml", words)


@pytest.mark.parametrize("old, new, word", [
    ("world_to_normalized:", "homography:", "missing"),
    ("0., 4.0e-04, 1. ]", "0., 0., 0. ]", "singular"),
])
def test_bad_plane_yaml(tmp_path, old, new, word):
    (tmp_path / "plane.yaml").write_text(CONTRACT_PLANE_YAML.replace(old, new))
    with pytest.raises(SessionError, match=f"plane.yaml.*{word}"):
        read_plane(tmp_path / "plane.yaml")


def test_missing_file(tmp_path):
    with pytest.raises(SessionError, match="does not exist"):
        read_camera(tmp_path / "camera.yaml")


#: Mangled keys that OpenCV's own YAML parser (``cv2.FileStorage``) wrote past its buffers on:
#: forked processes that read this aborted with ``malloc(): invalid size`` (20 of 20 in a
#: loop; whether one does depends on its heap's layout), found by the fuzz tests.
HEAP_BREAKER = (CONTRACT_CAMERA_YAML.replace("   cols: 3", "   c?ols: 3", 1)
                .replace("   data: [ -3.0e-02", "   data[: [ -3.0e-02", 1))


def test_a_file_that_broke_opencvs_parser_is_an_error(tmp_path):
    (tmp_path / "camera.yaml").write_text(HEAP_BREAKER)
    with pytest.raises(SessionError, match="camera.yaml: 'camera_matrix' is not a valid"):
        read_camera(tmp_path / "camera.yaml")


def test_calibration_files_are_never_parsed_by_opencv(tmp_path, monkeypatch):
    """Reading must not go through cv2.FileStorage, whose parser a hostile file can make
    corrupt the heap; writing still does (our own values)."""
    real = cv2.FileStorage

    def storage(*args):
        if len(args) >= 2 and not args[1] & cv2.FILE_STORAGE_WRITE:
            raise AssertionError("cv2.FileStorage opened for reading")
        return real(*args)

    monkeypatch.setattr(cv2, "FileStorage", storage)
    cam = CameraModel("fisheye", np.diag([100.0, 100.0, 1.0]), np.zeros(4), (64, 48), 0.2)
    write_camera(tmp_path / "camera.yaml", cam)
    write_plane(tmp_path / "plane.yaml", PlaneHomography(np.diag([1e-3, -1e-3, 1.0]), 0.4))
    assert read_camera(tmp_path / "camera.yaml") == cam
    assert read_plane(tmp_path / "plane.yaml").rms_mm == 0.4
    (tmp_path / "camera.yaml").write_text(HEAP_BREAKER)
    with pytest.raises(SessionError):
        read_camera(tmp_path / "camera.yaml")


def test_fields_it_does_not_know_are_ignored_whatever_their_tags(tmp_path):
    extra = ("views_used: 12\n"
             "grid: !!opencv-nd-matrix\n   sizes: [ 2, 2 ]\n   dt: d\n   data: [ 1., 2., 3., 4. ]\n"
             "note: !custom-tag \"kept by someone else\"\n"
             "seq: !!opencv-seq [ 1, 2 ]\n")
    (tmp_path / "camera.yaml").write_text(CONTRACT_CAMERA_YAML + extra)
    assert read_camera(tmp_path / "camera.yaml").image_size == (64, 48)


@pytest.mark.parametrize("text, words", [
    (CONTRACT_CAMERA_YAML + "image_width: 65\n", ["duplicate", "image_width"]),
    (CONTRACT_CAMERA_YAML.replace("camera_matrix: !!opencv-matrix", "camera_matrix:"),
     ["'camera_matrix' is not an !!opencv-matrix"]),
    (CONTRACT_CAMERA_YAML.replace("   dt: d\n", "   dt: 3d\n", 1), ["camera_matrix", "dt"]),
    (CONTRACT_CAMERA_YAML.replace("   rows: 3", "   rows: 4", 1), ["camera_matrix", "4 x 3"]),
    (CONTRACT_CAMERA_YAML.replace("0., 0., 1. ]", "0., 0., 1e999 ]"), ["camera_matrix", "finite"]),
    (CONTRACT_CAMERA_YAML.replace("0., 0., 1. ]", "0., 0., " + "9" * 400 + " ]"),
     ["camera_matrix", "finite"]),
    (CONTRACT_CAMERA_YAML.replace("rms_px: 0.15", "rms_px: [ 0.15 ]"), ["rms_px", "number"]),
    ("- a\n- b\n", ["no top-level mapping"]),
    (CONTRACT_CAMERA_YAML.replace("image_width: 64", "image_width: " + "9" * 400),
     ["image_width", "positive integer", "up to"]),
    ("[" * 5000, ["camera.yaml"]),
])
def test_more_bad_camera_yaml(tmp_path, text, words):
    (tmp_path / "camera.yaml").write_text(text)
    assert_camera_error(tmp_path / "camera.yaml", words)


def test_not_utf8(tmp_path):
    (tmp_path / "camera.yaml").write_bytes(CONTRACT_CAMERA_YAML.encode("utf-16"))
    with pytest.raises(SessionError, match="camera.yaml: not UTF-8 text"):
        read_camera(tmp_path / "camera.yaml")


def test_a_huge_file_is_refused_before_it_is_read(tmp_path, monkeypatch):
    from scara_view.session import calibration_files

    monkeypatch.setattr(calibration_files, "MAX_FILE_BYTES", 1000)
    (tmp_path / "camera.yaml").write_text(CONTRACT_CAMERA_YAML + "# padding\n" * 200)
    assert_camera_error(tmp_path / "camera.yaml", ["bytes", "at most 1000"])
