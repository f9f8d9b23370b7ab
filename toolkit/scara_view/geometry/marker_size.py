"""How large a marker sphere looks: its image through the lens, over the arm's workspace.

A sphere of radius ``R`` centred at ``P`` (camera frame, mm) is seen as the
cone of rays tangent to it, of half-angle

    alpha = asin(R / |P|)

around the ray to its centre. Its image is that cone projected through the
lens model (`CameraModel.rays_to_pixel`): a circle on the optical axis, an
ellipse off it, bent further by the distortion of a fisheye. The *apparent
diameter* here is twice the mean distance of the outline from its centroid,
which is what the detectors' circle fits measure.

The centre ``P`` of a marker in the marker plane comes from the plane
homography: ``H = lambda [r1 r2 t]`` maps world ``(X, Y, 1)`` to the camera
frame up to ``lambda``, and since ``r1`` and ``r2`` are unit vectors,
``lambda = (|h1| + |h2|) / 2`` (`plane_points_camera`).

Over the workspace (`workspace_points`): the base sits at the world origin,
the elbow on the circle of radius ``L1`` around it, the tip anywhere in the
annulus ``|L1 - L2| .. L1 + L2``. `diameter_range_px` gives the smallest and
largest apparent diameter over the points in view, widened by a margin for
blur, a rough calibration and the detectors' mask growth.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .camera import CameraModel, cross3
from .plane import PlaneHomography

#: Factor and offset (px) that widen a geometric range: ``(lo * f - a, hi / f + a)``.
RANGE_FACTOR = 0.8
RANGE_PAD_PX = 2.0
#: Sizes without any knowledge of the rig: a wide range, as a share of the image's short side.
WIDE_MIN_PX = 6.0
WIDE_MIN_SHARE = 0.01
WIDE_MAX_SHARE = 0.3


def plane_points_camera(plane: PlaneHomography, XY) -> np.ndarray:
    """Camera-frame positions (mm) of marker-plane points ``(..., 2)`` in world mm.

    ``H [X, Y, 1]^T`` is the point up to the homography's scale
    ``lambda = (|h1| + |h2|) / 2`` (the columns of a rotation are unit
    vectors); the sign is `PlaneHomography.world_to_rays`'s (in front of the
    camera).
    """
    H = plane.world_to_normalized
    lam = 0.5 * (np.linalg.norm(H[:, 0]) + np.linalg.norm(H[:, 1]))
    return plane.world_to_rays(XY) / lam


def sphere_outline_rays(centre, radius_mm: float, n: int = 48) -> np.ndarray:
    """Rays ``(n, 3)`` of the cone tangent to a sphere at camera-frame `centre` (mm)."""
    c = np.asarray(centre, dtype=np.float64).reshape(3)
    dist = float(np.linalg.norm(c))
    if not np.isfinite(dist) or dist <= radius_mm:
        return np.full((n, 3), np.nan)
    d = c / dist
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = cross3(d, helper)
    e1 /= np.linalg.norm(e1)
    e2 = cross3(d, e1)
    alpha = np.arcsin(radius_mm / dist)
    cos_phi, sin_phi = _ring(n)
    return (np.cos(alpha) * d[None, :]
            + np.sin(alpha) * (cos_phi * e1 + sin_phi * e2))


@lru_cache(maxsize=8)
def _ring(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``cos(phi)``, ``sin(phi)`` ``(n, 1)`` of `n` angles evenly around a circle (read-only: a
    sphere's outline asks the same few `n` several times a frame)."""
    phi = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    c.flags.writeable = s.flags.writeable = False
    return c, s


def sphere_image_diameter(camera: CameraModel, centre, diameter_mm: float, n: int = 48) -> float:
    """Apparent diameter (px) of a sphere at camera-frame `centre` (mm), through the lens.

    Twice the mean distance of the projected outline from its centroid; NaN
    when the sphere is behind the camera or its outline leaves the lens
    model's valid region.
    """
    px = camera.rays_to_pixel(sphere_outline_rays(centre, 0.5 * diameter_mm, n))
    if not np.isfinite(px).all():
        return float("nan")
    return float(2.0 * np.linalg.norm(px - px.mean(axis=0), axis=1).mean())


