"""A sphere smeared by motion during the exposure: seen, and measured at mid-exposure.

Whether a blob is smeared is a matter of degree (its axis ratio, how soft its
edge is along the long axis), and a blob on the fence must not get one of two
centres a pixel apart by the last bit of a float, which differs between builds
of numpy and OpenCV: `centre_blurred_or_not` gives the smear model's centre a
share that rises from 0 to 1 across a band about each threshold
(`SMEAR_BAND`, `EDGE_BAND`) and blends the two models' centres in between.
"""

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
#: Axis ratios over which the smear model's share of the centre rises from 0 to 1.
SMEAR_BAND = (1.06, 1.10)
#: Edge ratios (`edge_softness`) over which the smear model's share falls from 1 to 0.
EDGE_BAND = (0.55, 0.65)


def motion_smear(outline, min_ratio: float = SMEAR_RATIO
                 ) -> tuple[np.ndarray, float, float, float] | None:
    """A sphere smeared by motion: ``(centre, radius, length, angle)`` from its outline, or None.

    A sphere moving ``b`` pixels during the exposure leaves a stadium: a disc
    of radius ``R`` swept along a segment. Its inertia ellipse has
    ``l_min = R^2 / 4`` and ``l_max = R^2 / 4 + b^2 / 12`` (second moments of
    the filled outline), so ``b = sqrt(12 (l_max - l_min))`` along the major
    axis. None when the blob is round (axis ratio below `min_ratio`).
    """
    m = _smear_moments(outline)
    if m is None or m[0] < min_ratio:
        return None
    return m[1:]


def _smear_moments(outline):
    """``(axis ratio, centre, radius, length, angle)`` of an outline's inertia ellipse, or None."""
    pts = np.asarray(outline, dtype=np.float32).reshape(-1, 1, 2)
    m = cv2.moments(pts)
    if m["m00"] <= 0:
        return None
    mu20, mu02, mu11 = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    common = np.sqrt(((mu20 - mu02) / 2) ** 2 + mu11 ** 2)
    lmax = (mu20 + mu02) / 2 + common
    lmin = (mu20 + mu02) / 2 - common
    if lmin <= 0:
        return None
    angle = 0.5 * np.arctan2(2 * mu11, mu20 - mu02)
    centre = np.array([m["m10"] / m["m00"], m["m01"] / m["m00"]])
    return (float(np.sqrt(lmax / lmin)), centre, 2.0 * np.sqrt(lmin) + 0.5,
            float(np.sqrt(12.0 * (lmax - lmin))), float(angle))


def edge_is_smeared(image, centre, radius, length, angle) -> bool:
    """Whether an elongated blob's edge is soft at both ends of its long axis, sharp across it:
    `edge_softness` below 0.6, or unknown (then the blob's elongation decides)."""
    q = edge_softness(image, centre, radius, length, angle)
    return bool(not np.isfinite(q) or q < 0.6)


def edge_softness(image, centre, radius, length, angle) -> float:
    """Whether an elongated blob's edge is soft at both ends of its long axis, sharp across it.

    Motion blur over ``b`` pixels leaves an edge that falls about ``2 / b``
    per pixel at both ends of the motion and stays sharp across it. A blob
    elongated otherwise is not smeared: a sphere drawn as an ellipse (off a
    pinhole's axis, or a lentil of a marker) is sharp all round, and a sphere
    whose shaded side blends into a dark object behind it (a link) is soft at
    that end only. `circle.edge_sharpness` on rays within 25 degrees of each
    end and of the cross axis: the steeper end's median over the sides'
    (smeared below about 0.6), NaN when it cannot tell. (On the simulator's
    demo, whose spheres sit on the black links, a one-sided test took 30 of 40
    frames' elbows for smears.)
    """
    spread = np.radians(np.linspace(-25, 25, 5))
    reach = 0.5 * length + 4.0

    def sharpness(angles, r):
        rays = np.column_stack([np.cos(angles), np.sin(angles)])
        return edge_sharpness(image, centre, r, rays, reach)

    def steep(v):
        return float(np.nanmedian(v)) if np.isfinite(v).sum() >= 2 else np.nan

    # Both ends in one call (each ray's sharpness is its own: the same floats as one call
    # an end, for less overhead).
    ends = sharpness(np.concatenate([angle + spread, angle + np.pi + spread]),
                     radius + 0.5 * length)
    front, back = steep(ends[:len(spread)]), steep(ends[len(spread):])
    sides = steep(sharpness(np.concatenate([angle + np.pi / 2 + spread,
                                            angle - np.pi / 2 + spread]), radius))
    if not np.isfinite([front, back, sides]).all() or sides <= 0:
        return np.nan
    return float(max(front, back) / sides)


def _ramp(x: float, lo: float, hi: float) -> float:
    """0 below `lo`, 1 above `hi`, linear between."""
    return float(np.clip((x - lo) / (hi - lo), 0.0, 1.0))


def smear_share(image, outline) -> tuple[float, tuple | None]:
    """The smear model's share of a blob's centre (0-1) and the smear (`motion_smear`'s tuple).

    The product of two ramps: the axis ratio across `SMEAR_BAND` (rising) and
    `edge_softness` across `EDGE_BAND` (falling; an edge that cannot be judged
    counts as soft, as in `edge_is_smeared`). 0 and None for a round blob.
    """
    m = _smear_moments(outline)
    if m is None:
        return 0.0, None
    w = _ramp(m[0], *SMEAR_BAND)
    if w == 0.0:
        return 0.0, None
    smear = m[1:]
    q = edge_softness(image, *smear)
    if np.isfinite(q):
        w *= 1.0 - _ramp(q, *EDGE_BAND)
    return w, (smear if w > 0.0 else None)


def centre_blurred_or_not(image, outline, uv, radius, camera=None) -> tuple[np.ndarray, float]:
    """A blob's centre and radius: `refine_blurred` if it is smeared, `limb.refine_limb` if not.

    Between the two (`smear_share` strictly between 0 and 1) both are measured and
    blended by the share, so that the centre moves continuously with the blob's
    shape: a blob on a threshold is not put a pixel one way or the other by the
    last bits of a float. `uv`, `radius` are the rough start for `refine_limb`.
    """
    from .limb import refine_limb

    w, smear = smear_share(image, outline)
    if w >= 1.0:
        return refine_blurred(image, *smear, camera=camera)
    c, r, _ = refine_limb(image, uv, radius, camera=camera)
    if w <= 0.0:
        return c, r
    cs, rs = refine_blurred(image, *smear, camera=camera)
    return (1.0 - w) * np.asarray(c, float) + w * np.asarray(cs, float), (1.0 - w) * r + w * rs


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
