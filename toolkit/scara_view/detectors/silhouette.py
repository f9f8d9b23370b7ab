"""A sphere's silhouette as the lens projects it, and its centre from the image edge.

Seen from the camera centre, a sphere of radius ``rho`` at ``S`` fills a
circular cone of rays: the unit rays ``r`` with

    a . r = cos(alpha),   a = S / |S|,   sin(alpha) = rho / |S|

(the rays tangent to the sphere). Its image is that cone mapped through the
lens (`cone_outline`). Near the optical axis it is almost a circle centred on
the image of ``S``; off axis it is not: a pinhole stretches it radially
(perspective), a fisheye squeezes it radially (an equidistant lens at 80
degrees off axis draws it 1.4 times longer along the image edge than across
it), and its centre is not the image of ``S``. A circle fitted in the image
then misses the edge, and a centre taken from it is off by pixels, which at
the edge of a wide lens are tens of millimetres on the marker plane.

`fit_sphere_silhouette` fits the cone itself. Edge points are searched along
rays through the predicted outline (`circle.limb_points` with one radius per
ray), each becomes a unit ray ``r_i`` (`CameraModel.pixel_to_normalized`),
and the cone is fitted to them: ``r_i . b = 1`` with ``b = a / cos(alpha)``
is linear in ``b`` (least squares, weighted so that residuals count in
pixels), so three rays determine a cone. A consensus over triples (as
`circle.fit_circle_consensus` does for circles) ignores a stretch of edge
lost against a dark object. The outline is then predicted from the fit and
the edge searched again; the centre is ``camera.rays_to_pixel(a)``.

Residuals: a ray's angle from the cone, ``acos(a . r_i) - alpha`` (radians),
times the lens's local scale across the outline at that point (pixels per
radian, `outline_scale`), is its distance from the predicted outline in
pixels.

Measured on spheres rendered through a 165-degree fisheye
(`tests/detectors/test_silhouette.py`, docs/accuracy.md): the circle fit's
centre drifts to pixels off with the field angle, the cone fit stays within
a few hundredths of a pixel out to 80 degrees.
"""

from __future__ import annotations

import numpy as np

from ..geometry.camera import cross3
from .circle import limb_points


def pixel_rays(camera, uv) -> np.ndarray:
    """Unit camera-frame rays ``(N, 3)`` of raw pixels ``(N, 2)`` (NaN rows where the lens has none)."""
    xy = camera.pixel_to_normalized(np.asarray(uv, dtype=np.float64).reshape(-1, 2))
    rays = np.concatenate([xy, np.ones((len(xy), 1))], axis=1)
    return rays / np.linalg.norm(rays, axis=1, keepdims=True)


