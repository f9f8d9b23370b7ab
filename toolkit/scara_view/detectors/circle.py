"""Circle fits to the outline of a marker's silhouette, for sub-pixel centres.

A painted sphere's colour mask is not a disc: its dark underside can fail the
V threshold and its highlight the S threshold, so the mask's centroid is
pulled towards the lit side by about a pixel. The outline where the sphere
meets the background (the limb) is still a circle, and the places where the
mask fell short lie *inside* it. `fit_circle_robust` therefore fits a circle to
the outline and drops the points that lie well inside the fit, refitting until
the set settles.

Fits
----
`fit_circle` is the algebraic (Kasa) fit, solving in the least-squares sense

    u^2 + v^2 + D u + E v + F = 0,   centre = -(D, E) / 2,   R^2 = |centre|^2 - F,

followed by a few Gauss-Newton steps on the geometric residuals
``r_i = |p_i - c| - R``, which removes the Kasa fit's bias on partial arcs.
"""

from __future__ import annotations

import numpy as np


def fit_circle(points, weights=None, iterations: int = 5) -> tuple[np.ndarray, float, float]:
    """Least-squares circle through points.

    Parameters
    ----------
    points : (N, 2) array_like
        Points on the circle, N >= 3.
    weights : (N,) array_like, optional
        Non-negative weights of the points.
    iterations : int
        Gauss-Newton steps on the geometric residuals after the algebraic fit.

    Returns
    -------
    centre : (2,) ndarray
    radius : float
    rms : float
        RMS of the geometric residuals ``|p - centre| - radius`` (weighted).
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    w = np.ones(len(p)) if weights is None else np.asarray(weights, dtype=np.float64).ravel()
    if len(p) < 3 or np.count_nonzero(w) < 3:
        raise ValueError(f"a circle fit needs at least 3 points, got {np.count_nonzero(w)}")
    mean = (w @ p) / w.sum()
    q = p - mean  # centred for conditioning
    A = np.column_stack([q, np.ones(len(q))])
    b = -(q * q).sum(axis=1)
    Aw = A * w[:, None]
    try:
        D, E, F = np.linalg.solve(Aw.T @ A, Aw.T @ b)
    except np.linalg.LinAlgError:
        raise ValueError("the points are collinear: no circle fits them") from None
    c = -0.5 * np.array([D, E])
    R = float(np.sqrt(max(c @ c - F, 1e-12)))
    for _ in range(iterations):
        d = q - c
        dist = np.maximum(np.sqrt((d * d).sum(axis=1)), 1e-12)
        res = dist - R
        # d res / d c = -(q - c) / dist, d res / d R = -1
        A[:, :2] = -d / dist[:, None]
        A[:, 2] = -1.0
        Aw = A * w[:, None]
        try:
            step = np.linalg.solve(Aw.T @ A, -(Aw.T @ res))
        except np.linalg.LinAlgError:
            break
        c = c + step[:2]
        R = float(R + step[2])
        if np.abs(step).max() < 1e-4:
            break
    d = q - c
    res = np.sqrt((d * d).sum(axis=1)) - R
    rms = float(np.sqrt((w @ (res * res)) / w.sum()))
    return c + mean, abs(R), rms


def fit_circle_robust(points, inside_tol: float = 1.0, outside_tol: float = 3.0,
                      min_fraction: float = 0.4, max_rounds: int = 6
                      ) -> tuple[np.ndarray, float, float, np.ndarray]:
    """Circle fit that ignores outline points well inside (or far outside) the circle.

    Each round fits the kept points with `fit_circle`, then keeps the points
    whose residual ``r = |p - c| - R`` lies in ``[-inside_tol, outside_tol]``.
    Points inside are where the mask fell short of the limb (a dark side, a
    highlight on the edge); points outside are blobs touching the marker.

    Parameters
    ----------
    points : (N, 2) array_like
        Outline points, pixels.
    inside_tol, outside_tol : float
        Residual limits in pixels.
    min_fraction : float
        Stop dropping points when fewer than this fraction would remain.
    max_rounds : int
        Refits at most.

    Returns
    -------
    centre : (2,) ndarray
    radius : float
    rms : float
        RMS residual of the kept points.
    kept : (N,) bool ndarray
        The points used by the final fit.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    kept = np.ones(len(p), bool)
    c, R, rms = fit_circle(p)
    for _ in range(max_rounds):
        res = np.hypot(*(p - c).T) - R
        new = (res >= -inside_tol) & (res <= outside_tol)
        if new.sum() < max(3, min_fraction * len(p)) or np.array_equal(new, kept):
            break
        kept = new
        c, R, rms = fit_circle(p[kept])
    return c, R, rms, kept


