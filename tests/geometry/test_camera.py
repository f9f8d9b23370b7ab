"""CameraModel against OpenCV's equations: round trips over the valid image region."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scara_view.geometry import CameraModel

W, H = 1920, 1440


@st.composite
def fisheyes(draw):
    """Raspberry-Pi-like fisheye intrinsics (1920x1440, about 160 deg across)."""
    f = draw(st.floats(550, 900))
    return CameraModel(
        "fisheye",
        [[f, 0, draw(st.floats(940, 980))], [0, f * draw(st.floats(0.99, 1.01)),
                                             draw(st.floats(700, 740))], [0, 0, 1]],
        [draw(st.floats(-0.06, 0.06)), draw(st.floats(-0.03, 0.03)),
         draw(st.floats(-0.01, 0.01)), draw(st.floats(-0.002, 0.002))],
        (W, H),
    )


@st.composite
def pinholes(draw):
    """Wide-angle Brown-Conrady intrinsics with barrel distortion and a little tangential."""
    f = draw(st.floats(1100, 1800))
    return CameraModel(
        "pinhole",
        [[f, 0, draw(st.floats(940, 980))], [0, f * draw(st.floats(0.99, 1.01)),
                                             draw(st.floats(700, 740))], [0, 0, 1]],
        [draw(st.floats(-0.3, 0.05)), draw(st.floats(-0.05, 0.1)), draw(st.floats(-1e-3, 1e-3)),
         draw(st.floats(-1e-3, 1e-3)), draw(st.floats(-0.02, 0.0))],
        (W, H),
    )


cameras = st.one_of(fisheyes(), pinholes())
fractions = st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1)), min_size=1, max_size=30)


def _pixels(cam, fr, margin=2.0):
    uv = np.array(fr) * [W - 1, H - 1]
    return uv[cam.in_view(uv, margin=margin)]


@settings(max_examples=150, deadline=None)
@given(cameras, fractions)
def test_pixel_normalized_pixel(cam, fr):
    uv = _pixels(cam, fr)
    back = cam.normalized_to_pixel(cam.pixel_to_normalized(uv))
    np.testing.assert_allclose(back, uv, rtol=0, atol=1e-9)


@settings(max_examples=150, deadline=None)
@given(cameras, fractions)
def test_normalized_pixel_normalized(cam, fr):
    xy = cam.pixel_to_normalized(_pixels(cam, fr))
    back = cam.pixel_to_normalized(cam.normalized_to_pixel(xy))
    scale = np.maximum(1.0, np.abs(xy))  # near 90 deg off-axis x, y grow without bound
    assert np.all(np.abs(back - xy) <= 1e-11 * scale)


def test_fisheye_matches_the_kannala_brandt_formula():
    K = np.array([[620.0, 0.3, 960.5], [0, 618.0, 721.0], [0, 0, 1]])
    D = np.array([-0.03, 0.01, -0.004, 0.0005])
    cam = CameraModel("fisheye", K, D, (W, H))
    xy = np.random.default_rng(0).uniform(-2, 2, (50, 2))
    r = np.hypot(xy[:, 0], xy[:, 1])
    th = np.arctan(r)
    thd = th * (1 + D[0] * th**2 + D[1] * th**4 + D[2] * th**6 + D[3] * th**8)
    xd = xy * (thd / r)[:, None]
    u = K[0, 0] * (xd[:, 0] + K[0, 1] / K[0, 0] * xd[:, 1]) + K[0, 2]
    v = K[1, 1] * xd[:, 1] + K[1, 2]
    np.testing.assert_allclose(cam.normalized_to_pixel(xy), np.c_[u, v], atol=1e-9)


def test_pinhole_matches_opencv_project_points():
    K = np.array([[1400.0, 0, 960], [0, 1402.0, 720], [0, 0, 1]])
    D = np.array([-0.28, 0.09, 1e-3, -5e-4, -0.012])
    cam = CameraModel("pinhole", K, D, (W, H))
    xyz = np.c_[np.random.default_rng(1).uniform(-0.5, 0.5, (40, 2)), np.ones(40)]
    ref, _ = cv2.projectPoints(xyz, np.zeros(3), np.zeros(3), K, D)
    np.testing.assert_allclose(cam.rays_to_pixel(xyz * 7.0), ref.reshape(-1, 2), atol=1e-9)


def test_behind_camera_and_nan_are_nan():
    for model, D in (("fisheye", np.zeros(4)), ("pinhole", np.zeros(5))):
        cam = CameraModel(model, np.diag([500.0, 500.0, 1.0]) + [[0, 0, 320], [0, 0, 240], [0, 0, 0]],
                          D, (640, 480))
        px = cam.rays_to_pixel([[0.1, 0.1, -1.0], [0.1, 0.0, 0.0], [np.nan, 0, 1], [0, 0, 1]])
        assert np.isnan(px[:3]).all()
        np.testing.assert_allclose(px[3], [320, 240])
        assert np.isnan(cam.pixel_to_normalized([[np.nan, 1.0]])).all()


def test_fisheye_outside_its_circle_is_nan_and_not_in_view():
    cam = CameraModel("fisheye", [[620, 0, 960], [0, 620, 720], [0, 0, 1]],
                      [-0.03, 0.01, -0.004, 0.0005], (W, H))
    r = cam.valid_mask_radius()
    inside, outside = [[960 + r - 5, 720]], [[960 + r + 5, 720]]
    assert cam.in_view(inside).all() and not cam.in_view(outside).any()
    assert np.isfinite(cam.pixel_to_normalized(inside)).all()
    assert np.isnan(cam.pixel_to_normalized(outside)).all()
    assert not cam.in_view([[-1, 720]]).any()  # left of the image's edge at -0.5



@pytest.mark.parametrize("model", ["fisheye", "pinhole"])
def test_a_batch_with_invalid_points_gives_each_valid_one_as_alone(model):
    # The point functions take a shortcut when every point is valid; a batch with NaN,
    # off-circle or behind-camera entries must still give each valid point its own value.
    D = [-0.03, 0.01, -0.004, 0.0005] if model == "fisheye" else [-0.2, 0.05, 1e-4, -1e-4, 0.0]
    cam = CameraModel(model, [[620, 0, 960], [0, 630, 720], [0, 0, 1]], D, (W, H))
    good = [[100.0, 200.0], [960.0, 720.0], [1500.0, 1000.0]]
    far = [[1e7, 720.0]] if model == "fisheye" else [[np.inf, 0.0]]
    batch = np.array([good[0], [np.nan, 3.0], good[1], *far, good[2]])
    xy = cam.pixel_to_normalized(batch)
    assert np.isnan(xy[[1, 3]]).all()
    for i, p in zip([0, 2, 4], good, strict=True):
        np.testing.assert_array_equal(xy[i], cam.pixel_to_normalized([p])[0])
    rays = np.array([[0.1, 0.2, 1.0], [0.0, 0.0, -1.0], [-0.3, 0.1, 1.0], [np.nan, 0, 1]])
    uv = cam.rays_to_pixel(rays)
    assert np.isnan(uv[[1, 3]]).all()
    for i in (0, 2):
        np.testing.assert_array_equal(uv[i], cam.rays_to_pixel(rays[i:i + 1])[0])

def test_shapes_preserved():
    cam = CameraModel("pinhole", np.diag([500.0, 500.0, 1.0]), np.zeros(5), (640, 480))
    assert cam.pixel_to_normalized([1.0, 2.0]).shape == (2,)
    assert cam.normalized_to_pixel(np.zeros((3, 4, 2))).shape == (3, 4, 2)


@pytest.mark.parametrize("kwargs, words", [
    ({"model": "omni"}, "not one of"),
    ({"D": np.zeros(5)}, "4 distortion"),
    ({"model": "pinhole", "D": np.zeros(3)}, "4, 5, 8, 12 or 14"),
    ({"K": np.diag([-500.0, 500.0, 1.0])}, "fx, fy > 0"),
    ({"K": np.eye(2)}, "3x3"),
    ({"image_size": (0, 480)}, "positive"),
    ({"D": [np.nan, 0, 0, 0]}, "finite"),
])
def test_invalid_camera(kwargs, words):
    args = {"model": "fisheye", "K": np.diag([500.0, 500.0, 1.0]), "D": np.zeros(4),
            "image_size": (640, 480)} | kwargs
    with pytest.raises(ValueError, match=words):
        CameraModel(**args)


def test_equality():
    a = CameraModel("fisheye", np.diag([500.0, 500.0, 1.0]), np.zeros(4), (640, 480))
    b = CameraModel("fisheye", np.diag([500.0, 500.0, 1.0]), np.zeros(4), (640, 480))
    c = CameraModel("fisheye", np.diag([501.0, 500.0, 1.0]), np.zeros(4), (640, 480))
    assert a == b and a != c


@pytest.mark.parametrize("model, D", [("fisheye", [-0.03, 0.01, -0.004, 0.0005]),
                                      ("pinhole", [-0.2, 0.05, 0, 0, 0])])
def test_undistort_maps_land_on_the_undistorted_view(model, D):
    """A raw pixel, undistorted with P of the maps, lands where the remap puts it (half size)."""
    cam = CameraModel(model, [[700, 0, 959.5], [0, 700, 719.5], [0, 0, 1]], D, (W, H))
    m1, m2, P = cam.undistort_maps((W // 2, H // 2))
    raw = np.zeros((H, W), np.uint8)
    uv = np.array([1100.0, 800.0])
    cv2.circle(raw, (1100, 800), 6, 255, -1)
    und = cv2.remap(raw, m1, m2, cv2.INTER_LINEAR)
    ys, xs = np.nonzero(und > 60)
    xy = cam.pixel_to_normalized(uv)
    expect = P[:2, :2] @ xy + P[:2, 2]
    assert abs(xs.mean() - expect[0]) < 0.6 and abs(ys.mean() - expect[1]) < 0.6
