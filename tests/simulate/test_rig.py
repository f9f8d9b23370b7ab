import numpy as np
import pytest

from scara_view.simulate.raycast import project_valid
from scara_view.simulate.rig import Rig, camera_model


def test_camera_pose_puts_camera_where_the_paper_says():
    rig = Rig()
    R, t = rig.camera_pose()
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    # The camera centre maps to the camera-frame origin.
    np.testing.assert_allclose(R @ [0.0, -260.0, 190.0] + t, 0.0, atol=1e-9)
    # It looks forward (+y) and down: the base and the straight arm are in front of it.
    Xc = rig.to_camera(rig.marker_positions(0.0, 0.0))
    assert (Xc[:, 2] > 0).all()
    # Image right is world +x, image down is towards the camera on the table.
    assert R[0, 0] > 0.99 and R[1, 1] < 0


@pytest.mark.parametrize("lens", ["fisheye", "pinhole"])
def test_arm_leaves_the_view_at_large_joint1(lens):
    rig = Rig()
    cam = camera_model(lens, (1920, 1440))

    def seen(j1):
        X = rig.to_camera(rig.marker_positions(np.deg2rad(j1), 0.0))
        return project_valid(cam, X)[1]

    for j1 in (-50, -25, 0, 25, 50):
        assert seen(j1).all(), j1
    for j1 in (-90, 90):
        ok = seen(j1)
        assert ok[0] and not ok[1] and not ok[2], j1


def test_intrinsics_scale_with_image_width():
    a = camera_model("fisheye", (1920, 1440))
    b = camera_model("fisheye", (480, 360))
    assert b.K[0, 0] == pytest.approx(a.K[0, 0] / 4)
    with pytest.raises(ValueError, match="fisheye, pinhole"):
        camera_model("orthographic")


@pytest.mark.parametrize("fov", [120.0, 165.0])
def test_wide_fisheye_sees_its_field_of_view(fov):
    cam = camera_model("fisheye", (640, 480), fov_deg=fov)
    # The left and right image edges (through the principal point's row) are fov/2 off axis.
    cy = cam.K[1, 2]
    xy = cam.pixel_to_normalized(np.array([[-0.5, cy], [cam.width - 0.5, cy]]))
    theta = np.degrees(np.arctan(np.hypot(xy[:, 0], xy[:, 1])))
    np.testing.assert_allclose(theta.mean(), fov / 2, atol=0.6)
    if fov > 150:
        # Joint 1 at +-90 deg: the whole arm stays in view (the default lens loses it).
        rig = Rig()
        for j1 in (-90, 90):
            ok = project_valid(cam, rig.to_camera(rig.marker_positions(np.deg2rad(j1), 0.0)))[1]
            assert ok.all(), j1
    with pytest.raises(ValueError, match="fisheye"):
        camera_model("pinhole", (640, 480), fov_deg=fov)
    with pytest.raises(ValueError, match="60-178"):
        camera_model("fisheye", (640, 480), fov_deg=190)
