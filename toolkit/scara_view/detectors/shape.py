"""The shape of a blob: circularity, on the image or on the tangent plane, and outline centres.

Circularity here is ``sqrt(l_min / l_max) * A / A_hull``: the axis ratio of
the blob's inertia ellipse (second moments) times its solidity. It is 1 for a
disc, 0.5 for a 2:1 ellipse, low for a crescent, and unlike ``4 pi A / P^2``
it is not biased low for small digitised discs (a 20 px disc scores 0.83 on
``4 pi A / P^2``). Through a wide lens a sphere is not round in the image but
is on the tangent plane of its ray (`lens_circularity`).
"""

from __future__ import annotations

import cv2
import numpy as np

from .circle import (
    fit_circle_robust,
)
from .silhouette import gnomonic

CENTRE_METHODS = ("limb", "circle", "centroid", "ellipse", "enclosing")


def circularity(contour: np.ndarray, area: float | None = None) -> float:
    """``sqrt(l_min / l_max) * A / A_hull`` of a contour (see the module docstring)."""
    m = cv2.moments(contour)
    if m["m00"] <= 0:
        return 0.0
    mu20, mu02, mu11 = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    common = np.sqrt(((mu20 - mu02) / 2) ** 2 + mu11 ** 2)
    lmax = (mu20 + mu02) / 2 + common
    lmin = (mu20 + mu02) / 2 - common
    ratio = np.sqrt(max(lmin, 0.0) / lmax) if lmax > 0 else 0.0
    a = m["m00"] if area is None else area
    hull = cv2.contourArea(cv2.convexHull(contour))
    solidity = min(1.0, a / hull) if hull > 0 else 0.0
    return float(ratio * solidity)


def contour_centre(contour: np.ndarray, method: str = "circle") -> tuple[np.ndarray, float]:
    """Centre and radius of a blob from its outline (``(N, 1, 2)`` int contour).

    Outline points are the centres of the blob's boundary pixels, half a
    pixel inside its edge, so the fitted radius is increased by 0.5 px.
    """
    pts = contour.reshape(-1, 2).astype(np.float64)
    if method == "circle" and len(pts) >= 6:
        try:
            c, r, _, _ = fit_circle_robust(pts)
            return c, r + 0.5
        except ValueError:  # degenerate outline: fall back to the enclosing circle
            method = "enclosing"
    if method == "ellipse" and len(pts) >= 5:
        (cx, cy), (a, b), _ = cv2.fitEllipse(pts.astype(np.float32))
        return np.array([cx, cy]), 0.25 * (a + b) + 0.5
    if method == "enclosing" or method in ("circle", "ellipse"):
        (cx, cy), r = cv2.minEnclosingCircle(pts.astype(np.float32))
        return np.array([cx, cy]), float(r) + 0.5
    m = cv2.moments(contour)
    if m["m00"] <= 0:
        return pts.mean(axis=0), 0.0
    return (np.array([m["m10"] / m["m00"], m["m01"] / m["m00"]]),
            float(np.sqrt(m["m00"] / np.pi)) + 0.5)


def lens_circularity(camera, outline, axis, rays=None) -> float:
    """`circularity` of a blob's outline (raw pixels ``(N, 2)``) on the tangent plane of `axis`.

    There a sphere's silhouette is round wherever it lies in the image
    (`silhouette.gnomonic`), so the shape test does not turn away a marker
    that the lens squeezed near the edge of a wide fisheye. `rays`, if given, are
    `silhouette.pixel_rays` of `outline`.
    """
    g = gnomonic(camera, outline, axis, rays=rays)
    if not np.isfinite(g).all() or len(g) < 3:
        return 0.0
    pts = g.astype(np.float32).reshape(-1, 1, 2)
    # The outline runs through boundary pixel centres: add back the half pixel
    # `circularity`'s pixel-count area does (scaled to the tangent plane).
    area = cv2.contourArea(pts) + 0.5 * cv2.arcLength(pts, True)
    return circularity(pts, area)
