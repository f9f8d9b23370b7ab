"""A marker merged with a blob of its colour: measured from its own arc, or turned away as merged."""

import cv2
import numpy as np
import pytest

from scara_view.detectors.base import SearchHint
from scara_view.detectors.contour import ContourDetector
from scara_view.detectors.merged import (
    arc_directions,
    circle_arcs,
    has_corner,
    leaves_circle,
    separate,
)
from scara_view.detectors.synthetic import (
    GREEN_BGR,
    RED_BGR,
    RED_WRAP_BGR,
    Blob,
    Sphere,
    render_frame,
)

from .conftest import SIZE, as_frame, detector


def union_outline(discs, size=(400, 300)):
    """The outer contour (N, 2) of the union of discs ``(cx, cy, r)`` drawn on a pixel grid."""
    mask = np.zeros(size[::-1], np.uint8)
    for cx, cy, r in discs:
        cv2.circle(mask, (int(round(cx * 16)), int(round(cy * 16))), int(round(r * 16)), 255, -1,
                   lineType=cv2.LINE_8, shift=4)
    cs, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    return max(cs, key=cv2.contourArea).reshape(-1, 2).astype(np.float64)


@pytest.mark.parametrize("gap", [0.0, -0.25, -0.5])
def test_the_small_circle_of_two_touching_discs_is_an_arc(gap):
    r, R = 12.0, 30.0
    tip = np.array([150.3, 140.6])
    tom = tip + (r + R + gap * r) * np.array([np.cos(0.7), np.sin(0.7)])
    out = union_outline([tip.tolist() + [r], tom.tolist() + [R]])
    arcs = circle_arcs(out, (0.8 * r, 1.25 * r))
    assert len(arcs) == 1  # the tomato's circle is not of the marker's size
    # Pixel outlines (boundary pixel centres): the centre within 0.5 px, the radius 0.5 px short.
    assert np.hypot(*(arcs[0].centre - tip)) < 0.5
    assert abs(arcs[0].radius + 0.5 - r) < 0.6
    assert arcs[0].support >= 0.6


def test_a_lone_disc_has_no_corner_and_two_touching_discs_have():
    lone = union_outline([(150.0, 150.0, 14.0)])
    pair = union_outline([(150.0, 150.0, 14.0), (184.0, 150.0, 22.0)])
    assert not has_corner(lone, 14.0) and has_corner(pair, 14.0)
    assert not leaves_circle(lone, (150.0, 150.0), 14.5)
    assert leaves_circle(pair, (150.0, 150.0), 14.5)


@pytest.mark.parametrize("r", [8.0, 9.0, 10.0])
def test_a_lone_disc_dented_by_a_stalk_has_no_corner_and_a_small_pair_has(r):
    # The demo's tip (8-10 px in radius) sits on a dark stalk that dents its mask by a pixel or
    # two: over its few pixels the outline turns as sharply as at a corner (the turn alone said
    # corner for 8 of these 9), but the dent is no deeper than 0.25 radii.
    for dent in (1.0, 1.5, 2.0):
        mask = np.zeros((300, 400), np.uint8)
        cv2.circle(mask, (150 * 16, 150 * 16), int(r * 16), 255, -1, shift=4)
        cv2.rectangle(mask, (int(150 - r / 3), int(150 + r - dent)), (int(150 + r / 3), 200), 0, -1)
        cs, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        out = max(cs, key=cv2.contourArea).reshape(-1, 2).astype(np.float64)
        assert not has_corner(out, r), dent
    # A marker this small overlapping a thing 1.3-3 times its size by half its radius: a corner.
    for k in (1.3, 3.0):
        assert has_corner(union_outline([(150.3, 150.6, r), (150.3 + (k + 0.5) * r, 150.6, k * r)]), r)


def test_a_textured_surface_is_not_taken_apart_for_a_marker_of_unknown_size():
    # The desk photos' circuit board (tests/data/real): over the whole frame, a green marker whose
    # size nothing bounds (the wide range) gets the candidates it gets without separation; with
    # a range given, the board's texture blobs are looked into (and arcs found in them).
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "data" / "real"))
    import compose

    from scara_view.session.frames import Frame
    from scara_view.session.manifest import MarkerSpec

    img = compose.background()
    elbow = MarkerSpec("elbow", "elbow", 40.0, (((40, 70, 50), (85, 255, 255)),))
    frame = Frame(0, "desk.jpg", 0.0, img)

    def cands(**kw):
        return ContourDetector([elbow], (640, 480), **kw).detect(frame)["elbow"].candidates

    plain = cands(separate=False)
    np.testing.assert_array_equal(cands(), plain)
    assert len(cands(diameter_px=(6, 143))) > len(plain)


