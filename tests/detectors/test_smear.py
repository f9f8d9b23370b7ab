"""Motion-smeared spheres (detectors/smear.py): the smear seen at the edge, the model's share of
a blob's centre, the centre at mid-exposure."""

import numpy as np
import pytest

from scara_view.detectors import smear
from scara_view.detectors.colour import to_hsv
from scara_view.detectors.limb import refine_limb

from .conftest import SIM_GREEN as GREEN
from .conftest import green_outline, smeared_sphere


@pytest.fixture(scope="module")
def blob():
    """A 34 px sphere smeared 14 px: axis ratio 1.15, its edge's ramps 15 px long."""
    img = smeared_sphere(np.array([97.3, 81.6]), 0.4, seed=1, length=14.0)
    out = green_outline(img)
    ellipse = smear.motion_smear(out, min_ratio=1.0)
    return img, out, ellipse[0], ellipse[1]


def _angle_off(a, b) -> float:
    """Degrees between two directions of a line (mod 180)."""
    return abs((np.degrees(a - b) + 90.0) % 180.0 - 90.0)


def test_the_ramps_measure_a_smear_and_see_none_on_a_still_sphere():
    """`ramp_smear` on spheres of 34 px smeared 0-14 px along 40 directions (5 each): the
    length within 20 % (+0.6 px), the direction within 8 degrees; a still one reads under 2.5 px
    (`SMEAR_BAND_PX`'s start). Measured: lengths +-12 % (+0.4 px), directions within 5 degrees,
    still spheres 0-1.6 px."""
    for length in (0.0, 3.0, 6.0, 10.0, 14.0):
        for seed in range(5):
            rng = np.random.default_rng(200 + seed)
            truth, angle = np.array([97.3, 81.6]) + rng.uniform(-3, 3, 2), rng.uniform(0, np.pi)
            img = smeared_sphere(truth, angle, seed, length=length)
            m = smear._smear_moments(green_outline(img))
            got = smear.ramp_smear(img, m[1], m[2], m[3])
            if length == 0.0:
                assert got is None or got[0] < smear.SMEAR_BAND_PX[0], (seed, got)
                continue
            assert got is not None, (length, seed)
            assert abs(got[0] - length) <= 0.2 * length + 0.6, (length, seed, got)
            assert _angle_off(got[1], angle) < 8.0, (length, seed, np.degrees(got))


def test_a_blob_on_the_fence_gets_one_centre_from_either_side(blob, monkeypatch):
    """A blob whose smear is `SMEAR_BAND_PX`'s middle to the last bits (another build's
    rounding) gets the same centre on either side of it: half of each model's."""
    img, out, c0, r0 = blob
    mid = 0.5 * sum(smear.SMEAR_BAND_PX)
    got = []
    for length in (mid - 1e-12, mid + 1e-12):
        monkeypatch.setattr(smear, "ramp_smear", lambda *a, length=length, **k: (length, 0.4))
        got.append(smear.centre_blurred_or_not(img, out, c0, r0))
    (ca, ra), (cb, rb) = got
    assert np.abs(ca - cb).max() < 1e-9 and abs(ra - rb) < 1e-9
    # and that centre is halfway between the two models' (the share is 1/2 there)
    m = smear._smear_moments(out)
    blurred = smear.refine_blurred(img, m[1], m[2], mid, 0.4)
    plain = refine_limb(img, c0, r0)
    assert np.hypot(*(blurred[0] - plain[0])) > 0.05  # the two models differ here
    np.testing.assert_allclose(ca, 0.5 * (blurred[0] + plain[0]), atol=1e-9)


@pytest.mark.parametrize("length, share", [(0.0, 0.0), (2.5, 0.0), (3.25, 0.5), (4.0, 1.0),
                                           (12.0, 1.0)])
def test_the_share_rises_across_the_smear_band(blob, monkeypatch, length, share):
    img, out, _, _ = blob
    monkeypatch.setattr(smear, "ramp_smear", lambda *a, **k: (length, 0.4))
    w, s = smear.smear_share(img, out)
    assert w == pytest.approx(share, abs=1e-12) and (s is None) == (share == 0.0)
    if s is not None:
        assert s[2:] == (length, 0.4)


@pytest.mark.parametrize("q, share", [(0.3, 1.0), (0.55, 1.0), (0.6, 0.5), (0.65, 0.0), (0.9, 0.0),
                                      (np.nan, 1.0)])
