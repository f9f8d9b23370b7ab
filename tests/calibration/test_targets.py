"""Target detection on photos rendered through a known lens (see _calib_synth)."""

from dataclasses import replace

import numpy as np
import pytest

from scara_view.calibration.targets import (
    detect_target,
    likely_cause,
    orient_chessboard,
)
from scara_view.session import TargetSpec

from ._calib_synth import (
    calibration_poses,
    fisheye_camera,
    pinhole_camera,
    render,
    rot,
    true_corners,
)

CHARUCO = TargetSpec("charuco", (7, 5), 40.0, 30.0, "DICT_5X5_100")
CHESS = TargetSpec("chessboard", (8, 6), 40.0)
SIZE = (640, 480)


def _front(spec, camera, dist=700.0, spin=0.0):
    c = np.array([spec.squares[0] * spec.square_mm / 2, spec.squares[1] * spec.square_mm / 2, 0])
    if spec.kind == "chessboard":
        c[:2] -= spec.square_mm
    R = rot((0, 0, 1), spin) @ rot((1, 0, 0), 20)
    return R, np.array([0, 0, dist]) - R @ c


@pytest.mark.parametrize("make", [fisheye_camera, pinhole_camera])
def test_charuco_corners_are_subpixel(make):
    cam = make(SIZE)
    errs = []
    for R, t in calibration_poses(CHARUCO, cam, 5):
        det = detect_target(render(CHARUCO, cam, R, t), CHARUCO)
        if not det.ok:
            continue
        _, truth = true_corners(CHARUCO, cam, R, t)
        errs.append(det.image_points - truth[det.ids])
        np.testing.assert_allclose(det.object_points, true_corners(CHARUCO, cam, R, t)[0][det.ids])
    assert len(errs) >= 3
    e = np.linalg.norm(np.concatenate(errs), axis=1)
    assert np.sqrt(np.mean(e**2)) < 0.2 and e.max() < 1.0


def test_chessboard_and_its_half_turn():
    cam = pinhole_camera(SIZE)
    R, t = _front(CHESS, cam, spin=180.0)
    img = render(CHESS, cam, R, t)
    det = detect_target(img, CHESS)
    assert det.ok and len(det) == 7 * 5
    _, truth = true_corners(CHESS, cam, R, t)
    oriented = orient_chessboard(det, CHESS, truth[0] + (6.0, -4.0))
    assert np.abs(oriented.image_points - truth).max() < 0.3
    flipped = orient_chessboard(det, CHESS, truth[-1])
    assert np.abs(flipped.image_points[::-1] - truth).max() < 0.3


def test_unusable_photos_say_why():
    cam = pinhole_camera(SIZE)
    blank = np.full((SIZE[1], SIZE[0]), 128, np.uint8)
    assert "target not found" in detect_target(blank, CHESS).reason
    assert "no ArUco markers" in detect_target(blank, CHARUCO).reason
    R, t = _front(CHARUCO, cam)
    img = render(CHARUCO, cam, R, t)
    other_dict = TargetSpec("charuco", (7, 5), 40.0, 30.0, "DICT_6X6_250")
    det = detect_target(img, other_dict)
    assert not det.ok
    assert "'dictionary'" in likely_cause([det], other_dict)
    # A 5x3 board in the manifest, a 7x5 one in the photo: its ids 0-6 give corners, but only
    # without OpenCV's layout check; the flag is what lets calibrate name 'squares'
    # (tests/calibration/test_run.py).
    assert detect_target(img, CHARUCO).layout_checked
    too_small = TargetSpec("charuco", (5, 3), 40.0, 30.0, "DICT_5X5_100")
    det = detect_target(img, too_small)
    assert not det.layout_checked and det.marker_ids.max() >= 7
    # with no corners at all, the ids beyond a 5x3 board's 0-6 name the field
    cause = likely_cause([replace(det, reason="target not found")], too_small)
    assert "ids up to 16" in cause and "'squares'" in cause
    wrong_chess = TargetSpec("chessboard", (9, 6), 40.0)
    imgc = render(CHESS, cam, *_front(CHESS, cam))
    det = detect_target(imgc, wrong_chess)
    assert not det.ok and "'squares'" in likely_cause([det], wrong_chess)
    assert likely_cause([detect_target(imgc, CHESS)], CHESS) is None
