"""Finding the clicked sphere: on a real photo, on rendered spheres, and where there is none."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from scara_view.detectors.synthetic import GREEN_BGR, RED_BGR, Sphere, render_frame
from scara_view.tune.sphere import find_sphere

from .conftest import REAL

# Centres clicked by eye at 7x zoom on smarties.png (see tests/data/real/README.md), diameter ~53 px.
RED = [(33.8, 228.7), (98.7, 259.6), (288.1, 213.3)]
ORANGE = [(205.4, 211.4), (134.8, 327.1)]


@pytest.mark.parametrize("uv", RED + ORANGE)
def test_real_candies_found_where_clicked(uv):
    img = cv2.imread(str(REAL / "smarties.png"))
    # a click a few pixels off the centre still finds the same sphere
    s = find_sphere(img, np.asarray(uv) + (3.0, -2.0))
    assert s.found, s.reason
    assert np.hypot(*(s.centre - uv)) < 1.5
    assert 48 < s.diameter < 58


def test_rendered_spheres_and_misses():
    img = render_frame((320, 240), [Sphere((100.4, 120.7), 15.0, RED_BGR),
                                    Sphere((230.0, 110.0), 8.0, GREEN_BGR)], seed=1)
    for (u, v), r in (((100.4, 120.7), 15.0), ((230.0, 110.0), 8.0)):
        s = find_sphere(img, (u + 2, v + 1))
        assert s.found and np.hypot(s.centre[0] - u, s.centre[1] - v) < 0.8
        assert s.radius == pytest.approx(r, abs=1.0)
    assert not find_sphere(img, (500, 10)).found  # outside the frame
    flat = np.full((240, 320, 3), 128, np.uint8)
    assert not find_sphere(flat, (160, 120)).found