def test_where_the_ramps_cannot_tell_the_edge_softness_decides(blob, monkeypatch, q, share):
    """The older test (axis ratio, `EDGE_BAND`), where the edge's ramps cannot be measured; not
    for a blob the lens draws elongated (``fallback=False``)."""
    img, out, _, _ = blob
    monkeypatch.setattr(smear, "ramp_smear", lambda *a, **k: None)
    monkeypatch.setattr(smear, "edge_softness", lambda *a: q)
    w, s = smear.smear_share(img, out)  # the blob is well past SMEAR_BAND: its ramp is 1
    assert w == pytest.approx(share, abs=1e-12) and (s is None) == (share == 0.0)
    assert smear.smear_share(img, out, fallback=False) == (0.0, None)


def test_a_round_blob_gets_the_limb_fit_alone(monkeypatch):
    img = smeared_sphere(np.array([97.3, 81.6]), 0.4, seed=1, length=0.0)
    out = green_outline(img)
    assert smear.smear_share(img, out) == (0.0, None)
    called = []
    monkeypatch.setattr(smear, "refine_blurred", lambda *a, **k: called.append(1))
    c, r = smear.centre_blurred_or_not(img, out, out.mean(axis=0), 17.0)
    assert not called and np.hypot(*(c - [97.3, 81.6])) < 0.3 and abs(r - 17.0) < 0.5


def test_a_motion_blurred_sphere_is_measured_at_mid_exposure():
    """A 34 px sphere smeared 10 px: the half-coverage edge is the mid-exposure circle."""
    from scara_view.detectors.circle import fit_circle_consensus, limb_points
    from scara_view.detectors.contour import find_candidates, motion_smear

    # Eight spheres, each at its own place, direction and noise: one image's error says little.
    errs, plain_errs = [], []
    for seed in range(8):
        rng = np.random.default_rng(100 + seed)
        truth, angle = np.array([97.3, 81.6]) + rng.uniform(-3, 3, 2), 0.4 + rng.uniform(-1, 1)
        img = smeared_sphere(truth, angle, seed, length=10.0)
        cands, why = find_candidates(to_hsv(img), GREEN, (0, 0), diameter_px=(10, 80), image=img,
                                     min_circularity=0.5)
        assert cands, why
        errs.append(np.hypot(*(cands[0].uv - truth)))
        # A circle through the steepest edge is worse.
        outline = green_outline(img)
        s = motion_smear(outline, min_ratio=1.0)
        plain = fit_circle_consensus(limb_points(img, s[0], s[1]))[0]
        plain_errs.append(np.hypot(*(plain - truth)))
    # Measured over these 8 (figures printed on failure): the smear fit's median 0.37 px (max
    # 0.71), the plain circle's median 1.1 px (max 4.4); bounds with ~40 % margin.
    assert np.median(errs) < 0.55 and max(errs) < 1.0, np.round(errs, 2)
    assert np.median(plain_errs) > 2 * np.median(errs), (np.round(errs, 2), np.round(plain_errs, 2))


# -- the simulator's rig: a smeared sphere at a known velocity ------------------------------

SIM_SIZE = (1280, 960)
EXPOSURE_S = 0.12


@pytest.fixture(scope="module")
def sim():
    """The simulator's rig at 1280x960 with a 120 ms exposure (its sensor, its lens)."""
    from scara_view.simulate.rig import Rig, camera_model
    from scara_view.simulate.scene import Scene

    cam = camera_model("fisheye", SIM_SIZE)
    return Scene(rig=Rig(), camera=cam, seed=3, exposure_s=EXPOSURE_S, max_subframes=15)


def _smeared_frame(scene, seed, smear_px):
    """A frame of the arm at a random pose, its joints turning at a random velocity scaled so
    that the marker that moves most (elbow or tip) smears `smear_px`; its truth, and each
    marker's true smear (px)."""
    rng = np.random.default_rng(300 + seed)
    q = np.radians(rng.uniform([-35, -45], [35, 45]))
    rates = rng.uniform(-1, 1, 2)
    rates /= np.abs(rates).max()

    def ends(rt):
        a = scene.rig.project(scene.camera, scene.rig.marker_positions(*(q - rt * EXPOSURE_S / 2)))
        b = scene.rig.project(scene.camera, scene.rig.marker_positions(*(q + rt * EXPOSURE_S / 2)))
        return b - a

    rates *= smear_px / np.hypot(*ends(rates).T).max()
    img, truth = scene.render_frame(q, t=0.0, joint_rates=rates,
                                    rng=np.random.default_rng([seed, 5]))
    return img, truth, np.hypot(*ends(rates).T)


