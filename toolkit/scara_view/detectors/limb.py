"""A sphere's sub-pixel centre from the image's colours at its limb (the ``limb`` centre).

`refine_limb` fits a circle by consensus to sub-pixel edge points (and, with a
lens model, takes the sphere's centre through it; without one, an ellipse
where the limb is one); `lens_limb` fits the sphere's silhouette as the lens
draws it, where the lens draws it further than `NOT_A_CIRCLE_PX` from a circle
(`not_a_circle`). The module docstring of `contour` has the measured errors.
"""

from __future__ import annotations

import numpy as np

from .circle import (
    fit_circle_consensus,
    fit_ellipse_limb,
    limb_points,
    sphere_centre_pixel,
)
from .silhouette import fit_sphere_silhouette


def refine_limb(image: np.ndarray, uv, radius: float, rounds: int = 1,
                min_points: int = 12, camera=None, edge: str = "gradient"
                ) -> tuple[np.ndarray, float, int]:
    """Refine a rough circle on the image's colours: `circle.limb_points` + consensus fit.

    With a `camera`, the centre is then taken through the lens model from the
    kept limb points (`circle.sphere_centre_pixel`): the image of the
    sphere's centre rather than the centre of its image.

    `edge` is `circle.limb_points`'s edge criterion. Returns the centre, the
    radius and the number of edge points used (0 when there were too few and
    the rough circle comes back unchanged).
    """
    c, r, used = np.asarray(uv, float), float(radius), 0
    pts = kept = None
    for _ in range(rounds):
        found = limb_points(image, c, r, edge=edge)
        if len(found) < min_points:
            break
        try:
            c2, r2, _, k2 = fit_circle_consensus(found)
        except ValueError:  # degenerate edge points: keep the rough circle
            break
        if not np.isfinite(c2).all() or np.hypot(*(c2 - c)) > max(2.0, 0.5 * r):
            break
        moved = np.hypot(*(c2 - c))
        c, r, used, pts, kept = c2, r2, int(k2.sum()), found, k2
        if moved < 0.5:
            break
    if camera is not None and pts is not None:
        cone = sphere_centre_pixel(camera, pts[kept])
        if cone is not None and np.hypot(*(cone - c)) < 0.25 * r + 1.0:
            c = cone
    elif pts is not None:
        # No lens model: a sphere off the axis is an ellipse, and a circle fitted by
        # consensus keeps one side of it. Where an ellipse fits the whole limb much better
        # than the circle (not a limb partly hidden, where neither does), take its centre.
        ell = fit_ellipse_limb(pts)
        if ell is not None:
            circle_rms = float(np.sqrt(np.mean((np.hypot(*(pts - c).T) - r) ** 2)))
            if ell[2] < 0.5 * circle_rms and np.hypot(*(ell[0] - c)) < 0.25 * r + 1.0:
                c, r = ell[0], ell[1]
    return c, r, used


#: Where the lens draws a sphere further than this from a circle (px), its silhouette is fitted.
NOT_A_CIRCLE_PX = 0.3


def not_a_circle(camera, axis, half_angle, tol_px: float = NOT_A_CIRCLE_PX) -> bool:
    """Whether the lens draws this sphere more than `tol_px` away from a circle.

    The outline the lens predicts (`silhouette.cone_outline`) is fitted with a
    circle; where the worst point is off by more than `tol_px`, a circle
    fit would put the centre pixels off and the silhouette is fitted
    instead. Elsewhere (most of an ordinary fisheye's field) the circle fit
    through the image edge is kept: it is the better of the two on
    motion-blurred spheres, whose edge is no outline of any cone.
    """
    from .circle import fit_circle
    from .silhouette import cone_outline

    out = cone_outline(camera, axis, half_angle, 32)
    if not np.isfinite(out).all():
        return True
    c, R, _ = fit_circle(out)
    return float(np.abs(np.hypot(*(out - c).T) - R).max()) > tol_px


def lens_limb(image, camera, axis, half_angle):
    """The sphere's silhouette fitted through the lens (`silhouette.fit_sphere_silhouette`),
    or None when its edge is not found (then `refine_limb` takes over)."""
    return fit_sphere_silhouette(image, camera, axis, half_angle)