def test_arc_directions_leave_out_the_hole_and_its_margin():
    ang = np.radians(np.arange(0, 270, 3))  # an arc from 0 to 267 degrees
    pts = np.column_stack([np.cos(ang), np.sin(ang)]) * 10.0
    theta = np.degrees(arc_directions(pts, (0.0, 0.0), margin_deg=15.0)) % 360
    assert theta.min() >= 15.0 - 1e-9 and theta.max() <= 267.0 - 15.0 + 1e-9
    assert len(theta) >= 0.6 * 72


def _touching_scenes(n, seed):
    """A red marker (8-20 px) touching or overlapping a red ball 1.8-3 times its size, in front
    of it or behind it, at a random sub-pixel place, light and JPEG quality."""
    rng = np.random.default_rng(seed)
    for i in range(n):
        r = rng.uniform(8, 20)
        R = r * rng.uniform(1.8, 3.0)
        gap = rng.choice([0.15, 0.0, -0.25, -0.5])
        tip = np.array([rng.uniform(220, 420), rng.uniform(180, 300)])
        a = rng.uniform(0, 2 * np.pi)
        ball = tip + (r + R + gap * r) * np.array([np.cos(a), np.sin(a)])
        spheres = [Sphere(tuple(ball), R, RED_WRAP_BGR), Sphere(tuple(tip), r, RED_BGR)]
        if rng.random() < 0.5:
            spheres = spheres[::-1]  # the ball in front
        light = (rng.uniform(-0.6, 0.6), rng.uniform(-0.7, 0.3), -1.0)
        img = render_frame(SIZE, spheres, seed=i, light=light,
                           jpeg_quality=int(rng.choice([85, 95])))
        yield as_frame(img, i), tip, r, ball, tip + rng.normal(0, 4, 2)


def test_a_tip_touching_a_red_ball_is_measured_from_its_own_arc(markers):
    # Measured over seeds 0-4 (150 scenes): 148 found, errors mean 0.054 px, largest 0.16 px; the
    # two missed were turned away (rejected-shape), never measured elsewhere; the nearest any
    # came to the ball's centre was 22 px. The bounds are about 3 times those.
    det = detector(markers)
    errs, far = [], []
    for frame, tip, r, ball, guess in _touching_scenes(30, 2):
        o = det.detect(frame, {"tip": SearchHint(guess, 30.0, float(r))}, ["tip"])["tip"]
        if not o.found:
            assert o.reason_code in ("merged", "rejected-shape", "rejected-size"), o.reason
            continue
        errs.append(np.hypot(*(o.uv - tip)))
        far.append(np.hypot(*(o.uv - ball)))
    errs = np.array(errs)
    assert len(errs) >= 27
    assert errs.mean() < 0.15 and errs.max() < 0.5
    # Never the merged blob's centre, nor the ball's.
    assert min(far) > 10.0


def test_a_whole_frame_search_separates_the_tip_at_the_size_the_rig_gives(markers):
    # Without a window (the tip re-acquired after a jump) the detector asks the pipeline for
    # the tip's sizes where each blob lies (`Detector.marker_radii`). Measured over seeds 0-4
    # (150 scenes): every tip a candidate, mean 0.054 px, largest 0.165 px from it, and no
    # candidate nearer the ball's centre than 22 px (without the size: 130 of 150, and the
    # ball's own centre a candidate). The bounds are about 3 times those.
    det = detector(markers)
    errs, far = [], []
    for frame, tip, r, ball, _ in _touching_scenes(30, 2):
        det.marker_radii = lambda name, uv, r=r: (0.8 * r, 1.2 * r) if name == "tip" else None
        c = det.detect(frame, None, ["tip"])["tip"].candidates
        assert len(c)
        errs.append(np.hypot(*(c - tip).T).min())
        far.append(np.hypot(*(c - ball).T).min())
    errs = np.array(errs)
    assert (errs < 1.0).sum() >= 28
    assert errs[errs < 1.0].mean() < 0.15 and errs[errs < 1.0].max() < 0.5
    assert min(far) > 10.0


