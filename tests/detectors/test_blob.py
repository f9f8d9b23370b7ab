import numpy as np
import pytest

from scara_view.detectors.base import SearchHint
from scara_view.detectors.blob import BlobDetector, find_blobs
from scara_view.detectors.synthetic import (
    GREEN_BGR,
    RED_BGR,
    RED_WRAP_BGR,
    Blob,
    Sphere,
    render_frame,
)

from .conftest import as_frame

SIZE = (640, 480)
SPHERES = [Sphere((150.3, 240.6), 20, GREEN_BGR), Sphere((470.2, 130.7), 12, GREEN_BGR),
           Sphere((420.6, 350.1), 16, RED_BGR)]


def detector(markers, **kw):
    kw.setdefault("diameter_px", (10, 80))
    return BlobDetector(markers, SIZE, **kw)


@pytest.fixture(scope="module")
def scene():
    return as_frame(render_frame(SIZE, SPHERES, [Blob((300, 420), (40, 9), GREEN_BGR, 10)],
                                 jpeg_quality=90))


@pytest.mark.parametrize("method", ["log", "dog", "doh"])
def test_each_method_finds_the_spheres(markers, scene, method):
    obs = detector(markers, method=method).detect(scene)
    green = obs["elbow"].candidates
    assert green.shape == (2, 2)  # the leaf is not a candidate
    for s in SPHERES[:2]:
        assert np.min(np.hypot(*(green - s.uv).T)) < 0.3
    assert np.hypot(*(obs["tip"].uv - SPHERES[2].uv)) < 0.3
    assert abs(obs["tip"].radius_px - 16) < 1.0
    np.testing.assert_array_equal(obs["base"].candidates, obs["elbow"].candidates)
    assert obs["elbow"].extra["blobs"].shape[1] == 3


def test_find_blobs_sizes_a_40px_disc():
    img = np.zeros((120, 160), np.float32)
    yy, xx = np.mgrid[:120, :160]
    img[(xx - 70.0) ** 2 + (yy - 60.0) ** 2 < 20.0 ** 2] = 1.0
    for method in ("log", "dog", "doh"):
        b = find_blobs(img, (5, 40), method)
        assert len(b) >= 1, method
        best = b[np.argmin(np.hypot(b[:, 0] - 70, b[:, 1] - 60))]
        assert np.hypot(best[0] - 70, best[1] - 60) < 1.5
        assert 12 < best[2] < 30, (method, best)


def test_red_hue_wrap(markers):
    frame = as_frame(render_frame(SIZE, [Sphere((300.4, 200.6), 15, RED_WRAP_BGR)]))
    o = detector(markers).detect(frame, markers=["tip"])["tip"]
    assert o.found and np.hypot(*(o.uv - (300.4, 200.6))) < 0.3


def test_hint_restricts_search(markers, scene):
    o = detector(markers).detect(scene, {"elbow": SearchHint(np.array([160.0, 230.0]), 30.0)},
                                 ["elbow"])["elbow"]
    assert len(o.candidates) == 1 and np.hypot(*(o.uv - SPHERES[0].uv)) < 0.3


def test_miss_reasons(markers):
    det = detector(markers)
    nothing = as_frame(render_frame(SIZE, [Sphere((300.0, 200.0), 15, RED_BGR)]))
    assert det.detect(nothing)["elbow"].reason_code == "no-colour"
    tiny = as_frame(render_frame(SIZE, [Sphere((300.0, 200.0), 3, GREEN_BGR)]))
    assert det.detect(tiny)["elbow"].reason_code == "rejected-size"
    leaf = as_frame(render_frame(SIZE, blobs=[Blob((300, 200), (45, 11), GREEN_BGR, 30)]))
    assert det.detect(leaf)["elbow"].reason_code == "rejected-shape"
    far = {"elbow": SearchHint(np.array([2000.0, 200.0]), 30.0)}
    assert det.detect(nothing, far, ["elbow"])["elbow"].reason_code == "outside-view"


def test_options_are_checked(markers):
    with pytest.raises(ValueError, match="blob method"):
        BlobDetector(markers, SIZE, method="mser")
    with pytest.raises(ValueError, match="scale"):
        BlobDetector(markers, SIZE, scale=2.0)


def test_default_scale_searches_one_reduced_size_at_every_resolution(markers):
    # blob_log's cost grows with the pixels it sees: by default every frame size is reduced
    # to the same working size, and a small frame is never enlarged.
    sizes = [(960, 720), (1920, 1440), (3840, 2880)]
    reduced = set()
    for w, h in sizes:
        scale = BlobDetector(markers, (w, h)).scale
        reduced.add((round(scale * w), round(scale * h)))
    assert len(reduced) == 1
    ((w, h),) = reduced
    assert w < 960 and w / h == pytest.approx(4 / 3)
    assert BlobDetector(markers, (w // 2, h // 2)).scale == 1.0
    assert BlobDetector(markers, (1920, 1440), scale=0.5).scale == 0.5
