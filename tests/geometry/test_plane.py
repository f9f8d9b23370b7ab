"""The marker plane: homography from a pose, world -> pixel -> world round trips."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scara_view.geometry import CameraModel, PlaneHomography, apply_homography, homography_from_pose

W, H = 1920, 1440
FISHEYE = CameraModel("fisheye", [[640.0, 0, 961.3], [0, 638.5, 718.9], [0, 0, 1]],
                      [-0.021, 0.0042, -0.0031, 0.00047], (W, H))
# A wide pinhole lens whose model stays one-to-one over the whole image (the fold of its
# radial factor lies beyond the image corners), as a good calibration gives.
PINHOLE = CameraModel("pinhole", [[1000.0, 0, 958.2], [0, 1001.5, 722.4], [0, 0, 1]],
                      [-0.12, 0.03, 4e-4, -3e-4, -0.004], (W, H))


def look_at(C, target, up=(0.0, 0.0, 1.0)):
    """World -> camera rotation and translation of a camera at C looking at target."""
    C, target, up = (np.asarray(v, dtype=np.float64) for v in (C, target, up))
    z = target - C
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    return R, -R @ C


# The paper's rig: camera 260 mm behind and 190 mm above the base marker, looking along +y.
R_RIG, T_RIG = look_at([0.0, -260.0, 190.0], [0.0, 250.0, 0.0])
PLANE = PlaneHomography(homography_from_pose(R_RIG, T_RIG))


def test_homography_matches_projection():
    rng = np.random.default_rng(0)
    XY = rng.uniform(-600, 600, (50, 2))
    for offset in (0.0, 12.5):
        Hm = homography_from_pose(R_RIG, T_RIG, offset)
        P = (R_RIG @ np.c_[XY, np.full(50, offset)].T).T + T_RIG
        np.testing.assert_allclose(apply_homography(Hm, XY), P[:, :2] / P[:, 2:], atol=1e-13)


world = st.tuples(st.floats(-610, 610), st.floats(-610, 610))


@pytest.mark.parametrize("cam", [FISHEYE, PINHOLE], ids=["fisheye", "pinhole"])
@settings(max_examples=200, deadline=None)
@given(pts=st.lists(world, min_size=1, max_size=20))
def test_world_pixel_world(cam, pts):
    XY = np.array(pts)
    uv = PLANE.world_to_pixel(cam, XY)
    seen = cam.in_view(uv, margin=1.0)
    back = PLANE.pixel_to_world(cam, uv[seen])
    np.testing.assert_allclose(back, XY[seen], rtol=0, atol=1e-9)


def test_the_arm_is_in_view_of_the_rig():
    """Sanity of the test rig: the arm's reach in front of the camera is mostly seen."""
    corner = np.array([[0.0, 0.0]])
    assert PINHOLE._distorted_radius(corner)[0] < PINHOLE.distorted_radius_limit()
    XY = np.stack(np.meshgrid(np.linspace(-600, 600, 25), np.linspace(50, 600, 12)), -1).reshape(-1, 2)
    assert FISHEYE.in_view(PLANE.world_to_pixel(FISHEYE, XY)).mean() > 0.9
    assert PINHOLE.in_view(PLANE.world_to_pixel(PINHOLE, XY)).mean() > 0.4


def test_sign_of_the_matrix_does_not_matter():
    neg = PlaneHomography(-PLANE.world_to_normalized)
    XY = np.array([[0.0, 300.0], [100.0, 50.0]])
    np.testing.assert_allclose(neg.world_to_pixel(FISHEYE, XY), PLANE.world_to_pixel(FISHEYE, XY))


def test_points_behind_the_camera_are_nan():
    XY = np.array([[0.0, -400.0], [0.0, 300.0]])  # the first lies behind the camera (y < -260)
    uv = PLANE.world_to_pixel(FISHEYE, XY)
    assert np.isnan(uv[0]).all() and np.isfinite(uv[1]).all()


def test_nan_in_nan_out_and_shapes():
    out = apply_homography(np.eye(3).tolist(), np.array([[np.nan, 1.0], [2.0, 3.0]]))
    assert np.isnan(out[0]).all()
    np.testing.assert_array_equal(out[1], [2.0, 3.0])
    assert PLANE.to_world(np.zeros((4, 5, 2))).shape == (4, 5, 2)
    assert PLANE.world_to_pixel(FISHEYE, np.zeros(2)).shape == (2,)


def test_to_world_inverts_to_normalized():
    XY = np.random.default_rng(2).uniform(-500, 500, (30, 2))
    np.testing.assert_allclose(PLANE.to_world(PLANE.to_normalized(XY)), XY, atol=1e-10)
    np.testing.assert_allclose(PLANE.normalized_to_world @ PLANE.world_to_normalized, np.eye(3),
                               atol=1e-12)


@pytest.mark.parametrize("H", [np.zeros((3, 3)), np.ones((3, 3)), np.eye(2),
                               np.full((3, 3), np.nan)])
def test_invalid_homography(H):
    with pytest.raises(ValueError, match="world_to_normalized"):
        PlaneHomography(H)
