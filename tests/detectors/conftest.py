"""Shared fixtures of the detector tests: the manifest's markers and frame makers."""

from __future__ import annotations

import numpy as np
import pytest

from scara_view.session.frames import Frame
from scara_view.session.manifest import MarkerSpec

GREEN = (((40, 70, 50), (85, 255, 255)),)
RED = (((0, 90, 60), (10, 255, 255)), ((170, 90, 60), (179, 255, 255)))


@pytest.fixture
def markers():
    """Base and elbow green, tip red: the session format's example ranges."""
    return [
        MarkerSpec("base", "base", 25.0, GREEN),
        MarkerSpec("elbow", "elbow", 25.0, GREEN),
        MarkerSpec("tip", "tip", 25.0, RED),
    ]


def as_frame(image: np.ndarray, index: int = 0, file: str = "f0.png") -> Frame:
    return Frame(index=index, file=file, t=float(index), image=image)


#: The frame size of the contour detector's tests.
SIZE = (640, 480)


def detector(markers, **kw):
    """A contour detector for `SIZE` frames, markers 10-80 px across unless told."""
    from scara_view.detectors.contour import ContourDetector

    kw.setdefault("diameter_px", (10, 80))
    return ContourDetector(markers, SIZE, **kw)


#: The simulator's green (its manifest's ``hsv_ranges``), as `find_candidates` takes it.
SIM_GREEN = np.array([[[40, 70, 45], [85, 255, 255]]], np.uint8)


def smeared_sphere(truth, angle, seed, size=(200, 160), length=14.0, radius=17.0):
    """A sphere (34 px across by default) smeared `length` px along `angle` (15 poses
    averaged) on a textured background, grey noise 2: its mid-exposure centre is `truth`."""
    from scara_view.detectors.synthetic import GREEN_BGR, Sphere, render_frame, textured_background

    streak = np.array([np.cos(angle), np.sin(angle)]) * length
    bg = textured_background(size, seed=seed)
    acc = np.zeros_like(bg)
    taus = np.linspace(-0.5, 0.5, 15)
    for tau in taus:
        acc += render_frame(size, [Sphere(tuple(np.asarray(truth) + tau * streak), radius,
                                          GREEN_BGR)],
                            seed=seed, noise=0.0, background=bg).astype(np.float32)
    img = np.clip(acc / len(taus) + np.random.default_rng(seed).normal(0, 2, acc.shape), 0, 255)
    return img.astype(np.uint8)


def green_outline(img, ranges=SIM_GREEN):
    """The outer contour (pixel centres, ``(N, 2)`` float) of the largest blob of `ranges`."""
    import cv2

    from scara_view.detectors.colour import hsv_mask, to_hsv

    cs, _ = cv2.findContours(hsv_mask(to_hsv(img), ranges), cv2.RETR_EXTERNAL,
                             cv2.CHAIN_APPROX_NONE)
    return max(cs, key=cv2.contourArea).reshape(-1, 2).astype(np.float64)
