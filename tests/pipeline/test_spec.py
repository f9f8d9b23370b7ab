import pytest

from scara_view.pipeline.spec import PRESETS, parse_pipeline


def test_presets_are_the_papers_pipelines():
    kf = parse_pipeline("paper-kf")
    assert (kf.detector, kf.tracker, kf.tracker_options) == ("contour", "kalman", {"preset": "paper"})
    assert kf.detector_options == {"preset": "paper"}  # centroid of the plain mask
    pf = parse_pipeline("paper-pf")
    assert (pf.detector, pf.tracker, pf.detector_options) == ("hsv-particle", "none",
                                                              {"preset": "paper"})
    assert parse_pipeline("default") is PRESETS["default"]


def test_detector_plus_tracker_with_options():
    s = parse_pipeline("blob(method=dog, min_sigma=2.5)+kalman(preset=paper, gate=none, base=detected)")
    assert s.detector == "blob" and s.tracker == "kalman"
    assert s.detector_options == {"method": "dog", "min_sigma": 2.5}
    assert s.tracker_options == {"preset": "paper", "gate": None}
    assert s.base == "detected"
    assert parse_pipeline("contour+kalman(tol_mm=60)").tol_mm == 60.0
    assert parse_pipeline("contour+kalman").tol_mm is None
    assert "+" not in s.key and "(" not in s.key


@pytest.mark.parametrize("text, words", [
    ("contour", "preset"),
    ("contour+kalman(preset)", "name=value"),
    ("contour+kalman(base=moving)", "base"),
    ("contour+kalman(tol_mm=-3)", "tol_mm"),
])
def test_bad_pipelines_say_what_is_valid(text, words):
    with pytest.raises(ValueError, match=words):
        parse_pipeline(text)
