import numpy as np
import pytest

from scara_view import plugins
from scara_view.detectors.base import Detector, MarkerObservation
from scara_view.detectors.synthetic import GREEN_BGR, Sphere, render_frame

from .conftest import as_frame


@pytest.mark.parametrize("name", ["contour", "hsv-particle", "blob", "annotations"])
def test_every_detector_loads_by_name_and_runs(markers, name):
    cls = plugins.load("detector", name)
    assert issubclass(cls, Detector) and cls.name == name
    det = cls(markers, (320, 240))
    frame = as_frame(render_frame((320, 240), [Sphere((160.0, 120.0), 6, GREEN_BGR)]))
    obs = det.detect(frame)
    assert set(obs) == {"base", "elbow", "tip"}
    for m, o in obs.items():
        assert isinstance(o, MarkerObservation) and o.marker == m
        assert o.found or o.reason_code
        assert o.candidates.shape[1:] == (2,) and len(o.candidates) == len(o.candidate_scores)
    if name != "annotations":
        assert obs["elbow"].found and np.hypot(*(obs["elbow"].uv - (160, 120))) < 2
        assert obs["tip"].reason_code == "no-colour"
    det.reset()


def test_unknown_detector_lists_the_valid_ones():
    with pytest.raises(ValueError, match="contour"):
        plugins.load("detector", "sift")
