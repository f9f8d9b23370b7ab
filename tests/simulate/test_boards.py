import cv2
import numpy as np
import pytest

from scara_view.session.manifest import TargetSpec
from scara_view.simulate import boards, plane_target
from scara_view.simulate.rig import Rig, camera_model

CHARUCO = TargetSpec("charuco", (7, 5), 40.0, 30.0, "DICT_5X5_100")


@pytest.mark.parametrize("lens", ["fisheye", "pinhole"])
def test_charuco_photo_corners_are_where_the_pose_projects_them(lens):
    """The contract's board coordinates: detected ids map to getChessboardCorners()."""
    cam = camera_model(lens, (960, 720))
    rng = np.random.default_rng(0)
    poses = boards.intrinsics_poses(cam, CHARUCO, 3, rng)
    assert len(poses) == 3
    det = cv2.aruco.CharucoDetector(boards.charuco_board(CHARUCO))
    pts = boards.board_points(CHARUCO)
    for R, t in poses:
        img = boards.render_board_photo(cam, R, t, CHARUCO, rng, **boards.photo_settings(rng))
        corners, ids, _, _ = det.detectBoard(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY))
        assert ids is not None and len(ids) >= 10
        uv = cam.rays_to_pixel(pts[ids.ravel()] @ R.T + t)
        err = np.linalg.norm(uv - corners.reshape(-1, 2), axis=1)
        assert np.median(err) < 0.2


def test_intrinsics_poses_cover_the_image():
    cam = camera_model("fisheye", (960, 720))
    poses = boards.intrinsics_poses(cam, CHARUCO, 14, np.random.default_rng(2))
    assert len(poses) == 14
    uv = np.concatenate([cam.rays_to_pixel(boards.board_points(CHARUCO) @ R.T + t)
                         for R, t in poses])
    inside = cam.in_view(uv)
    uv = uv[inside]
    # Corners reach within 8% of every image edge.
    assert uv[:, 0].min() < 0.08 * 960 and uv[:, 0].max() > 0.92 * 960
    assert uv[:, 1].min() < 0.08 * 720 and uv[:, 1].max() > 0.92 * 720


@pytest.mark.parametrize("offset", [0.0, 20.0])
def test_plane_board_pose_follows_board_to_world(offset):
    rig = Rig()
    tg = plane_target("charuco", offset)
    R, t = rig.camera_pose()
    Rb, tb = boards.plane_board_pose(tg, R, t)
    pts = boards.board_points(tg)
    world = (pts @ Rb.T + tb - t) @ R  # camera -> world
    expect = np.c_[pts[:, :2], np.ones(len(pts))] @ np.asarray(tg.board_to_world).T
    np.testing.assert_allclose(world[:, :2], expect, atol=1e-9)
    np.testing.assert_allclose(world[:, 2], -offset, atol=1e-9)
    # Seen from the front: the board's z axis points away from the camera.
    assert Rb[:, 2] @ (Rb @ pts.mean(0) + tb) > 0


def test_chessboard_texture_puts_inner_corner_0_at_the_origin():
    tg = TargetSpec("chessboard", (5, 4), 10.0)
    tex = boards.board_texture(tg, px_per_mm=4.0)
    # Board (0, 0) is a corner where the upper-left square is black.
    mx, my = tex.lookup(np.array([-5.0, 5.0, -5.0, 5.0]), np.array([-5.0, -5.0, 5.0, 5.0]))
    vals = tex.image[my.round().astype(int), mx.round().astype(int)]
    assert vals[0] < 0.2 and vals[3] < 0.2 and vals[1] > 0.7 and vals[2] > 0.7