def apparent_radius_px(camera: CameraModel, plane: PlaneHomography, uv,
                       diameter_mm: float) -> float:
    """Apparent radius (px) of a marker sphere whose centre is seen at raw pixel `uv`.

    The pixel's point on the marker plane (`PlaneHomography.pixel_to_world`)
    is the sphere's centre; half its `sphere_image_diameter`. NaN where the
    plane is not seen at `uv`.
    """
    XY = plane.pixel_to_world(camera, np.asarray(uv, dtype=np.float64).reshape(1, 2))
    P = plane_points_camera(plane, XY)[0] if np.isfinite(XY).all() else None
    if P is None or not np.isfinite(P).all() or P[2] <= 0:  # the ray misses the plane in front
        return float("nan")
    return 0.5 * sphere_image_diameter(camera, P, diameter_mm)


def workspace_points(role: str, link_lengths_mm, n: int = 36) -> np.ndarray:
    """World points (mm) where a marker of `role` can be: ``(K, 2)``.

    ``base``: the origin; ``elbow``: the circle of radius ``L1``; ``tip``: the
    annulus ``|L1 - L2| .. L1 + L2`` (no joint limits are known), sampled on
    `n` angles and a few radii.
    """
    L1, L2 = (float(v) for v in link_lengths_mm)
    phi = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    ring = np.column_stack([np.cos(phi), np.sin(phi)])
    if role == "base":
        return np.zeros((1, 2))
    if role == "elbow":
        return L1 * ring
    if role == "tip":
        radii = np.linspace(abs(L1 - L2), L1 + L2, 7)
        pts = [r * ring for r in radii if r > 0]
        if radii[0] <= 0:
            pts.append(np.zeros((1, 2)))
        return np.vstack(pts)
    raise ValueError(f"unknown marker role {role!r}; valid: base, elbow, tip")


def diameter_range_px(camera: CameraModel, plane: PlaneHomography, role: str,
                      diameter_mm: float, link_lengths_mm) -> tuple[float, float] | None:
    """The apparent diameters ``(min, max)`` (px) a marker takes over its workspace.

    Only positions whose centre is in view count (all positions in front of
    the camera when none is: a base outside the view still has a size). The
    range is widened to
    ``(RANGE_FACTOR min - RANGE_PAD_PX, max / RANGE_FACTOR + RANGE_PAD_PX)``.

    Parameters
    ----------
    camera : CameraModel
    plane : PlaneHomography
        The marker-centre plane.
    role : {'base', 'elbow', 'tip'}
    diameter_mm : float
        The sphere's diameter.
    link_lengths_mm : (float, float)

    Returns
    -------
    (float, float) or None
        None when no position of the marker can be seen (all behind the camera).
    """
    XY = workspace_points(role, link_lengths_mm)
    uv = plane.world_to_pixel(camera, XY)
    ok = camera.in_view(uv)
    if not ok.any():
        ok = np.ones(len(XY), bool)
    P = plane_points_camera(plane, XY[ok])
    d = np.array([sphere_image_diameter(camera, p, diameter_mm) for p in P])
    d = d[np.isfinite(d)]
    if not d.size:
        return None
    lo = max(1.0, RANGE_FACTOR * float(d.min()) - RANGE_PAD_PX)
    hi = float(d.max()) / RANGE_FACTOR + RANGE_PAD_PX
    return (lo, hi)


def wide_diameter_range(image_size) -> tuple[float, float]:
    """Marker diameters (px) to accept when nothing is known of the rig.

    From ``max(6, 1 %)`` to 30 % of the image's short side: a sphere smaller
    than that cannot be told from speckle, one larger fills the view.
    """
    short = float(min(image_size))
    return (max(WIDE_MIN_PX, WIDE_MIN_SHARE * short), WIDE_MAX_SHARE * short)
