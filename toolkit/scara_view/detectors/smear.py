"""A sphere smeared by motion during the exposure: seen, and measured at mid-exposure."""

from __future__ import annotations

import cv2
import numpy as np

from .circle import (
    edge_sharpness,
    fit_circle_consensus,
    limb_points,
    sphere_centre_pixel,
)

#: A blob this much longer than wide (axis ratio of its inertia ellipse) is taken as smeared.
SMEAR_RATIO = 1.08


def motion_smear(outline) -> tuple[np.ndarray, float, float, float] | None:
    """A sphere smeared by motion: ``(centre, radius, length, angle)`` from its outline, or None.

    A sphere moving ``b`` pixels during the exposure leaves a stadium: a disc
    of radius ``R`` swept along a segment. Its inertia ellipse has
    ``l_min = R^2 / 4`` and ``l_max = R^2 / 4 + b^2 / 12`` (second moments of
    the filled outline), so ``b = sqrt(12 (l_max - l_min))`` along the major
    axis. None when the blob is round (axis ratio below `SMEAR_RATIO`).
    """
    pts = np.asarray(outline, dtype=np.float32).reshape(-1, 1, 2)
    m = cv2.moments(pts)
    if m["m00"] <= 0:
        return None
    mu20, mu02, mu11 = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    common = np.sqrt(((mu20 - mu02) / 2) ** 2 + mu11 ** 2)
    lmax = (mu20 + mu02) / 2 + common
    lmin = (mu20 + mu02) / 2 - common
    if lmin <= 0 or np.sqrt(lmax / lmin) < SMEAR_RATIO:
        return None
    angle = 0.5 * np.arctan2(2 * mu11, mu20 - mu02)
    centre = np.array([m["m10"] / m["m00"], m["m01"] / m["m00"]])
    return centre, 2.0 * np.sqrt(lmin) + 0.5, float(np.sqrt(12.0 * (lmax - lmin))), float(angle)


def edge_is_smeared(image, centre, radius, length, angle) -> bool:
    """Whether an elongated blob's edge is soft at both ends of its long axis, sharp across it.

    Motion blur over ``b`` pixels leaves an edge that falls about ``2 / b``
    per pixel at both ends of the motion and stays sharp across it. A blob
    elongated otherwise is not smeared: a sphere drawn as an ellipse (off a
    pinhole's axis, or a lentil of a marker) is sharp all round, and a sphere
    whose shaded side blends into a dark object behind it (a link) is soft at
    that end only. `circle.edge_sharpness` on rays within 25 degrees of each
    end and of the cross axis: smeared when each end is less than 0.6 times
    as steep as the sides. (On the simulator's demo, whose spheres sit on the
    black links, a one-sided test took 30 of 40 frames' elbows for smears.)
    """
    spread = np.radians(np.linspace(-25, 25, 5))
    reach = 0.5 * length + 4.0

    def steep(angles, r):
        rays = np.column_stack([np.cos(angles), np.sin(angles)])
        v = edge_sharpness(image, centre, r, rays, reach)
        return float(np.nanmedian(v)) if np.isfinite(v).sum() >= 2 else np.nan

    front = steep(angle + spread, radius + 0.5 * length)
    back = steep(angle + np.pi + spread, radius + 0.5 * length)
    sides = steep(np.concatenate([angle + np.pi / 2 + spread, angle - np.pi / 2 + spread]), radius)
    if not np.isfinite([front, back, sides]).all():
        return True  # cannot tell: keep the smear model (the blob is elongated)
    return bool(max(front, back) < 0.6 * sides)


def refine_blurred(image, centre, radius, length, angle, camera=None, rounds: int = 2
                   ) -> tuple[np.ndarray, float]:
    """The centre of a motion-blurred sphere: the middle of its exposure.

    Where a sphere of radius ``R`` swept ``b`` pixels is half there (half the
    exposure covered the pixel), the image is the circle of radius ``R``
    about the sphere's mid-exposure position (except a flat of ``b^2 / 32 R``
    across the motion). So the edge is taken where the colour is half
    marker, half background (`circle.limb_points` with ``edge='mix'``), its
    band widened along the motion to span the smear, ``band + (b/2)|cos psi|``,
    and a circle fitted by consensus; then the cone's centre through the lens
    when the camera is known.
    """
    c, r = np.asarray(centre, dtype=np.float64), float(radius)
    n = 48
    theta = np.arange(n) * (2 * np.pi / n)
    dirs = np.column_stack([np.cos(theta), np.sin(theta)])
    base = float(np.clip(r / 5.0, 1.5, 4.0))
    bands = base + 0.5 * length * np.abs(np.cos(theta - angle))
    pts = kept = None
    for _ in range(rounds):
        found = limb_points(image, c, r, band=bands, directions=dirs, edge="mix")
        if len(found) < 12:
            break
        try:
            c2, r2, _, k2 = fit_circle_consensus(found)
        except ValueError:
            break
        if not np.isfinite(c2).all() or np.hypot(*(c2 - c)) > max(2.0, 0.5 * r + 0.5 * length):
            break
        c, r, pts, kept = c2, r2, found, k2
    if camera is not None and pts is not None:
        cone = sphere_centre_pixel(camera, pts[kept])
        if cone is not None and np.hypot(*(cone - c)) < 0.25 * r + 1.0:
            c = cone
    return c, r
