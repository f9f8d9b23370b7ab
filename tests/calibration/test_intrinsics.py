"""calibrate_intrinsics on corners projected through a known camera (no rendering)."""

import numpy as np
import pytest

from scara_view.calibration.intrinsics import (
    View,
    calibrate_intrinsics,
    coverage,
    outlier_threshold,
    project,
    view_pose,
)
from scara_view.session import TargetSpec

from ._calib_synth import calibration_poses, fisheye_camera, pinhole_camera, true_corners

SPEC = TargetSpec("charuco", (7, 5), 40.0, 30.0, "DICT_5X5_100")


def _views(camera, n=12, noise=0.1, seed=0):
    rng = np.random.default_rng(seed)
    views = []
    poses = calibration_poses(SPEC, camera, n, rng=np.random.default_rng(seed + 1))
    for k, (R, t) in enumerate(poses):
        obj, uv = true_corners(SPEC, camera, R, t)
        ok = camera.in_view(uv, margin=2)
        if ok.sum() < 8:
            continue
        views.append(View(f"v{k:02d}", obj[ok], uv[ok] + rng.normal(0, noise, (ok.sum(), 2)),
                          np.flatnonzero(ok)))
    return views


@pytest.mark.parametrize("make", [fisheye_camera, pinhole_camera])
def test_recovers_the_camera(make):
    cam = make()
    res = calibrate_intrinsics(_views(cam), cam.model, cam.image_size)
    K, Kt = res.camera.K, cam.K
    assert abs(K[0, 0] / Kt[0, 0] - 1) < 0.002
    assert abs(K[1, 1] / Kt[1, 1] - 1) < 0.002
    assert np.abs(K[:2, 2] - Kt[:2, 2]).max() < 2.0
    assert 0.05 < res.rms_px < 0.2  # noise 0.1 px per axis
    assert res.camera.model == cam.model and res.camera.rms_px == res.rms_px
    assert all(v.used for v in res.views)
    # held-out views (other poses, no noise) fit the calibrated camera as well
    for v in _views(cam, n=6, noise=0.0, seed=9)[1:]:
        rvec, tvec = view_pose(res.camera, v)
        err = v.image_points - project(res.camera, v.object_points, rvec, tvec)
        assert np.sqrt(np.mean(np.sum(err**2, axis=1))) < 0.15


def test_outlier_view_is_dropped_and_refit():
    cam = fisheye_camera()
    views = _views(cam)
    bad = views[3]
    rng = np.random.default_rng(5)
    views[3] = View(bad.name, bad.object_points, bad.image_points + rng.normal(0, 2.0,
                    bad.image_points.shape), bad.ids)
    res = calibrate_intrinsics(views, "fisheye", cam.image_size)
    assert [v.name for v in res.outliers] == [bad.name]
    assert "outlier" in res.outliers[0].reason
    assert res.rms_px < 0.2
    kept = calibrate_intrinsics(views, "fisheye", cam.image_size, keep_outliers=True)
    assert not kept.outliers
    assert kept.rms_px > res.rms_px
    assert any(bad.name in w and "keep-outliers" in w for w in kept.warnings)


def test_stray_corner_is_dropped_not_its_view():
    cam = pinhole_camera()
    views = _views(cam)
    v = views[2]
    img = v.image_points.copy()
    img[4] += (6.0, -4.0)
    views[2] = View(v.name, v.object_points, img, v.ids)
    res = calibrate_intrinsics(views, "pinhole", cam.image_size)
    assert res.corners_dropped == 1
    fit = res.views[2]
    assert fit.used and not fit.corner_used[4] and fit.corner_used.sum() == len(img) - 1
    assert res.rms_px < 0.2


def test_too_few_views():
    cam = pinhole_camera()
    with pytest.raises(ValueError, match="at least 4 are needed"):
        calibrate_intrinsics(_views(cam)[:3], "pinhole", cam.image_size)
    with pytest.raises(ValueError, match="fisheye, pinhole"):
        calibrate_intrinsics(_views(cam), "omni", cam.image_size)


def test_threshold_is_robust():
    rms = [0.1, 0.11, 0.09, 0.1, 0.12, 0.1]
    assert outlier_threshold(rms) == pytest.approx(0.3)  # the floor
    assert outlier_threshold([1.0, 1.1, 0.9, 1.0, 1.05]) == pytest.approx(2.0, abs=0.3)


def test_coverage_of_a_centred_target_warns_about_edges():
    cam = pinhole_camera()
    w, h = cam.image_size
    uu, vv = np.meshgrid(np.linspace(0.4 * w, 0.6 * w, 10), np.linspace(0.4 * h, 0.6 * h, 8))
    cov = coverage(cam, np.stack([uu.ravel(), vv.ravel()], 1))
    assert cov.cell_fraction < 0.2
    assert cov.edge_gap_px["left"] == pytest.approx(0.4 * w + 0.5)
    text = " ".join(cov.warnings(cam.image_size))
    assert "edges" in text and "outer ring" in text
    uu, vv = np.meshgrid(np.linspace(2, w - 3, 30), np.linspace(2, h - 3, 25))
    full = coverage(cam, np.stack([uu.ravel(), vv.ravel()], 1))
    assert full.cell_fraction == 1.0 and full.ring_sectors == 1.0
    assert full.warnings(cam.image_size) == []


def test_a_view_opencv_cannot_start_is_left_out(monkeypatch):
    """cv2.fisheye names the view whose first pose it cannot compute: that one is left out."""
    import cv2

    cam = fisheye_camera()
    views = _views(cam)
    real = cv2.fisheye.calibrate
    bad = views[2].name

    def calibrate(obj, img, *args, **kw):
        # Fail like OpenCV 5.1 while the third photo is among the views.
        bad_img = views[2].image_points
        for k, i in enumerate(img):
            if i.shape[0] == bad_img.shape[0] and np.allclose(i.reshape(-1, 2), bad_img):
                raise cv2.error(f"Cannot compute the initial pose for input array {k}: "
                                "the view is degenerate")
        return real(obj, img, *args, **kw)

    monkeypatch.setattr(cv2.fisheye, "calibrate", calibrate)
    res = calibrate_intrinsics(views, "fisheye", cam.image_size)
    left = [v for v in res.views if not v.used]
    assert [v.name for v in left] == [bad] and "degenerate" in left[0].reason
    assert abs(res.camera.K[0, 0] / cam.K[0, 0] - 1) < 0.002
