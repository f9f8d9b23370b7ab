import numpy as np
import pytest

from scara_view.simulate import raycast
from scara_view.simulate.rig import camera_model


@pytest.mark.parametrize("lens", ["fisheye", "pinhole"])
def test_pixel_rays_invert_the_lens(lens):
    cam = camera_model(lens, (320, 240))
    rays, valid = raycast.pixel_rays(cam)
    assert rays.shape == (240, 320, 3) and valid.all()
    np.testing.assert_allclose(np.linalg.norm(rays, axis=2), 1.0, atol=1e-5)
    v, u = np.mgrid[0:240:7, 0:320:9]
    back = cam.rays_to_pixel(rays[v, u].reshape(-1, 3).astype(np.float64))
    err = np.linalg.norm(back - np.stack([u.ravel(), v.ravel()], 1), axis=1)
    assert err.max() < 0.02


def test_sphere_hit_matches_the_quadratic():
    rng = np.random.default_rng(0)
    C = np.zeros(3)
    S = np.array([10.0, -5.0, 300.0])
    d = rng.normal([0.03, -0.015, 1.0], 0.03, (500, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    s, rho, n = raycast.hit_sphere(C, d.astype(np.float32), S, 12.5)
    hit = rho < 12.5
    assert hit.any() and (~hit).any()
    p = C + d[hit] * s[hit, None]
    np.testing.assert_allclose(np.linalg.norm(p - S, axis=1), 12.5, atol=1e-3)
    np.testing.assert_allclose(n[hit], (p - S) / 12.5, atol=1e-3)
    # The front hit: the normal faces the camera.
    assert (np.sum(n[hit] * d[hit], axis=1) < 1e-4).all()


def test_capsule_hit_lies_on_its_surface():
    rng = np.random.default_rng(1)
    A, B = np.array([-40.0, 0.0, 400.0]), np.array([60.0, 20.0, 450.0])
    d = rng.normal([0.02, 0.02, 1.0], 0.15, (4000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    s, rho, n = raycast.hit_capsule(np.zeros(3), d.astype(np.float32), A, B, 10.0)
    hit = rho < 9.9
    assert hit.sum() > 50
    p = d[hit] * s[hit, None]
    ab = B - A
    q = np.clip((p - A) @ ab / (ab @ ab), 0, 1)
    dist = np.linalg.norm(p - (A + q[:, None] * ab), axis=1)
    np.testing.assert_allclose(dist, 10.0, atol=0.02)
    # No point of the ray before the hit is inside the capsule.
    p_before = d[hit] * (s[hit, None] - 0.5)
    q = np.clip((p_before - A) @ ab / (ab @ ab), 0, 1)
    assert (np.linalg.norm(p_before - (A + q[:, None] * ab), axis=1) > 10.0 - 1e-3).all()


def test_coverage_is_half_at_the_silhouette():
    cov = raycast.coverage(np.array([10.0, 12.5, 15.0]), 12.5, np.full(3, 100.0), np.full(3, 0.01))
    np.testing.assert_allclose(cov, [1.0, 0.5, 0.0])