def test_a_sphere_smeared_on_the_simulators_rig_is_measured_at_mid_exposure(sim):
    """The contour detector on the simulator's frames (its lens, sensor and exposure blur), the
    marker that moves most smeared 9 px, the other 2-9 px, told the marker's size where it is
    looked for (`SearchHint.marker_radius_px`): each measured at its mid-exposure centre.
    Measured over these 8 seeds: largest error 0.51 px, median 0.20; the disc model alone
    (`refine_limb`) median 1.0 px, largest 2.4. Bounds: 0.75 and 0.3 px (~45 % margin), the disc
    model at least twice as far off at the median."""
    from scara_view.detectors.base import SearchHint
    from scara_view.detectors.contour import ContourDetector
    from scara_view.session.frames import Frame
    from scara_view.session.manifest import MarkerSpec

    red = (((0, 100, 50), (7, 255, 255)), ((168, 100, 50), (179, 255, 255)))
    markers = [MarkerSpec("base", "base", 25.0, GREEN.tolist(), diameter_px=(30, 60)),
               MarkerSpec("elbow", "elbow", 25.0, GREEN.tolist(), diameter_px=(20, 45)),
               MarkerSpec("tip", "tip", 25.0, red, diameter_px=(14, 35))]
    det = ContourDetector(markers, SIM_SIZE, camera=sim.camera)
    errs, disc_errs = [], []
    for seed in range(8):
        img, truth, _ = _smeared_frame(sim, seed, 9.0)
        hints = {m: SearchHint(np.array([truth[f"u_{m}"], truth[f"v_{m}"]]), 30.0,
                               truth[f"radius_px_{m}"]) for m in ("elbow", "tip")}
        obs = det.detect(Frame(0, "f.png", 0.0, img), hints, ["elbow", "tip"])
        for m in ("elbow", "tip"):
            uv = np.array([truth[f"u_{m}"], truth[f"v_{m}"]])
            assert obs[m].found, (seed, m, obs[m].reason)
            errs.append(np.hypot(*(obs[m].uv - uv)))
            disc = refine_limb(img, obs[m].uv, obs[m].radius_px, camera=sim.camera)[0]
            disc_errs.append(np.hypot(*(disc - uv)))
    assert max(errs) < 0.75 and np.median(errs) < 0.3, np.round(errs, 2)
    assert np.median(disc_errs) > 2 * np.median(errs), (np.round(errs, 2), np.round(disc_errs, 2))


def test_a_capsule_is_taken_where_the_predicted_motion_explains_it():
    """A 34 px sphere smeared 28 px is too long to pass for round (circularity under 0.7): it is
    taken as the marker when the tracker predicts a motion over the frame interval that is at
    least as long and along it, and then measured within issue 26's max(3 px, a quarter of its
    smear) of its mid-exposure centre (measured: 0.9-5.8 px over these 4 seeds); not without a
    prediction, nor with one across it, shorter than it, or too vague to say (frames seconds
    apart)."""
    from scara_view.detectors.base import SearchHint
    from scara_view.detectors.contour import find_candidates

    length = 28.0
    for seed in range(4):
        rng = np.random.default_rng(400 + seed)
        truth, angle = np.array([110.3, 81.6]) + rng.uniform(-3, 3, 2), rng.uniform(0, np.pi)
        img = smeared_sphere(truth, angle, seed, size=(220, 170), length=length)
        u = np.array([np.cos(angle), np.sin(angle)])

        def find(motion, sd, truth=truth, img=img):
            hint = SearchHint(truth.copy(), 40.0, 17.0, motion, sd)
            return find_candidates(to_hsv(img), GREEN, (0, 0), diameter_px=(20, 50), image=img,
                                   hint=hint)

        cands, why = find(1.1 * length * u, 2.0)
        assert cands, (seed, why)
        assert np.hypot(*(cands[0].uv - truth)) <= max(3.0, length / 4), seed
        for motion, sd in ((None, np.nan), (1.1 * length * np.array([-u[1], u[0]]), 2.0),
                           (0.4 * length * u, 1.0), (1.1 * length * u, 40.0)):
            cands, why = find(motion, sd)
            assert not cands and why.startswith("rejected-shape"), (seed, motion, sd)
