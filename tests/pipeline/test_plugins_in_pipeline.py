"""A user's detector, registered by name, runs in a pipeline without touching the core."""

import numpy as np
import pytest

from scara_view import plugins
from scara_view.detectors.base import NO_COLOUR, Detector, MarkerObservation
from scara_view.detectors.colour import hsv_mask, to_hsv
from scara_view.pipeline import Pipeline, parse_pipeline


class CentroidDetector(Detector):
    """Whole-frame colour centroid per marker colour (a user's toy detector)."""

    name = "toy-centroid"

    def __init__(self, markers, image_size, camera=None, *, min_pixels=5):
        super().__init__(markers, image_size, camera)
        self.min_pixels = min_pixels

    def detect(self, frame, hints=None, markers=None):
        import cv2

        hsv = to_hsv(frame.image)
        out = {}
        for m in self.markers:
            if markers is not None and m.name not in markers:
                continue
            mask = hsv_mask(hsv, m.hsv_ranges)
            n, _, stats, cents = cv2.connectedComponentsWithStats(mask)
            keep = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= self.min_pixels]
            if not keep:
                out[m.name] = MarkerObservation.miss(m.name, NO_COLOUR)
                continue
            c = cents[keep]
            out[m.name] = MarkerObservation(m.name, True, c[0], 1.0, "", c, np.ones(len(c)))
        return out


def test_a_registered_detector_runs_in_a_pipeline(synth):
    plugins.register("detector", "toy-centroid", CentroidDetector)
    assert "toy-centroid" in plugins.available("detector")
    p = Pipeline(parse_pipeline("toy-centroid(min_pixels=10)+kalman"), synth.manifest, synth.size,
                 camera=synth.camera, plane=synth.plane)
    est = p.step(synth.frame(0, 0.4, -0.3))
    assert est.status == "measured"
    assert abs(np.degrees(est.joint1 - 0.4)) < 1.0


def test_unknown_names_list_the_valid_ones(synth):
    with pytest.raises(ValueError, match="available: .*contour"):
        Pipeline(parse_pipeline("nonesuch+kalman"), synth.manifest, synth.size)
    with pytest.raises(ValueError, match="unknown options"):
        Pipeline(parse_pipeline("contour(sharpness=3)+kalman"), synth.manifest, synth.size)
