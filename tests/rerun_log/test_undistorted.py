"""The undistorted view: its size, and where a raw pixel lands on it."""

from pathlib import Path

import cv2
import numpy as np
import rerun as rr

from scara_view.rerun_log.undistorted import (
    UndistortedView,
    undistorted_view_size,
    view_interpolation,
)
from scara_view.session import Session

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo"


def test_half_size_but_at_most_640_wide():
    assert undistorted_view_size((1920, 1440)) == (640, 480)
    assert undistorted_view_size((960, 720)) == (480, 360)
    assert undistorted_view_size((640, 480)) == (320, 240)
    assert undistorted_view_size((1920, 1440), 0.5) == (960, 720)  # asked for: as asked
    assert undistorted_view_size((20, 10), 0.1) == (16, 16)


def test_a_raw_pixel_lands_where_the_remap_takes_it_from():
    """`to_view` (markers drawn on the view) agrees with the remap (the view's image)."""
    cam = Session(DEMO).camera
    view = UndistortedView(rr.RecordingStream("t"), cam, undistorted_view_size(cam.image_size))
    raw = np.array([[480.0, 360.0], [300.0, 250.0], [650.0, 500.0]])
    q = view.to_view(raw)
    m1, m2, _ = cam.undistort_maps(view.size)
    fx, fy = cv2.convertMaps(m1, m2, cv2.CV_32FC1)[:2]
    back = np.array([[cv2.getRectSubPix(fx, (1, 1), tuple(p))[0, 0],
                      cv2.getRectSubPix(fy, (1, 1), tuple(p))[0, 0]] for p in q])
    np.testing.assert_allclose(back, raw, atol=0.5)  # fixed-point maps: 1/32 px, and bilinear
    view.close()


def test_bilinear_down_to_half_size_nearest_below():
    assert view_interpolation((960, 720), (480, 360)) == cv2.INTER_LINEAR
    assert view_interpolation((1920, 1440), (960, 720)) == cv2.INTER_LINEAR
    assert view_interpolation((1920, 1440), (640, 480)) == cv2.INTER_NEAREST


def test_a_nearest_view_takes_each_pixel_from_the_raw_frame():
    """Below half size every view pixel is one raw pixel (the one its map points at)."""
    cam = Session(DEMO).camera
    size = (240, 180)  # a quarter of the demo's 960x720
    view = UndistortedView(rr.RecordingStream("t"), cam, size)
    assert view.interpolation == cv2.INTER_NEAREST
    rng = np.random.default_rng(0)
    raw = rng.integers(0, 256, (cam.image_size[1], cam.image_size[0], 3), dtype=np.uint8)
    und = cam.undistort_image(raw, size, interpolation=view.interpolation)
    m1, m2, _ = cam.undistort_maps(size)
    fx, fy = cv2.convertMaps(m1, m2, cv2.CV_32FC1)[:2]
    x, y = np.rint(fx).astype(int), np.rint(fy).astype(int)
    inside = (x >= 0) & (y >= 0) & (x < raw.shape[1]) & (y < raw.shape[0])
    # The maps are fixed-point (1/32 px): a coordinate within 1/32 of a pixel's edge may round
    # to either side.
    sure = inside & (np.abs(np.abs(fx - np.floor(fx) - 0.5)) > 1 / 32) & (
        np.abs(np.abs(fy - np.floor(fy) - 0.5)) > 1 / 32)
    assert sure.mean() > 0.5
    np.testing.assert_array_equal(und[sure], raw[y[sure], x[sure]])
    view.close()
