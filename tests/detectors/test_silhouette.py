"""Sphere centres through the lens: the silhouette fitted as the 165-degree fisheye draws it.

(Motion-smeared spheres are in test_smear.py.)
"""

import numpy as np
import pytest

from scara_view.detectors.colour import to_hsv
from scara_view.detectors.contour import circularity, find_candidates, lens_circularity
from scara_view.detectors.silhouette import cone_outline, fit_cone, fit_cone_consensus, pixel_rays
from scara_view.detectors.synthetic import GREEN_BGR, LensSphere, render_frame
from scara_view.simulate.rig import camera_model

from .conftest import SIM_GREEN as GREEN

W, H = 640, 480


@pytest.fixture(scope="module")
def wide():
    return camera_model("fisheye", (W, H), fov_deg=165)


def _sphere(field_deg, azimuth_deg=180.0, dist=200.0):
    t, p = np.radians(field_deg), np.radians(azimuth_deg)
    d = np.array([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])
    return LensSphere(tuple(d * dist), 12.5, GREEN_BGR)


def _centre(img, cam, uv, camera):
    x0, y0 = int(max(0, uv[0] - 40)), int(max(0, uv[1] - 40))
    x1, y1 = int(min(W, uv[0] + 40)), int(min(H, uv[1] + 40))
    cands, why = find_candidates(to_hsv(img[y0:y1, x0:x1]), GREEN, (x0, y0), diameter_px=(8, 80),
                                 image=img, camera=camera, min_circularity=0.3)
    assert cands, why
    return cands[0].uv


@pytest.mark.parametrize("field", [0.0, 40.0, 70.0, 78.0])
def test_centre_error_against_field_angle(wide, field):
    """Within 0.3 px everywhere through the lens; a circle in the image drifts off with the field."""
    s = _sphere(field)
    truth = s.truth_uv(wide)
    img = render_frame((W, H), camera=wide, lens_spheres=[s], seed=int(field), noise=2.0,
                       jpeg_quality=90)
    lens = np.hypot(*(_centre(img, wide, truth, wide) - truth))
    image = np.hypot(*(_centre(img, wide, truth, None) - truth))
    assert lens < 0.3, (field, lens)
    if field >= 70:
        assert image > max(0.5, 3 * lens), (field, image, lens)  # what the lens model fixes


def test_roundness_is_judged_on_the_tangent_plane(wide):
    """At 78 degrees the image of a sphere is about 1.4:1: round only through the lens."""
    s = _sphere(78.0)
    out = cone_outline(wide, np.asarray(s.centre) / np.linalg.norm(s.centre),
                       np.arcsin(12.5 / 200.0), 96)
    axis = np.asarray(s.centre) / np.linalg.norm(s.centre)
    in_image = circularity(out.astype(np.float32).reshape(-1, 1, 2))
    through_lens = lens_circularity(wide, out, axis)
    assert in_image < 0.75 < 0.97 < through_lens


def test_cone_fits_recover_the_sphere(wide):
    rng = np.random.default_rng(0)
    axis = np.array([0.6, -0.2, 0.5])
    axis /= np.linalg.norm(axis)
    alpha = np.radians(3.0)
    pts = cone_outline(wide, axis, alpha, 40) + rng.normal(0, 0.1, (40, 2))
    rays = pixel_rays(wide, pts)
    a, al = fit_cone(rays)
    assert np.degrees(np.arccos(a @ axis)) < 0.02 and abs(np.degrees(al - alpha)) < 0.02
    # A third of the edge lost against a dark object (pulled 3 px in): consensus ignores it.
    bad = pts.copy()
    c = wide.rays_to_pixel(axis[None])[0]
    bad[:13] += 3.0 * (c - bad[:13]) / np.linalg.norm(c - bad[:13], axis=1, keepdims=True)
    scale = np.full(40, wide.K[0, 0])
    a2, al2, rms, kept = fit_cone_consensus(pixel_rays(wide, bad), scale, tol_px=0.5)
    assert not kept[:13].any() and kept[13:].mean() > 0.8
    assert np.degrees(np.arccos(np.clip(a2 @ axis, -1, 1))) < 0.05
