"""fit_plane on corners projected through a known camera and rig pose."""

import numpy as np
import pytest

from scara_view.calibration.plane import board_to_world_points, fit_plane
from scara_view.calibration.targets import board_corners
from scara_view.session import TargetSpec

from ._calib_synth import fisheye_camera, pinhole_camera, rig_pose, workspace_points

M = np.array([[1.0, 0.0, -220.0], [0.0, -1.0, 470.0]])
SPEC = TargetSpec("charuco", (11, 8), 40.0, 30.0, "DICT_4X4_100", M)


def _photo(camera, noise=0.1, seed=0):
    R, t = rig_pose()
    world = board_to_world_points(M, board_corners(SPEC))
    Xc = np.column_stack([world, np.zeros(len(world))]) @ R.T + t
    uv = camera.rays_to_pixel(Xc)
    uv += np.random.default_rng(seed).normal(0, noise, uv.shape)
    return world, uv, R, t


def _workspace_error(camera, plane, R, t, offset):
    P = workspace_points()
    Xc = np.column_stack([P, np.full(len(P), offset)]) @ R.T + t
    px = camera.rays_to_pixel(Xc)
    ok = camera.in_view(px) & (Xc[:, 2] > 0)
    return np.linalg.norm(plane.pixel_to_world(camera, px[ok]) - P[ok], axis=1)


@pytest.mark.parametrize("make", [fisheye_camera, pinhole_camera])
@pytest.mark.parametrize("offset", [0.0, 15.0])
def test_marker_plane_over_the_workspace(make, offset):
    cam = make((1280, 960))
    world, uv, R, t = _photo(cam)
    res = fit_plane(cam, world, uv, offset)
    err = _workspace_error(cam, res.plane, R, t, offset)
    assert len(err) > 200
    assert err.max() < 1.0
    assert res.rms_mm < 0.6 and res.inliers.all()
    assert res.plane.rms_mm == pytest.approx(res.rms_mm)
    np.testing.assert_allclose(res.camera_centre, -R.T @ t, atol=3.0)
    if offset:
        # ignoring the offset would be wrong by far more than the fit error
        assert _workspace_error(cam, res.target_plane, R, t, offset).mean() > 5.0


def test_homography_method_fits_too():
    cam = pinhole_camera((1280, 960))
    world, uv, R, t = _photo(cam)
    res = fit_plane(cam, world, uv, 15.0, method="homography")
    err = _workspace_error(cam, res.plane, R, t, 15.0)
    assert np.median(err) < 1.0
    with pytest.raises(ValueError, match="pose, homography"):
        fit_plane(cam, world, uv, method="affine")


def test_wrong_corners_are_outliers():
    cam = fisheye_camera((1280, 960))
    world, uv, R, t = _photo(cam)
    uv[[3, 17, 40]] += [[25.0, 0.0], [0.0, -30.0], [12.0, 12.0]]
    res = fit_plane(cam, world, uv)
    assert not res.inliers[[3, 17, 40]].any() and res.inliers.sum() == len(uv) - 3
    assert _workspace_error(cam, res.plane, R, t, 0.0).max() < 1.0
    assert any("left out" in w for w in res.warnings)


def test_degenerate_fits_say_why():
    cam = pinhole_camera((1280, 960))
    world, uv, _, _ = _photo(cam)
    with pytest.raises(ValueError, match="at least 6"):
        fit_plane(cam, world[:4], uv[:4])
    row = np.abs(world[:, 1] - world[0, 1]) < 1e-9  # one row of corners
    with pytest.raises(ValueError, match="collinear"):
        fit_plane(cam, world[row], uv[row])


def test_board_to_world():
    b = np.array([[40.0, 40.0, 0.0], [80.0, 40.0, 0.0]])
    np.testing.assert_allclose(board_to_world_points(M, b), [[-180.0, 430.0], [-140.0, 430.0]])
