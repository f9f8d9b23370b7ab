import numpy as np
import pytest

from scara_view.detectors import blob
from scara_view.detectors.base import KnownBlob, SearchHint
from scara_view.detectors.blob import (
    ACQUIRE_RADIUS_PX,
    BlobDetector,
    _whole_cells,
    find_blobs,
)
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


def test_default_scale_follows_the_smallest_marker(markers):
    # The scale space only has to find markers (each is measured at full resolution
    # after): by default it runs as coarse as brings the smallest accepted marker to
    # ACQUIRE_RADIUS_PX, at a whole factor 1/n, never finer than 1/4 at 1920x1440.
    for size, dmin, n in [((1920, 1440), 25.0, 8), ((1920, 1440), 14.0, 4), ((960, 720), 12.0, 4),
                          ((3840, 2880), 30.0, 10), ((640, 480), 40.0, 13)]:
        scale = BlobDetector(markers, size, diameter_px=(dmin, 4 * dmin)).scale
        assert scale == pytest.approx(1 / n), (size, dmin)
        assert dmin / 2 * scale >= ACQUIRE_RADIUS_PX
        assert scale * size[0] <= 480
    # Without sizes (the wide range) the reduced size is about the same at every resolution.
    widths = [BlobDetector(markers, (w, w * 3 // 4)).scale * w for w in (960, 1920, 3840)]
    assert max(widths) / min(widths) < 1.3
    assert BlobDetector(markers, (160, 120), diameter_px=(2, 20)).scale == 1.0
    assert BlobDetector(markers, (1920, 1440), scale=0.5).scale == 0.5


def test_coarse_acquisition_finds_the_smallest_markers(markers):
    # 12 px spheres, the smallest size accepted, searched over the whole 960x720 frame at
    # the default 1/4 (a 12 px sphere is 3 px across there): each is found and measured
    # as at full resolution.
    size = (960, 720)
    small = [Sphere((150.3 + 160 * i, 200.6 + 130 * (i % 3)), 6, GREEN_BGR) for i in range(5)]
    spheres = small + [Sphere((700.4, 560.2), 30, GREEN_BGR), Sphere((300.7, 600.3), 6, RED_BGR)]
    frame = as_frame(render_frame(size, spheres, jpeg_quality=90))
    coarse = BlobDetector(markers, size, diameter_px=(12, 64))
    assert coarse.scale == 0.25
    fine = BlobDetector(markers, size, diameter_px=(12, 64), scale=1.0)
    obs, ref = coarse.detect(frame), fine.detect(frame)
    green = obs["elbow"].candidates
    assert len(green) == 6
    for s in spheres[:6]:
        assert np.min(np.hypot(*(green - s.uv).T)) < 0.5, s
    assert np.hypot(*(obs["tip"].uv - spheres[6].uv)) < 0.3
    # The same full-resolution measurements as a search at full resolution.
    order = np.lexsort(green.T)
    ref_green = ref["elbow"].candidates
    np.testing.assert_allclose(green[order], ref_green[np.lexsort(ref_green.T)], atol=1e-6)
    np.testing.assert_allclose(obs["tip"].uv, ref["tip"].uv, atol=1e-6)


def test_window_off_the_cell_grid_still_finds_a_marker_at_the_border(markers):
    # A wide window (a coasting marker's) whose size is no multiple of 1/scale is grown to
    # whole cells, or trimmed at the image's border: a marker at the border is still found.
    sphere = Sphere((620.2, 240.4), 14, GREEN_BGR)
    frame = as_frame(render_frame(SIZE, [sphere]))
    det = detector(markers, scale=0.25)
    hint = {"elbow": SearchHint(np.array([500.0, 250.0]), 201.0)}  # 443 px, to the border
    o = det.detect(frame, hint, ["elbow"])["elbow"]
    assert o.found and np.hypot(*(o.uv - sphere.uv)) < 0.3


@pytest.mark.parametrize(("lo", "hi", "end", "want"), [
    (0, 1920, 1920, 1920),     # whole cells already
    (100, 1323, 1920, 1324),   # grown into the image
    (1800, 1921, 1921, 1920),  # at the border: trimmed by less than a cell
    (5, 1921, 1921, 1917),
    (1915, 1921, 1921, 1921)])  # less than one cell: left as it is
def test_whole_cells(lo, hi, end, want):
    assert _whole_cells(lo, hi, 8, end) == want


def same(a, b):
    assert a.found == b.found and a.reason == b.reason
    np.testing.assert_array_equal(a.uv, b.uv)
    np.testing.assert_array_equal(a.candidates, b.candidates)
    np.testing.assert_array_equal(a.extra["blobs"], b.extra["blobs"])


def test_one_frames_searches_are_reused_with_the_same_result(markers, scene, monkeypatch):
    # The pipeline searches a frame again for what its windows missed (one marker, then
    # another of the same colour): the second search reuses the first, and gives what a
    # detector that never saw the frame gives.
    calls = []
    real = blob.find_blobs
    monkeypatch.setattr(blob, "find_blobs", lambda *a, **k: calls.append(1) or real(*a, **k))
    det = detector(markers)
    elbow = det.detect(scene, None, ["elbow"])["elbow"]
    n = len(calls)
    assert n >= 1 and elbow.found
    base = det.detect(scene, None, ["base"])["base"]
    assert len(calls) == n  # no second scale space
    same(base, detector(markers).detect(scene, None, ["base"])["base"])
    same(elbow, detector(markers).detect(scene, None, ["elbow"])["elbow"])
    # Another frame (even of the same pixels and index) is searched afresh.
    calls.clear()
    det.detect(as_frame(scene.image.copy()), None, ["base"])
    assert len(calls) == n
    det.reset()
    det.detect(scene, None, ["base"])
    assert len(calls) == 2 * n


def _with_a_second_peak(monkeypatch, scale, shift) -> list:
    """Make the scale space report, beside its first blob, a second one at
    ``first * scale + shift`` (``(u, v, r)``); return the list that counts the
    full-resolution measurements."""
    real_blobs, real_measure = blob.find_blobs, blob.find_candidates

    def with_second(lik, *a, **k):
        b = real_blobs(lik, *a, **k)
        return np.vstack([b, b[:1] * scale + shift]) if len(b) else b

    measured: list = []
    monkeypatch.setattr(blob, "find_blobs", with_second)
    monkeypatch.setattr(blob, "find_candidates",
                        lambda *a, **k: measured.append(1) or real_measure(*a, **k))
    return measured


def test_a_blob_inside_a_measured_marker_is_not_measured_again(markers, monkeypatch):
    # On a large shaded sphere the scale space may peak twice (its lit and its shaded
    # side): the larger blob is measured first, the smaller one inside it is that marker.
    sphere = Sphere((300.4, 240.6), 30, GREEN_BGR)
    frame = as_frame(render_frame(SIZE, [sphere]))
    measured = _with_a_second_peak(monkeypatch, (1, 1, 0.3), (4, 3, 0))
    o = detector(markers).detect(frame, None, ["elbow"])["elbow"]
    assert len(o.extra["blobs"]) == 2
    assert len(measured) == 1
    assert len(o.candidates) == 1 and np.hypot(*(o.uv - sphere.uv)) < 0.3


def test_a_large_tracked_window_is_measured_coarse_to_fine(markers, monkeypatch):
    # A tracked window over 200x200 px (but under TRACK_MAX_FRACTION of the frame) is
    # thresholded on every 4th pixel and measured only around its colour blobs, as the
    # contour detector does: the same candidates as the whole window at full resolution.
    size = (1280, 960)
    spheres = [Sphere((600.3, 480.6), 20, GREEN_BGR), Sphere((710.2, 420.4), 12, GREEN_BGR)]
    frame = as_frame(render_frame(size, spheres, [Blob((560, 600), (40, 9), GREEN_BGR, 10)]))
    hint = {"elbow": SearchHint(np.array([640.0, 500.0]), 165.0)}  # a 410x410 px window
    coarse = BlobDetector(markers, size, diameter_px=(24, 80))
    assert coarse.coarse == 4
    windows = []
    real = blob.find_candidates
    monkeypatch.setattr(blob, "find_candidates",
                        lambda hsv, *a, **k: windows.append(hsv.shape[:2]) or real(hsv, *a, **k))
    o = coarse.detect(frame, hint, ["elbow"])["elbow"]
    assert windows and max(h * w for h, w in windows) < 0.25 * 410 * 410
    full = BlobDetector(markers, size, diameter_px=(24, 80), coarse=1)
    ref = full.detect(frame, hint, ["elbow"])["elbow"]
    assert len(o.candidates) == 2  # the leaf is not a candidate
    np.testing.assert_allclose(o.candidates, ref.candidates, atol=0.01)
    for s in spheres:
        assert np.min(np.hypot(*(o.candidates - s.uv).T)) < 0.3
    with pytest.raises(ValueError, match="coarse"):
        BlobDetector(markers, size, coarse=0)


def test_a_blob_within_a_window_measured_already_is_not_measured_again(markers, monkeypatch):
    # A second peak beside a marker (on a leaf, say) whose window lies inside the marker's
    # window: that window's measurement saw everything there, so it answers for both.
    sphere = Sphere((300.4, 240.6), 30, GREEN_BGR)
    frame = as_frame(render_frame(SIZE, [sphere]))
    measured = _with_a_second_peak(monkeypatch, (1, 1, 0.1), (10, 0, 0))
    o = detector(markers, scale=0.25).detect(frame, None, ["elbow"])["elbow"]
    second = o.extra["blobs"][1]
    assert np.hypot(*(second[:2] - sphere.uv)) > sphere.radius  # outside the marker
    assert len(measured) == 1
    assert len(o.candidates) == 1 and np.hypot(*(o.uv - sphere.uv)) < 0.3


def test_a_known_blob_is_a_candidate_at_its_known_place_unmeasured(markers, monkeypatch):
    # `known` (a locked base): its blob is not measured but reported where the caller
    # knows it, ranked last; the other blobs are measured as without it.
    frame = as_frame(render_frame(SIZE, SPHERES[:2], jpeg_quality=90))
    base = KnownBlob("base", np.array([150.0, 240.0]), 20.0)
    plain = detector(markers).detect(frame, markers=["elbow"])["elbow"]
    measured = []
    real = blob.find_candidates
    monkeypatch.setattr(blob, "find_candidates",
                        lambda *a, **k: measured.append(1) or real(*a, **k))
    told = detector(markers).detect(frame, markers=["elbow"], known=[base])["elbow"]
    assert len(measured) == 1  # the other sphere only
    assert len(plain.candidates) == len(told.candidates) == 2
    np.testing.assert_allclose(told.candidates[-1], base.uv)  # as given, not measured
    other = np.argmax(plain.candidates[:, 0])  # the sphere at u = 470
    np.testing.assert_allclose(told.candidates[0], plain.candidates[other], atol=1e-9)
    assert told.extra["candidate_radii"][-1] == 20.0
    # Only the known blob in view: it is still the (only) candidate.
    alone = as_frame(render_frame(SIZE, SPHERES[:1]))
    got = detector(markers).detect(alone, markers=["elbow"], known=[base])["elbow"]
    assert got.found and np.allclose(got.candidates, [base.uv])
    assert BlobDetector.takes_known
