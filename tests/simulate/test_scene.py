"""The rendered frames against their truth: marker centroids, visibility, determinism."""

import cv2
import numpy as np
import pytest

from scara_view.simulate import HSV_RANGES, MARKERS, Scene
from scara_view.simulate.distractors import place_distractors


def colour_mask(image, colour):
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    m = np.zeros(image.shape[:2], np.uint8)
    for lo, hi in HSV_RANGES[colour]:
        m |= cv2.inRange(hsv, np.array(lo, np.uint8), np.array(hi, np.uint8))
    return m


def blob_near(mask, u, v, r):
    """Centroid and area of the largest mask contour in a window around (u, v)."""
    h, w = mask.shape
    x0, y0 = max(int(u - 2 * r - 4), 0), max(int(v - 2 * r - 4), 0)
    x1, y1 = min(int(u + 2 * r + 5), w), min(int(v + 2 * r + 5), h)
    cs, _ = cv2.findContours(mask[y0:y1, x0:x1], cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not cs:
        return None
    c = max(cs, key=cv2.contourArea)
    M = cv2.moments(c)
    return M["m10"] / M["m00"] + x0, M["m01"] / M["m00"] + y0, cv2.contourArea(c)


@pytest.fixture(scope="module")
def scene():
    return Scene(size=(480, 360), seed=5)


def jpeg(image):
    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 90])
    return cv2.imdecode(buf, cv2.IMREAD_COLOR)


def check_centroids(scene, poses, tol_px, rates=(0.0, 0.0)):
    w = scene.camera.width
    checked = 0
    for k, q in enumerate(poses):
        image, truth = scene.render_frame(q, t=2.0 * k, joint_rates=rates)
        image = jpeg(image)
        for name, _, _ in MARKERS:
            if not truth[f"visible_{name}"]:
                continue
            u, v, r = truth[f"u_{name}"], truth[f"v_{name}"], truth[f"radius_px_{name}"]
            if not (r + 2 < u < w - r - 2 and r + 2 < v < scene.camera.height - r - 2):
                continue  # cut by the image edge: its centroid is biased, by design
            colour = "red" if name == "tip" else "green"
            blob = blob_near(colour_mask(image, colour), u, v, r)
            assert blob is not None, (q, name)
            cu, cv_, area = blob
            assert np.hypot(cu - u, cv_ - v) < tol_px, (q, name, cu - u, cv_ - v)
            # The HSV range holds (nearly) the whole sphere under the drifting light.
            assert area > 0.8 * np.pi * r * r, (q, name, area, np.pi * r * r)
            checked += 1
    return checked


def test_marker_centroids_match_the_true_projection(scene):
    rng = np.random.default_rng(0)
    poses = rng.uniform([-0.85, -1.6], [0.85, 1.6], (6, 2))
    # 3 px at 1920 wide, scaled: 0.75 px at 480, floored at 1 px for JPEG and noise.
    assert check_centroids(scene, poses, tol_px=1.0) >= 12


def test_marker_centroids_full_size():
    scene = Scene(size=(1920, 1440), seed=1)
    poses = [(0.35, -0.7), (-0.6, 1.1)]
    assert check_centroids(scene, poses, tol_px=3.0, rates=(0.05, -0.05)) >= 5


def test_table_and_links_are_outside_the_marker_ranges(scene):
    for k, q in enumerate([(0.0, 0.0), (0.5, -1.2), (-0.7, 1.4)]):
        image, truth = scene.render_frame(q, t=30.0 * k, joint_rates=(0.05, 0.05))
        image = jpeg(image)
        for colour, names in (("green", ("base", "elbow")), ("red", ("tip",))):
            m = colour_mask(image, colour) > 0
            v, u = np.mgrid[0:m.shape[0], 0:m.shape[1]]
            near = np.zeros_like(m)
            for n in names:
                r = truth[f"radius_px_{n}"] + 3
                near |= np.hypot(u - truth[f"u_{n}"], v - truth[f"v_{n}"]) <= r
            assert (m & ~near).sum() == 0, (q, colour)


def test_tip_out_of_view_at_90_degrees(scene):
    for j1 in (np.pi / 2, -np.pi / 2):
        image, truth = scene.render_frame((j1, 0.0))
        assert truth["visible_tip"] == 0 and truth["visible_elbow"] == 0
        assert not scene.camera.in_view(np.array([[truth["u_tip"], truth["v_tip"]]]))[0]
        assert truth["visible_base"] == 1
        # No red in the frame at all.
        assert colour_mask(image, "red").sum() == 0
    _, truth = scene.render_frame((0.2, 0.3))
    assert all(truth[f"visible_{n}"] for n, _, _ in MARKERS)


def test_render_is_deterministic(scene):
    a, ta = scene.render_frame((0.3, 0.4), t=4.0, rng=np.random.default_rng(9))
    b, tb = scene.render_frame((0.3, 0.4), t=4.0, rng=np.random.default_rng(9))
    assert ta == tb
    np.testing.assert_array_equal(a, b)
    c, _ = scene.render_frame((0.3, 0.4), t=4.0, rng=np.random.default_rng(10))
    assert (a != c).any()  # the noise follows the rng


def test_motion_blur_smears_the_moving_tip(scene):
    still, t0 = scene.render_linear((0.3, 0.0), joint_rates=(0.0, 0.0))
    moving, t1 = scene.render_linear((0.3, 0.0), joint_rates=(0.0, 2.0))
    assert t0["n_subframes"] == 1 and t1["n_subframes"] > 1
    mask = lambda img: colour_mask(np.clip(img * 255, 0, 255).astype(np.uint8), "red")  # noqa: E731
    # The blurred tip covers a longer, fainter streak: fewer pixels pass the saturation
    # threshold at full strength, its extent grows along the motion.
    ys, xs = np.nonzero(mask(still))
    ym, xm = np.nonzero(mask(moving))
    assert np.ptp(xm) > np.ptp(xs) + 2
    # The base does not move: identical there.
    u, v = int(t0["u_base"]), int(t0["v_base"])
    np.testing.assert_allclose(still[v - 3:v + 3, u - 3:u + 3], moving[v - 3:v + 3, u - 3:u + 3],
                               atol=1e-5)


def test_distractors_are_red_and_green_but_away_from_markers():
    scene = Scene(size=(480, 360), seed=2)
    poses = np.stack([np.linspace(-0.8, 0.8, 8), np.linspace(0.5, -0.5, 8)], 1)
    scene.distractors = place_distractors(scene, poses, np.random.default_rng(4))
    kinds = {type(o).__name__ for o in scene.distractors}
    assert {"Sphere", "Leaf"} <= kinds
    plain = Scene(size=(480, 360), seed=2)
    for q in poses[::3]:
        img, truth = scene.render_frame(q)
        ref, _ = plain.render_frame(q)
        for colour in ("red", "green"):
            extra = (colour_mask(img, colour) > 0) & (colour_mask(ref, colour) == 0)
            n, labels, stats, cents = cv2.connectedComponentsWithStats(extra.astype(np.uint8))
            big = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] > 15]
            assert big, colour  # the distractors show up in the marker colours
            for i in big:
                for name, _, _ in MARKERS:
                    d = np.hypot(*(cents[i] - (truth[f"u_{name}"], truth[f"v_{name}"])))
                    assert d > 1.5 * truth[f"radius_px_{name}"], (colour, name)