def _basis(axis) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors orthogonal to `axis` and to each other (``e1`` in the image's u sense)."""
    a = np.asarray(axis, dtype=np.float64)
    ref = np.array([0.0, 1.0, 0.0]) if abs(a[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = cross3(ref, a)
    e1 /= np.linalg.norm(e1)
    return e1, cross3(a, e1)


def cone_rays(axis, half_angle: float, n: int = 48) -> np.ndarray:
    """``n`` unit rays ``(n, 3)`` evenly around the cone of `half_angle` about `axis`."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    e1, e2 = _basis(a)
    phi = np.arange(n) * (2 * np.pi / n)
    ring = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2
    return np.cos(half_angle) * a + np.sin(half_angle) * ring


def cone_outline(camera, axis, half_angle: float, n: int = 48) -> np.ndarray:
    """The raw-pixel outline ``(n, 2)`` of the cone of `half_angle` (radians) about `axis`.

    This is the silhouette of a sphere whose centre lies along `axis` and
    subtends `half_angle`; rays the lens cannot image come back NaN.
    """
    return camera.rays_to_pixel(cone_rays(axis, half_angle, n))


def outline_scale(camera, axis, half_angle: float, n: int = 48, eps: float = 1e-4) -> np.ndarray:
    """Pixels per radian across the outline at each of its `n` points (`cone_outline` order).

    How far the outline moves in the image when the cone widens by ``eps``:
    converts an angular residual into pixels.
    """
    # Both outlines through the lens in one call (each ray is projected on its own).
    ab = camera.rays_to_pixel(np.concatenate([cone_rays(axis, half_angle - eps, n),
                                              cone_rays(axis, half_angle + eps, n)]))
    return np.linalg.norm(ab[n:] - ab[:n], axis=1) / (2 * eps)


def fit_cone(rays, weights=None) -> tuple[np.ndarray, float]:
    """Least-squares cone through unit rays ``(N, 3)``, N >= 3: ``r_i . b = 1``.

    Returns the unit axis ``a = b / |b|`` and the half-angle
    ``alpha = acos(1 / |b|)``; raises ``ValueError`` when the rays do not
    determine a cone in front of the camera.
    """
    r = np.asarray(rays, dtype=np.float64).reshape(-1, 3)
    w = np.ones(len(r)) if weights is None else np.asarray(weights, dtype=np.float64).ravel()
    if len(r) < 3:
        raise ValueError(f"a cone fit needs at least 3 rays, got {len(r)}")
    b, *_ = np.linalg.lstsq(r * w[:, None], w, rcond=None)
    nb = float(np.linalg.norm(b))
    if not np.isfinite(b).all() or nb <= 1.0:
        raise ValueError("the rays do not determine a cone")
    a = b / nb
    if a[2] <= 0:
        raise ValueError("the cone's axis points behind the camera")
    return a, float(np.arccos(1.0 / nb))


def cone_residuals(rays, axis, half_angle: float) -> np.ndarray:
    """Angle of each ray from the cone's surface, radians (positive outside)."""
    c = np.clip(np.asarray(rays, dtype=np.float64).reshape(-1, 3) @ np.asarray(axis), -1.0, 1.0)
    return np.arccos(c) - half_angle


def fit_cone_consensus(rays, scale, tol_px: float = 0.5, n_random: int = 40, seed: int = 0
                       ) -> tuple[np.ndarray, float, float, np.ndarray]:
    """Cone fit by consensus: the cone most rays lie on, within `tol_px` pixels.

    Parameters
    ----------
    rays : (N, 3) array_like
        Unit rays of edge points, ordered around the outline.
    scale : (N,) array_like
        Pixels per radian across the outline at each point (`outline_scale`).
    tol_px : float
        Inlier distance from the outline, pixels.
    n_random : int
        Random triples besides the evenly spread ones (fixed `seed`).

    Returns
    -------
    axis : (3,) ndarray
    half_angle : float
    rms_px : float
        RMS distance of the inliers from the fitted outline, pixels.
    kept : (N,) bool ndarray
    """
    from .circle import _triples

    r = np.asarray(rays, dtype=np.float64).reshape(-1, 3)
    s = np.asarray(scale, dtype=np.float64).ravel()
    n = len(r)
    if n < 6:
        a, al = fit_cone(r, s)
        res = cone_residuals(r, a, al) * s
        return a, al, float(np.sqrt(np.mean(res ** 2))), np.ones(n, bool)
    idx = _triples(n, n_random, seed)
    R3 = r[idx]                                          # (T, 3, 3)
    with np.errstate(all="ignore"):
        det = np.linalg.det(R3)
        good = np.abs(det) > 1e-12
        b = np.full((len(idx), 3), np.nan)
        b[good] = np.linalg.solve(R3[good], np.ones((int(good.sum()), 3, 1)))[..., 0]
        nb = np.linalg.norm(b, axis=1)
        good &= np.isfinite(nb) & (nb > 1.0)
        a = b[good] / nb[good, None]
        al = np.arccos(1.0 / nb[good])
        res = np.abs(np.arccos(np.clip(r @ a.T, -1, 1)).T - al[:, None]) * s[None, :]
    if not len(a):
        raise ValueError("no triple of rays determines a cone")
    votes = (res <= tol_px).sum(axis=1)
    best = int(np.argmax(votes))
    kept = res[best] <= tol_px
    if kept.sum() < 3:
        kept = np.ones(n, bool)
    axis, half = fit_cone(r[kept], s[kept])
    # Re-choose the inliers around the refit, then fit them once more.
    kept2 = np.abs(cone_residuals(r, axis, half) * s) <= tol_px
    if kept2.sum() >= 3:
        kept = kept2
        axis, half = fit_cone(r[kept], s[kept])
    res = cone_residuals(r[kept], axis, half) * s[kept]
    return axis, half, float(np.sqrt(np.mean(res ** 2))), kept


def gnomonic(camera, points, axis, rays=None) -> np.ndarray:
    """Raw pixels ``(N, 2)`` on the plane tangent to the view sphere at `axis`, in pixels.

    Each pixel's ray ``r`` is expressed in a frame whose ``z`` is `axis` and
    divided by its ``z`` (a pinhole camera turned towards `axis`), scaled by
    the mean focal length. A sphere whose centre lies along `axis` is an
    exact circle there, whatever the lens did to it: the place to judge a
    blob's roundness. `rays`, if given, are `pixel_rays` of `points` (computed once
    by a caller that needs them too).
    """
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    e1, e2 = _basis(a)
    r = pixel_rays(camera, points) if rays is None else rays
    z = r @ a
    f = 0.5 * (camera.K[0, 0] + camera.K[1, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        return f * np.stack([r @ e1, r @ e2], axis=1) / z[:, None]


def rough_cone(camera, points, rays=None) -> tuple[np.ndarray, float] | None:
    """A first cone from outline pixels (a blob's contour): least squares, or None.

    `rays`, if given, are `pixel_rays` of `points`.
    """
    rays = pixel_rays(camera, points) if rays is None else rays
    rays = rays[np.isfinite(rays).all(axis=1)]
    if len(rays) < 3:
        return None
    try:
        return fit_cone(rays)
    except (ValueError, np.linalg.LinAlgError):
        return None


def fit_sphere_silhouette(image, camera, axis, half_angle: float, rounds: int = 3,
                          n_rays: int = 48, min_points: int = 12, tol_px: float = 0.5,
                          edge: str = "gradient"):
    """Refine a sphere's cone on the image's colours; return its centre pixel.

    Each round predicts the outline of the current cone (`cone_outline`),
    searches the edge across it (`circle.limb_points`, one expected radius
    per ray from the outline's centre), turns the edge points into rays and
    fits a cone by consensus (`fit_cone_consensus`). It stops when the centre
    moves less than 0.05 px.

    Parameters
    ----------
    image : (H, W, 3) ndarray
        The raw frame.
    camera : CameraModel
    axis : (3,) array_like
        Rough direction of the sphere's centre (unit ray).
    half_angle : float
        Rough angular radius, radians.
    rounds, n_rays, min_points, tol_px, edge
        Rounds at most; edge rays; fewest edge points for a fit; inlier
        distance in pixels; `circle.limb_points`'s edge criterion.

    Returns
    -------
    dict or None
        ``uv`` (the centre's pixel), ``axis``, ``half_angle``, ``radius_px``
        (the mean distance from `uv` to the outline), ``outline`` (n_rays, 2),
        ``used`` (edge points kept), ``rms_px``; None when the edge could not
        be found (too few points, the cone leaves the lens's reach).
    """
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    al = float(half_angle)
    out = None
    outline = cone_outline(camera, a, al, n_rays)
    c = camera.rays_to_pixel(a[None])[0]
    for _ in range(rounds):
        if not (np.isfinite(outline).all() and np.isfinite(c).all()):
            return out
        vec = outline - c
        rad = np.linalg.norm(vec, axis=1)
        if not (rad > 1.0).all():
            return out
        pts, ray_of = limb_points(image, c, rad, directions=vec / rad[:, None], edge=edge,
                                  return_index=True)
        if len(pts) < min_points:
            return out
        rays = pixel_rays(camera, pts)
        # Pixels per radian at the outline point each edge point was searched from.
        scale = outline_scale(camera, a, al, n_rays)[ray_of]
        ok = np.isfinite(rays).all(axis=1) & np.isfinite(scale)
        if ok.sum() < min_points:
            return out
        try:
            a2, al2, rms, kept = fit_cone_consensus(rays[ok], scale[ok], tol_px)
        except (ValueError, np.linalg.LinAlgError):
            return out
        uv = camera.rays_to_pixel(a2[None])[0]
        if not np.isfinite(uv).all():
            return out
        moved = float(np.hypot(*(uv - c)))
        if moved > max(2.0, 0.5 * float(rad.mean())):
            return out  # the edge found is not this blob's
        a, al = a2, al2
        new_outline = cone_outline(camera, a, al, n_rays)
        out = {"uv": uv, "axis": a, "half_angle": al,
               "radius_px": float(np.nanmean(np.linalg.norm(new_outline - uv, axis=1))),
               "outline": new_outline, "used": int(kept.sum()), "rms_px": rms}
        if moved < 0.05:
            break
        outline, c = new_outline, uv  # the next round starts from this cone
    return out
