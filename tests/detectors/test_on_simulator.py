"""Accuracy on the project's simulator (ray-cast shaded spheres through the fisheye)."""

import numpy as np
import pytest

from scara_view.detectors.base import SearchHint
from scara_view.detectors.blob import BlobDetector
from scara_view.detectors.contour import ContourDetector
from scara_view.detectors.hsv_particle import HSVParticleDetector
from scara_view.session.manifest import MarkerSpec

from .conftest import as_frame

simulate = pytest.importorskip("scara_view.simulate")
SIZE = (960, 720)
POSES = [(0.0, 0.0), (0.6, -0.9), (-0.7, 1.1), (0.3, 1.4)]


@pytest.fixture(scope="module")
def frames():
    scene = simulate.Scene(size=SIZE, seed=2)
    hsv = simulate.HSV_RANGES
    markers = [MarkerSpec("base", "base", 25.0, hsv["green"]),
               MarkerSpec("elbow", "elbow", 25.0, hsv["green"]),
               MarkerSpec("tip", "tip", 25.0, hsv["red"])]
    out = []
    for k, q in enumerate(POSES):
        img, truth = scene.render_frame(q)
        out.append((as_frame(img, k), truth))
    return markers, scene.camera, out


def errors(det, frames, with_hints):
    rng = np.random.default_rng(0)
    errs = []
    for frame, truth in frames:
        names = [m for m in ("base", "elbow", "tip") if truth[f"visible_{m}"]]
        uv = {m: np.array([truth[f"u_{m}"], truth[f"v_{m}"]]) for m in names}
        hints = ({m: SearchHint(uv[m] + rng.normal(0, 5, 2), 40.0) for m in names}
                 if with_hints else None)
        obs = det.detect(frame, hints, names)
        for m in names:
            assert obs[m].found, (m, obs[m].reason)
            # Green markers share candidates: the one nearest the truth is this marker's.
            errs.append(np.min(np.hypot(*(obs[m].candidates - uv[m]).T)))
    return np.array(errs)


def test_contour_centre_error_on_simulator(frames):
    markers, camera, fr = frames
    limb = errors(ContourDetector(markers, SIZE, camera), fr, with_hints=False)
    centroid = errors(ContourDetector(markers, SIZE, camera, centre="centroid", grow=None), fr,
                      with_hints=False)
    # Measured: limb mean 0.05 px, max 0.15 px; the paper's centroid mean 0.3, max 0.5 px.
    assert limb.mean() < 0.12 and limb.max() < 0.35
    assert centroid.mean() > 2 * limb.mean()


@pytest.mark.parametrize("make", [
    lambda m, c: BlobDetector(m, SIZE, c),
    lambda m, c: HSVParticleDetector(m, SIZE, c, refine=True),
    lambda m, c: ContourDetector(m, SIZE, c),
], ids=["blob", "hsv-particle-refined", "contour-hinted"])
def test_other_detectors_with_hints_on_simulator(frames, make):
    markers, camera, fr = frames
    err = errors(make(markers, camera), fr, with_hints=True)
    assert err.mean() < 0.15 and err.max() < 0.4


def test_plain_particle_filter_is_within_a_marker_radius(frames):
    markers, camera, fr = frames
    err = errors(HSVParticleDetector(markers, SIZE, camera), fr, with_hints=True)
    assert err.max() < 12