def limb_points(image: np.ndarray, centre, radius: float, n_rays: int = 48,
                band: float | None = None, step: float = 0.5, min_contrast: float = 12.0
                ) -> np.ndarray:
    """Sub-pixel points on a round blob's edge, from the image colours.

    Along each of `n_rays` rays from `centre`, the colour profile ``p(r)`` is
    sampled (bilinear) across the rough edge at `radius`. The blob's own
    colour ``M`` is the mean of the profile ``band`` to ``2 band`` pixels
    inside the edge, the background's ``B`` as far outside; an edge pixel is a
    mix ``p = a M + (1 - a) B``, so

        a(r) = (p(r) - B) . (M - B) / |M - B|^2

    and the edge is where ``a`` crosses 1/2 (linear interpolation between
    samples). That point does not move with the blob's brightness: a
    threshold on a dark side, or on JPEG's blurred chroma, sits further in
    than on a lit side, this does not. Rays with too little contrast
    (``|M - B| < min_contrast``), leaving the image, or without a clean
    crossing are dropped.

    Parameters
    ----------
    image : (H, W, 3) or (H, W) ndarray
        The raw frame (BGR); `centre` is in its pixel coordinates.
    centre : (2,) array_like
        Rough centre ``(u, v)``.
    radius : float
        Rough radius in pixels (within about ``band`` of the truth).
    n_rays : int
        Rays, evenly spaced in angle.
    band : float, optional
        Default ``clip(radius / 5, 1.5, 4)`` pixels.
    step : float
        Sample spacing along a ray, pixels.
    min_contrast : float
        Smallest ``|M - B|`` in grey levels for a ray to count.

    Returns
    -------
    (K, 2) ndarray
        Edge points ``(u, v)``, K <= n_rays.
    """
    import cv2

    img = np.asarray(image)
    if img.ndim == 2:
        img = img[..., None]
    h, w = img.shape[:2]
    c = np.asarray(centre, dtype=np.float64).ravel()
    if band is None:
        band = float(np.clip(radius / 5.0, 1.5, 4.0))
    reach = 2.0 * band
    r = np.arange(max(radius - reach, 0.0), radius + reach + 1e-9, step)
    theta = np.arange(n_rays) * (2 * np.pi / n_rays)
    dirs = np.column_stack([np.cos(theta), np.sin(theta)])
    u = c[0] + dirs[:, 0:1] * r[None, :]
    v = c[1] + dirs[:, 1:2] * r[None, :]
    inside_img = ((u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)).all(axis=1)
    prof = cv2.remap(img, u.astype(np.float32), v.astype(np.float32), cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE).astype(np.float64)
    prof = prof.reshape(n_rays, len(r), -1)
    inner = (r >= radius - reach) & (r <= radius - band)
    outer = (r >= radius + band) & (r <= radius + reach)
    if not inner.any() or not outer.any():
        return np.empty((0, 2))
    M = prof[:, inner].mean(axis=1)
    B = prof[:, outer].mean(axis=1)
    d = M - B
    dd = (d * d).sum(axis=1)
    ok = inside_img & (np.sqrt(dd) >= min_contrast)
    a = ((prof - B[:, None, :]) * d[:, None, :]).sum(axis=2) / np.maximum(dd, 1e-9)[:, None]
    # The last sample from the inside where a >= 1/2, followed by one below.
    above = a >= 0.5
    cross = above[:, :-1] & ~above[:, 1:]
    mid = (r[:-1] >= radius - band) & (r[1:] <= radius + band)
    cross &= mid[None, :]
    has = cross.any(axis=1)
    # A clean edge crosses once within the band.
    ok &= has & (cross.sum(axis=1) == 1)
    k = np.argmax(cross, axis=1)
    rows = np.arange(n_rays)
    a0, a1 = a[rows, k], a[rows, k + 1]
    t = np.clip((a0 - 0.5) / np.maximum(a0 - a1, 1e-9), 0.0, 1.0)
    re = r[k] + t * step
    pts = c[None, :] + dirs * re[:, None]
    return pts[ok]