def test_the_whole_blob_is_never_a_candidate_once_separated(markers):
    det = detector(markers)
    tip, r = np.array([300.4, 240.2]), 12.0
    ball = tip + np.array([r + 28.0 - 3.0, 0.0])
    img = render_frame(SIZE, [Sphere(tuple(ball), 28.0, RED_WRAP_BGR), Sphere(tuple(tip), r, RED_BGR)])
    o = det.detect(as_frame(img), {"tip": SearchHint(tip + (3, -2), 40.0, r)}, ["tip"])["tip"]
    assert o.found and np.hypot(*(o.uv - tip)) < 0.5
    assert o.candidates.shape == (1, 2)  # the arc alone: the blob's own centre is gone


def test_a_tip_inside_a_larger_blob_is_merged(markers):
    # The tip in front of a tomato, wholly inside its image: no arc of its own on the outline.
    tip, r = np.array([300.0, 240.0]), 10.0
    img = render_frame(SIZE, [Sphere((306.0, 236.0), 30.0, RED_WRAP_BGR), Sphere(tuple(tip), r, RED_BGR)])
    o = detector(markers).detect(as_frame(img), {"tip": SearchHint(tip + (2, 1), 40.0, r)},
                                 ["tip"])["tip"]
    assert not o.found and o.reason_code == "merged", o.reason


def test_a_lone_marker_is_measured_as_without_separation(markers):
    rng = np.random.default_rng(5)
    for i in range(6):
        tip = np.array([rng.uniform(150, 500), rng.uniform(120, 360)])
        r = rng.uniform(9, 20)
        img = render_frame(SIZE, [Sphere(tuple(tip), r, RED_BGR)], [Blob((80, 60), (20, 8))], seed=i)
        hint = {"tip": SearchHint(tip + rng.normal(0, 4, 2), 40.0, r)}
        a = detector(markers).detect(as_frame(img), hint, ["tip"])["tip"]
        b = detector(markers, separate=False).detect(as_frame(img), hint, ["tip"])["tip"]
        assert a.found and b.found
        np.testing.assert_array_equal(a.uv, b.uv)


def test_a_leaf_is_not_taken_apart_into_markers(markers):
    # An elongated green blob near the elbow's prediction: its rounded ends are no markers.
    img = render_frame(SIZE, [], [Blob((320, 240), (40, 11), GREEN_BGR, 25)])
    o = detector(markers).detect(as_frame(img), {"elbow": SearchHint(np.array([300.0, 230.0]),
                                                                     50.0, 11.0)}, ["elbow"])
    assert not o["elbow"].found


def test_separate_finds_both_of_two_markers_of_one_size():
    # Two spheres of the marker's size touching (as a marker and its mirror image would):
    # both are arcs; which one is the marker is for the caller to say.
    a, b, r = np.array([300.2, 200.4]), np.array([300.2, 223.4]), 12.0
    img = render_frame(SIZE, [Sphere(tuple(a), r, RED_BGR), Sphere(tuple(b), r, RED_BGR)])
    out = union_outline([a.tolist() + [r], b.tolist() + [r]], SIZE)
    found = separate(img, out, (0.8 * r, 1.25 * r), expected=r)
    assert len(found) == 2
    err = sorted(min(np.hypot(*(f.uv - c)) for f in found) for c in (a, b))
    assert err[-1] < 0.5


def test_near_blobs_are_joined_only_up_to_a_measurable_size():
    from scara_view.detectors.search import join_near

    # Two blobs a margin apart are measured together (they may touch at full resolution) ...
    assert join_near([(0, 0, 10, 10), (14, 0, 24, 10)], lambda size: 3) == [(0, 0, 24, 10)]
    # ... but a row of them (tomatoes, the tip among them) does not chain into one box too
    # large to measure, which would lose every blob in it: the 165-degree benchmark session's
    # tip (seed 21) was never measured, inside a 1044x340 px box.
    row = [(14 * k, 0, 14 * k + 10, 10) for k in range(8)]
    joined = join_near(row, lambda size: 3, max_size=40)
    assert all(b[2] - b[0] <= 40 for b in joined)
    # every blob is in one of the boxes still
    covered = [any(b[0] <= r[0] and r[2] <= b[2] for b in joined) for r in row]
    assert all(covered)
