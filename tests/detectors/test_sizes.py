"""Each marker's size range: manifest > calibration > wide; detector options win."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from scara_view.detectors.sizes import detector_diameters, marker_sizes, resolve_markers
from scara_view.geometry.plane import PlaneHomography
from scara_view.simulate.rig import Rig, camera_model


def test_precedence(markers):
    cam = camera_model("fisheye", (960, 720))
    plane = PlaneHomography(Rig().world_to_normalized())
    given = [replace(m, diameter_px=(30.0, 40.0)) if m.role == "tip" else m for m in markers]
    sizes = marker_sizes(given, (960, 720), cam, plane, (350.0, 260.0))
    assert sizes["tip"].pair == (30.0, 40.0) and sizes["tip"].source == "manifest"
    assert sizes["base"].source == sizes["elbow"].source == "calibration"
    assert sizes["base"].lo > sizes["elbow"].lo  # the base is nearest the camera
    bare = marker_sizes(given, (960, 720))
    assert bare["base"].source == "wide" and bare["base"].pair == (7.2, 216.0)
    resolved = resolve_markers(given, (960, 720), cam, plane, (350.0, 260.0))
    assert all(m.diameter_px is not None for m in resolved)


def test_detector_diameters(markers):
    sized = [replace(m, diameter_px=(20.0, 50.0)) for m in markers]
    assert set(detector_diameters(sized, (640, 480)).values()) == {(20.0, 50.0)}
    assert set(detector_diameters(sized, (640, 480), diameter_px=(5, 9)).values()) == {(5.0, 9.0)}
    assert set(detector_diameters(sized, (640, 480), min_diameter_px=30).values()) == {(30.0, 50.0)}
    assert set(detector_diameters(markers, (640, 480)).values()) == {(6.0, 144.0)}
    with pytest.raises(ValueError, match="0 < min < max"):
        detector_diameters(sized, (640, 480), min_diameter_px=60)
    with pytest.raises(ValueError, match="diameter_px"):
        detector_diameters(sized, (640, 480), diameter_px="big")
    assert np.isfinite(list(detector_diameters(sized, (640, 480)).values())).all()
