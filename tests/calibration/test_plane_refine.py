"""Plane self-calibration: the markers must keep the link lengths."""

import numpy as np
import pytest

from scara_view.calibration.plane_refine import link_residuals, plane_in_camera, refine_plane
from scara_view.geometry import PlaneHomography
from scara_view.simulate.rig import Rig, camera_model

D = np.pi / 180


@pytest.fixture(scope="module")
def rig():
    r = Rig()
    cam = camera_model("fisheye", (1920, 1440))
    return r, cam, PlaneHomography(r.world_to_normalized(0.0))


def _pixels(rig, q, noise=0.0, seed=0):
    r, cam, true = rig
    X = np.array([r.marker_positions(*qq)[:, :2] for qq in q])
    uv = true.world_to_pixel(cam, X.reshape(-1, 2)).reshape(-1, 3, 2)
    if noise:
        uv = uv + np.random.default_rng(seed).normal(0, noise, uv.shape)
    return uv, X


def _exp_iii(n=30):
    return np.stack([np.full(n, -45 * D), np.linspace(-60, 60, n) * D], axis=1)


def test_a_plane_10_mm_off_is_found_again(rig):
    """Experiment iii with the marker plane taken 10 mm too low: the tip is 30 mm off; refined, not."""
    r, cam, true = rig
    wrong = PlaneHomography(r.world_to_normalized(-10.0))
    uv, X = _pixels(rig, _exp_iii(), noise=0.15)
    res = refine_plane(cam, wrong, uv[:, 0], uv[:, 1], uv[:, 2], (350, 260))
    assert min(res.before.rms()) > 10 and max(res.after.rms()) < 0.5  # 0.15 px of noise
    for plane, worst in ((wrong, 20.0), (res.plane, 1.0)):
        tip = plane.pixel_to_world(cam, uv[:, 2]) - plane.pixel_to_world(cam, uv[:1, 0])
        err = np.linalg.norm(tip - X[:, 2], axis=1)
        assert (err > worst).all() if plane is wrong else (err < worst).all(), err.max()
    assert res.distance_mm[1] == pytest.approx(190.0, abs=0.5)   # the camera is 190 mm above
    n1 = plane_in_camera(res.plane)[0]
    n0 = plane_in_camera(true)[0]
    assert np.degrees(np.arccos(n0 @ n1)) < 0.1


def test_a_tilted_plane_and_a_few_distractors(rig):
    """A plane tilted 2 degrees and 3 frames where a tomato was taken for the tip."""
    r, cam, true = rig
    Rw, t = r.camera_pose()
    tilt = np.array([[1, 0, 0], [0, np.cos(2 * D), -np.sin(2 * D)], [0, np.sin(2 * D), np.cos(2 * D)]])
    from scara_view.geometry.plane import homography_from_pose

    wrong = PlaneHomography(homography_from_pose(Rw @ tilt, t))
    q = np.concatenate([_exp_iii(20), np.stack([np.linspace(-50, 50, 20) * D, np.zeros(20)], 1)])
    uv, X = _pixels(rig, q, noise=0.15, seed=1)
    uv[[3, 9, 25], 2] += [60.0, -25.0]
    res = refine_plane(cam, wrong, uv[:, 0], uv[:, 1], uv[:, 2], (350, 260))
    tip = res.plane.pixel_to_world(cam, uv[:, 2]) - res.plane.pixel_to_world(cam, uv[:1, 0])
    err = np.linalg.norm(tip - X[:, 2], axis=1)
    good = np.ones(len(q), bool)
    good[[3, 9, 25]] = False
    assert np.median(err[good]) < 1.0, np.median(err[good])
    assert res.tilt_deg == pytest.approx(2.0, abs=0.3)


def test_axes_from_the_old_plane_or_from_the_encoders(rig):
    r, cam, true = rig
    # The old plane's axes turned 3 degrees about the base, at the right height.
    c, s = np.cos(3 * D), np.sin(3 * D)
    turned = PlaneHomography(true.world_to_normalized @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]))
    q = np.stack([np.linspace(-40, 40, 24) * D, np.linspace(30, -30, 24) * D], axis=1)
    uv, X = _pixels(rig, q)
    kept = refine_plane(cam, turned, uv[:, 0], uv[:, 1], uv[:, 2], (350, 260))
    elbow = kept.plane.pixel_to_world(cam, uv[:, 1])
    a = np.arctan2(elbow[:, 0], elbow[:, 1])
    np.testing.assert_allclose(np.degrees(a - q[:, 0]), 3.0, atol=0.01)   # still turned
    fixed = refine_plane(cam, turned, uv[:, 0], uv[:, 1], uv[:, 2], (350, 260), joint1=q[:, 0])
    elbow = fixed.plane.pixel_to_world(cam, uv[:, 1])
    a = np.arctan2(elbow[:, 0], elbow[:, 1])
    np.testing.assert_allclose(np.degrees(a - q[:, 0]), 0.0, atol=0.01)
    assert fixed.yaw_from == "encoders" and abs(fixed.yaw_deg) == pytest.approx(3.0, abs=0.01)


def test_too_few_frames_and_no_base(rig):
    r, cam, true = rig
    uv, _ = _pixels(rig, _exp_iii(5))
    with pytest.raises(ValueError, match="at least 8"):
        refine_plane(cam, true, uv[:, 0], uv[:, 1], uv[:, 2], (350, 260))
    uv, _ = _pixels(rig, _exp_iii(10))
    with pytest.raises(ValueError, match="base marker was never measured"):
        refine_plane(cam, true, np.full((1, 2), np.nan), uv[:, 1], uv[:, 2], (350, 260))


def test_link_residuals_are_zero_for_the_true_plane(rig):
    r, cam, true = rig
    uv, _ = _pixels(rig, _exp_iii(6))
    uv[2, 2] = np.nan
    res = link_residuals(cam, true, uv[0, 0], uv[:, 1], uv[:, 2], (350, 260))
    np.testing.assert_allclose(res.elbow, 0, atol=1e-6)
    assert np.isnan(res.tip[2]) and np.nanmax(np.abs(res.tip)) < 1e-6
