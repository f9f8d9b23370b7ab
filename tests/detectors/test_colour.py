import numpy as np
import pytest

from scara_view.detectors.base import SearchHint
from scara_view.detectors.colour import (
    ColourModel,
    Window,
    hsv_mask,
    hysteresis_mask,
    search_window,
    to_hsv,
)
from scara_view.geometry.camera import CameraModel

from .conftest import GREEN, RED


def hsv_pixels(values):
    return np.array(values, np.uint8).reshape(1, -1, 3)


def test_hsv_mask_red_wraps_hue():
    px = hsv_pixels([[0, 200, 200], [5, 200, 200], [175, 200, 200], [179, 200, 200],
                     [90, 200, 200], [20, 200, 200], [0, 50, 200]])
    assert hsv_mask(px, RED).ravel().tolist() == [255, 255, 255, 255, 0, 0, 0]


def test_weight_is_one_at_centre_and_negligible_at_box_edge():
    model = ColourModel.from_ranges(GREEN)
    w = model.weight(np.array([[62.5, 255, 255], [40, 255, 255], [85, 255, 255],
                               [62.5, 70, 255], [62.5, 255, 50]], float))
    assert w[0] == pytest.approx(1.0)
    # One channel at its box edge: the paper's negligible level 0.1.
    np.testing.assert_allclose(w[1:], 0.1, rtol=1e-5)


def test_weight_red_merges_across_the_wrap():
    model = ColourModel.from_ranges(RED)
    assert model.mu.shape == (1, 3)
    w = model.weight(np.array([[0, 255, 255], [175, 255, 255], [5, 255, 255],
                               [170, 255, 255], [90, 255, 255]], float))
    assert w[0] == pytest.approx(1.0)
    assert w[1] == pytest.approx(w[2])  # symmetric about hue 0
    assert w[3] == pytest.approx(0.1, rel=1e-5)
    assert w[4] < 1e-6


def test_weight_saturation_one_sided():
    model = ColourModel.from_ranges(GREEN)
    w = model.weight(np.array([[62.5, 170, 255], [62.5, 255, 255], [62.5, 100, 255]], float))
    assert w[0] == pytest.approx(1.0) and w[1] == pytest.approx(1.0)
    assert w[2] < w[1]


def test_hysteresis_recovers_dark_side_connected_only():
    # A bright green square with a dark green rim (fails V >= 50), and a
    # separate dark green patch that touches no bright pixel.
    bgr = np.full((40, 60, 3), (110, 115, 120), np.uint8)
    bgr[10:30, 10:30] = (40, 170, 50)
    bgr[10:30, 30:34] = (10, 40, 12)       # dark rim, attached
    bgr[10:30, 45:50] = (10, 40, 12)       # dark patch, isolated
    hsv = to_hsv(bgr)
    plain = hsv_mask(hsv, GREEN)
    grown = hysteresis_mask(hsv, GREEN)
    assert not plain[15, 31] and grown[15, 31]
    assert not grown[15, 47]
    assert grown[15, 15]


def test_search_window_clips_and_offsets():
    win, why = search_window(SearchHint(np.array([5.0, 100.0]), 20.0), (200, 150))
    assert why == ""
    assert (win.x0, win.y0, win.x1, win.y1) == (0, 80, 26, 121)
    np.testing.assert_array_equal(win.offset, [0, 80])
    full, _ = search_window(None, (200, 150))
    assert full == Window(0, 0, 200, 150)


def test_search_window_outside_image():
    win, why = search_window(SearchHint(np.array([-100.0, 50.0]), 30.0), (200, 150))
    assert win is None and why.startswith("outside-view:")


def test_search_window_outside_fisheye_circle():
    cam = CameraModel("fisheye", np.array([[100.0, 0, 320], [0, 100.0, 240], [0, 0, 1]]),
                      np.zeros(4), (640, 480))
    r = cam.valid_mask_radius()
    assert r is not None and r < 300
    inside, _ = search_window(SearchHint(np.array([320.0, 240.0]), 10.0), (640, 480), cam)
    assert inside is not None
    corner, why = search_window(SearchHint(np.array([10.0, 10.0]), 10.0), (640, 480), cam)
    assert corner is None and "fisheye" in why and why.startswith("outside-view:")


def test_search_window_rejects_bad_hint():
    with pytest.raises(ValueError, match="SearchHint"):
        search_window(SearchHint(np.array([np.nan, 1.0]), 5.0), (10, 10))
