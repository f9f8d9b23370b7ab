"""The undistorted view: its size, and where a raw pixel lands on it."""

from pathlib import Path

import cv2
import numpy as np
import rerun as rr

from scara_view.rerun_log.undistorted import UndistortedView, undistorted_view_size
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
