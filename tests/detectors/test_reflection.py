"""A ball's mirror image in a glossy surface under it: never a candidate of the marker."""

import cv2
import numpy as np
import pytest

from scara_view.detectors.base import SearchHint
from scara_view.detectors.reflection import disc_chroma, mirror_images
from scara_view.detectors.synthetic import RED_BGR, Sphere, render_frame, textured_background

from .conftest import SIZE, as_frame, detector


def on_glossy_table(uv, r, *, reflectance=0.5, lift=0.0, dark=False, seed=0, jpeg=90):
    """A red ball at `uv` (radius `r` px) `lift` px above a glossy table, and its mirror image:
    the ball's picture flipped about the table's line, a share `reflectance` of it over the
    table's own colour (grey, or a dark brown with `dark`). Returns the frame and the mirror
    image's centre."""
    w, h = SIZE
    table = (textured_background(SIZE, seed, mean_bgr=(30, 38, 45)) if dark
             else textured_background(SIZE, seed))
    ball = render_frame(SIZE, [Sphere(uv, r, RED_BGR)], seed=seed, background=table,
                        noise=0).astype(np.float32)
    line = uv[1] + r + lift
    flipped = ball[np.clip(np.round(2 * line - np.arange(h)).astype(int), 0, h - 1)]
    yy, xx = np.mgrid[0:h, 0:w]
    mirror = ((xx - uv[0]) ** 2 + (yy - (2 * line - uv[1])) ** 2 <= r * r) & (yy > line)
    out = ball.copy()
    out[mirror] = reflectance * flipped[mirror] + (1 - reflectance) * table[mirror]
    out += np.random.default_rng(seed).normal(0, 2, out.shape)
    out = np.clip(out, 0, 255).astype(np.uint8)
    out = cv2.imdecode(cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, jpeg])[1], 1)
    return out, np.array([uv[0], 2 * line - uv[1]])


def _scenes(n, seed):
    rng = np.random.default_rng(seed)
    for i in range(n):
        r = rng.uniform(9, 20)
        uv = (rng.uniform(150, 450), rng.uniform(100, 300))
        img, image_uv = on_glossy_table(uv, r, reflectance=rng.uniform(0.3, 0.7),
                                        lift=rng.choice([0.0, 0.0, 1.5, 0.4 * r]),
                                        dark=bool(rng.random() < 0.5), seed=i)
        yield as_frame(img, i), np.array(uv), r, image_uv, np.array(uv) + rng.normal(0, 4, 2)


def test_a_ball_on_a_glossy_table_is_found_and_its_mirror_image_is_not(markers):
    # Seeds 0-4, 60 detections each (30 scenes, over the whole frame and in a window; the
    # reflectance 0.3-0.7, a grey or a dark table, the ball on it or lifted by up to 0.4 of its
    # radius): the ball the best candidate in 45-53 of 60, its median error under 0.1 px; the
    # mirror image the best in 0-4 (only where the ball itself was turned away: its shaded side
    # run into its image) against 7-12 without the test. Over any three seeds: the ball best
    # in 145-150 of 180, the mirror image in 0-4 (27-29 without). Bounds with a margin of a
    # third of that spread and more.
    best, mirror, plain, errs = 0, 0, 0, []
    for seed in (0, 1, 2):
        for frame, uv, r, image_uv, guess in _scenes(30, seed):
            for hints in (None, {"tip": SearchHint(guess, 3 * r, r)}):
                o = detector(markers).detect(frame, hints, ["tip"])["tip"]
                p = detector(markers, mirrors=False).detect(frame, hints, ["tip"])["tip"]
                plain += bool(p.found) and np.hypot(*(p.uv - image_uv)) < 0.3 * r
                if not o.found:
                    continue
                mirror += np.hypot(*(o.uv - image_uv)) < 0.3 * r
                if np.hypot(*(o.uv - uv)) < 0.3 * r:
                    best += 1
                    errs.append(np.hypot(*(o.uv - uv)))
    assert best >= 130 and np.median(errs) < 0.2
    assert mirror <= 6
    assert plain >= 15  # the scenes do hold a mirror image the detector would otherwise take


def test_the_paper_preset_keeps_what_it_sees():
    from scara_view.detectors.contour import ContourDetector
    from scara_view.session.manifest import MarkerSpec

    red = (((0, 90, 60), (10, 255, 255)), ((170, 90, 60), (179, 255, 255)))
    det = ContourDetector([MarkerSpec("tip", "tip", 25.0, red)], SIZE, preset="paper")
    assert not det.mirrors
    assert ContourDetector([MarkerSpec("tip", "tip", 25.0, red)], SIZE).mirrors


@pytest.mark.parametrize("where", ["beside", "above", "far below"])
def test_a_fainter_twin_elsewhere_is_not_a_mirror_image(where):
    # Only a twin right under a ball, against it, is its mirror image: one beside it, above it
    # or three radii below it is another thing (a second ball, the elbow under the base).
    uv, r = np.array([300.0, 200.0]), 14.0
    other = uv + {"beside": (2 * r, 0.0), "above": (0.0, -2 * r), "far below": (0.0, 5 * r)}[where]
    img = render_frame(SIZE, [Sphere(tuple(uv), r, RED_BGR), Sphere(tuple(other), r, (70, 70, 120))])
    assert disc_chroma(img, other, r) < 0.8 * disc_chroma(img, uv, r)
    assert not mirror_images(img, [uv, other], [r, r]).any()


def test_a_twin_under_a_ball_as_strong_as_it_is_not_a_mirror_image():
    # Two balls stacked, both lit alike: neither is faint, so neither goes.
    uv, r = np.array([300.0, 200.0]), 14.0
    img = render_frame(SIZE, [Sphere(tuple(uv), r, RED_BGR), Sphere(tuple(uv + (0, 2 * r)), r, RED_BGR)])
    assert not mirror_images(img, [uv, uv + (0, 2 * r)], [r, r]).any()
    faint = render_frame(SIZE, [Sphere(tuple(uv), r, RED_BGR), Sphere(tuple(uv + (0, 2 * r)), r,
                                                                       (70, 70, 120))])
    np.testing.assert_array_equal(mirror_images(faint, [uv, uv + (0, 2 * r)], [r, r]), [False, True])
