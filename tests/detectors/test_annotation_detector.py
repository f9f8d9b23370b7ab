import numpy as np

from scara_view.detectors.annotations import AnnotationDetector
from scara_view.session.frames import Frame

ANN = {"f0.png": {"base": np.array([10.0, 20.0]), "tip": np.array([30.5, 40.25])}}


def frame(file):
    return Frame(index=0, file=file, t=0.0, image=np.zeros((48, 64, 3), np.uint8))


def test_annotated_markers_are_found(markers):
    obs = AnnotationDetector(markers, (64, 48), annotations=ANN).detect(frame("f0.png"))
    assert obs["tip"].found and obs["tip"].score == 1.0
    np.testing.assert_array_equal(obs["tip"].uv, [30.5, 40.25])
    np.testing.assert_array_equal(obs["tip"].candidates, [[30.5, 40.25]])
    # The detector hands out copies: the caller cannot edit the annotations.
    obs["tip"].uv[0] = -1
    assert ANN["f0.png"]["tip"][0] == 30.5


def test_missing_row_is_not_annotated(markers):
    det = AnnotationDetector(markers, (64, 48), annotations=ANN)
    o = det.detect(frame("f0.png"))["elbow"]
    assert not o.found and o.reason_code == "not-annotated" and "elbow" in o.reason
    o = det.detect(frame("f1.png"))["base"]
    assert not o.found and o.reason_code == "not-annotated" and "f1.png" in o.reason


def test_no_annotations_file(markers):
    o = AnnotationDetector(markers, (64, 48)).detect(frame("f0.png"))["base"]
    assert o.reason_code == "not-annotated" and "annotations.csv" in o.reason


def test_marks_itself_for_the_pipeline():
    assert AnnotationDetector.uses_annotations is True
