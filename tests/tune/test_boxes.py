"""HSV boxes: histogram counts, wrapping hue, and boxes that separate a marker from its background."""

from __future__ import annotations

import numpy as np

from scara_view.detectors.colour import hsv_mask
from scara_view.tune.boxes import Box, HSVCounts, boxes_mask, learn_boxes, ranges_of


def _pixels(rng, n, h, s, v):
    return np.column_stack([rng.integers(*h, n) % 180, rng.integers(*s, n),
                            rng.integers(*v, n)]).astype(np.uint8)


def test_counts_match_direct_counting():
    rng = np.random.default_rng(0)
    px = np.column_stack([rng.integers(0, 180, 5000), rng.integers(0, 256, 5000),
                          rng.integers(0, 256, 5000)]).astype(np.uint8)
    c = HSVCounts(px)
    for b in (Box(10, 30, 5, 40, 0, 63), Box(170, 5, 20, 63, 10, 50), Box(0, 179, 0, 63, 0, 63)):
        direct = boxes_mask(px, [b]).sum()
        assert c.count(b) == direct
        # and OpenCV's inRange agrees on the written ranges
        img = px.reshape(50, 100, 3)
        assert (hsv_mask(img, b.ranges()) > 0).sum() == direct
    assert len(Box(170, 5, 0, 63, 0, 63).ranges()) == 2  # a wrapping hue is two ranges


def test_red_across_the_wrap_against_orange_and_dull_red():
    rng = np.random.default_rng(1)
    marker = _pixels(rng, 3000, (174, 184), (150, 256), (90, 256))           # red, H 174..3
    orange = _pixels(rng, 20000, (9, 16), (150, 256), (120, 256))             # a tomato-ish orange
    dull = _pixels(rng, 20000, (170, 190), (0, 90), (40, 256))                # a pinkish grey table
    green = _pixels(rng, 100000, (40, 80), (30, 200), (20, 200))
    bg = HSVCounts(np.vstack([orange, dull, green]))
    boxes = learn_boxes(marker, bg)
    assert boxes_mask(marker, boxes).mean() > 0.97
    assert boxes_mask(orange, boxes).mean() < 0.01
    assert boxes_mask(dull, boxes).mean() < 0.01
    assert len(ranges_of(boxes)) >= 2  # written as two hue ranges


def test_a_second_box_for_a_two_tone_marker():
    rng = np.random.default_rng(2)
    lit = _pixels(rng, 2000, (60, 66), (180, 256), (180, 256))
    shaded = _pixels(rng, 2000, (60, 66), (60, 100), (30, 70))  # low S and V, same hue
    between = _pixels(rng, 50000, (55, 72), (110, 170), (80, 170))  # leaves: between the two
    other = _pixels(rng, 50000, (0, 180), (0, 40), (0, 256))
    marker = np.vstack([lit, shaded])
    boxes = learn_boxes(marker, HSVCounts(np.vstack([between, other])))
    assert len(boxes) == 2
    assert boxes_mask(marker, boxes).mean() > 0.9
    assert boxes_mask(between, boxes).mean() < 0.01
