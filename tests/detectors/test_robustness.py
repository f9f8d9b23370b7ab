"""No detector raises on odd frames: noise, flat colour, markers cut by the image edge."""

import numpy as np
import pytest

from scara_view import plugins
from scara_view.detectors.base import SearchHint
from scara_view.detectors.synthetic import GREEN_BGR, RED_BGR, Sphere, render_frame

from .conftest import as_frame

SIZE = (320, 240)


def odd_frames():
    rng = np.random.default_rng(0)
    yield rng.integers(0, 256, (SIZE[1], SIZE[0], 3), dtype=np.uint8)      # colour noise
    yield np.full((SIZE[1], SIZE[0], 3), GREEN_BGR, np.uint8)              # all marker colour
    yield np.zeros((SIZE[1], SIZE[0], 3), np.uint8)                        # black
    img = np.zeros((SIZE[1], SIZE[0], 3), np.uint8)
    img[100:102, :] = RED_BGR                                             # a red line
    img[:, 50] = GREEN_BGR
    yield img
    yield render_frame(SIZE, [Sphere((2.0, 120.0), 10, GREEN_BGR),         # cut by the edges
                              Sphere((318.5, 238.5), 12, RED_BGR)])


@pytest.mark.parametrize("name", ["contour", "hsv-particle", "blob"])
def test_odd_frames_give_valid_observations(markers, name):
    det = plugins.load("detector", name)(markers, SIZE)
    hints = {"elbow": SearchHint(np.array([5.0, 118.0]), 15.0),
             "tip": SearchHint(np.array([315.0, 235.0]), 15.0)}
    for img in odd_frames():
        for h in (None, hints):
            obs = det.detect(as_frame(img), h)
            for o in obs.values():
                assert o.found == (not o.reason)
                if o.found:
                    assert np.isfinite(o.uv).all() and 0 <= o.score <= 1
                    np.testing.assert_array_equal(o.candidates[0], o.uv)
                else:
                    assert np.isnan(o.uv).all()
