"""Ray casting through a calibrated lens: one unit ray per pixel, and ray-object hits.

The lens is inverted once per camera: every pixel centre ``(u, v)`` is
undistorted with ``CameraModel.pixel_to_normalized`` to ``(x, y)`` and becomes
the unit ray ``d = (x, y, 1) / |(x, y, 1)|`` in the camera frame. A ray
``p(s) = C + s d`` (``s`` in mm, ``|d| = 1``) is then intersected analytically:

* plane ``n . p = c``:  ``s = (c - n . C) / (n . d)``
* sphere (centre ``S``, radius ``r``): with ``s0 = d . (S - C)`` and the ray's
  distance from the centre ``rho^2 = |S - C|^2 - s0^2``, the front hit is
  ``s = s0 - sqrt(r^2 - rho^2)``
* capsule (segment ``A B``, radius ``r``): the nearer of the infinite cylinder
  hit (kept when its foot lies between ``A`` and ``B``) and the two end spheres.

Edges are anti-aliased analytically: a pixel's footprint at range ``s`` is
``s * w`` mm (``w`` the angle between neighbouring rays), so the coverage of an
object whose surface lies ``rho`` from the ray is
``clip((r - rho) / (s w) + 1/2, 0, 1)``.
"""

from __future__ import annotations

import numpy as np

from ..geometry.camera import CameraModel

_RAY_CACHE: dict = {}


def _camera_key(camera: CameraModel, scale: int) -> tuple:
    return (camera.model, camera.K.tobytes(), camera.D.tobytes(), camera.image_size, scale)


def pinhole_max_radius(camera: CameraModel) -> float:
    """Normalized radius up to which a pinhole model's radial distortion keeps growing.

    Beyond it the Brown-Conrady polynomial folds back, so rays that far off
    axis do not land in the image at all (inf for a fisheye camera).
    """
    if camera.model != "pinhole":
        return float("inf")
    D = np.zeros(8)
    D[: min(camera.D.size, 8)] = camera.D[:8]
    k1, k2, _, _, k3, k4, k5, k6 = D
    r = np.linspace(0, 4, 8001)
    r2 = r * r
    rd = r * (1 + k1 * r2 + k2 * r2**2 + k3 * r2**3) / (1 + k4 * r2 + k5 * r2**2 + k6 * r2**3)
    grows = np.diff(rd) > 0
    return float(r[int(np.argmin(grows))]) if not grows.all() else float(r[-1])


def lens_images(camera: CameraModel, rays_cam) -> np.ndarray:
    """Whether the lens images camera-frame points at all (ignoring the image bounds).

    A fisheye sees rays less than 90 degrees off axis; a pinhole model sees
    points in front of it within its monotonic distortion range.
    """
    rays = np.asarray(rays_cam, dtype=np.float64).reshape(-1, 3)
    if camera.model == "pinhole":
        with np.errstate(invalid="ignore", divide="ignore"):
            rn = np.hypot(rays[:, 0], rays[:, 1]) / rays[:, 2]
        return (rays[:, 2] > 0) & (rn <= pinhole_max_radius(camera))
    theta = np.arctan2(np.hypot(rays[:, 0], rays[:, 1]), rays[:, 2])
    return theta < np.pi / 2


def project_valid(camera: CameraModel, rays_cam) -> tuple[np.ndarray, np.ndarray]:
    """Raw pixels of camera-frame points and whether they land in the image.

    Parameters
    ----------
    camera : CameraModel
    rays_cam : (N, 3) array_like
        Points or rays in the camera frame.

    Returns
    -------
    uv : (N, 2) ndarray
        Raw pixels (may lie outside the image).
    ok : (N,) bool ndarray
        The lens images the point (`lens_images`) and it falls inside the
        image and a fisheye's image circle (`CameraModel.in_view`).
    """
    rays = np.asarray(rays_cam, dtype=np.float64).reshape(-1, 3)
    uv = camera.rays_to_pixel(rays)
    return uv, camera.in_view(uv) & lens_images(camera, rays)


def pixel_rays(camera: CameraModel, scale: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Unit rays of every pixel (cached per camera).

    Parameters
    ----------
    camera : CameraModel
    scale : int
        Supersampling: rays of a grid `scale` times finer than the pixels
        (sample centres at ``(i + 0.5) / scale - 0.5``), interpolated from the
        pixel rays.

    Returns
    -------
    rays : (H*scale, W*scale, 3) float32 ndarray
        Unit rays in the camera frame.
    valid : (H*scale, W*scale) bool ndarray
        Pixels that see the scene (inside a fisheye's image circle).
    """
    key = _camera_key(camera, scale)
    if key in _RAY_CACHE:
        return _RAY_CACHE[key]
    import cv2

    w, h = camera.image_size
    if scale == 1:
        rays, valid = _exact_rays_coarse(camera, step=4)
    else:
        base, base_valid = pixel_rays(camera, 1)
        rays = cv2.resize(base, (w * scale, h * scale), interpolation=cv2.INTER_LINEAR)
        rays /= np.linalg.norm(rays, axis=2, keepdims=True)
        valid = cv2.resize(base_valid.astype(np.uint8), (w * scale, h * scale),
                           interpolation=cv2.INTER_NEAREST).astype(bool)
    if len(_RAY_CACHE) > 8:
        _RAY_CACHE.clear()
    _RAY_CACHE[key] = (rays, valid)
    return rays, valid


def _exact_rays_coarse(camera: CameraModel, step: int):
    """Undistort a grid every `step` pixels exactly, interpolate bilinearly in between.

    The rays vary smoothly over the image, so this costs a sixteenth of the
    undistortion and stays within ~0.01 px of the exact inverse.
    """
    import cv2

    w, h = camera.image_size
    # cv2.resize puts fine pixel j at coarse coordinate (j + 0.5) / step - 0.5, so a
    # coarse grid starting at pixel g0 = step / 2 - 0.5 - pad lines fine pixel j up
    # with image pixel j - pad exactly.
    pad = 2 * step
    g0 = step / 2 - 0.5 - pad
    nu = int(np.ceil((w + 2 * pad) / step))
    nv = int(np.ceil((h + 2 * pad) / step))
    gu = g0 + step * np.arange(nu, dtype=np.float64)
    gv = g0 + step * np.arange(nv, dtype=np.float64)
    u, v = np.meshgrid(gu, gv)
    uv = np.stack([u.ravel(), v.ravel()], axis=1)
    xy = camera.pixel_to_normalized(uv)
    rays = np.concatenate([xy, np.ones((xy.shape[0], 1))], axis=1)
    # Where the model folds back, undistortion is not an inverse: mark those.
    back = camera.rays_to_pixel(rays)
    good = np.isfinite(xy).all(axis=1) & (np.linalg.norm(back - uv, axis=1) < 0.5)
    rays[~good] = (0.0, 0.0, 1.0)
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    coarse = rays.reshape(nv, nu, 3).astype(np.float32)
    fine = cv2.resize(coarse, (nu * step, nv * step), interpolation=cv2.INTER_LINEAR)
    fine = np.ascontiguousarray(fine[pad:pad + h, pad:pad + w])
    fine /= np.linalg.norm(fine, axis=2, keepdims=True)
    valid = cv2.resize(good.reshape(nv, nu).astype(np.uint8), (nu * step, nv * step),
                       interpolation=cv2.INTER_NEAREST)[pad:pad + h, pad:pad + w].astype(bool)
    px, py = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    r = camera.valid_mask_radius()
    if r is not None:
        valid &= np.hypot(px - camera.K[0, 2], py - camera.K[1, 2]) <= r
    return fine, valid


def ray_footprint(rays: np.ndarray) -> np.ndarray:
    """Angle (radians) between neighbouring rays: a pixel's angular size ``w``."""
    du = np.linalg.norm(np.diff(rays, axis=1), axis=2)
    dv = np.linalg.norm(np.diff(rays, axis=0), axis=2)
    du = np.concatenate([du, du[:, -1:]], axis=1)
    dv = np.concatenate([dv, dv[-1:, :]], axis=0)
    return np.sqrt(du * dv).astype(np.float32)


def hit_plane(origin, dirs, normal, offset) -> np.ndarray:
    """Range ``s`` to the plane ``normal . p = offset`` (inf when missed or behind)."""
    n = np.asarray(normal, dtype=np.float32)
    denom = dirs @ n
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (np.float32(offset) - np.float32(np.dot(n, origin))) / denom
    s[~np.isfinite(s) | (s <= 0)] = np.inf
    return s


def hit_sphere(origin, dirs, centre, radius):
    """Front hit of rays with a sphere.

    Parameters
    ----------
    origin : (3,) array_like
        Ray origin ``C``.
    dirs : (..., 3) ndarray
        Unit ray directions.
    centre : (3,) array_like
    radius : float

    Returns
    -------
    s : (...) ndarray
        Range to the front surface; at rays that miss, the range of closest
        approach (use `rho` to tell).
    rho : (...) ndarray
        Distance of each ray from the centre.
    normal : (..., 3) ndarray
        Outward unit normal at the hit (at the silhouette for near misses).
    """
    oc = (np.asarray(centre, dtype=np.float64) - np.asarray(origin, dtype=np.float64))
    oc = oc.astype(np.float32)
    s0 = dirs @ oc
    rho2 = np.maximum(np.float32(oc @ oc) - s0 * s0, 0)
    thc = np.sqrt(np.maximum(np.float32(radius * radius) - rho2, 0))
    s = s0 - thc
    p = dirs * s[..., None] - oc  # hit point relative to the centre
    normal = p / np.maximum(np.linalg.norm(p, axis=-1, keepdims=True), 1e-6)
    return s, np.sqrt(rho2), normal


def hit_capsule(origin, dirs, a, b, radius):
    """Front hit of rays with a capsule: the segment ``a b`` swept by a ball of `radius`.

    Returns
    -------
    s, rho, normal
        As in `hit_sphere`; `rho` is the distance between each ray and the segment.
    """
    C = np.asarray(origin, dtype=np.float64)
    A = np.asarray(a, dtype=np.float64)
    B = np.asarray(b, dtype=np.float64)
    axis = B - A
    length = float(np.linalg.norm(axis))
    if length < 1e-9:
        return hit_sphere(origin, dirs, A, radius)
    e = (axis / length).astype(np.float32)
    w0 = (C - A).astype(np.float32)
    # Closest points between the ray line C + s d and the axis line A + q e.
    bde = dirs @ e  # cos of the angle between ray and axis
    dw = dirs @ w0
    ew = np.float32(e @ w0)
    denom = 1.0 - bde * bde
    safe = np.maximum(denom, 1e-6)
    q = (ew - bde * dw) / safe
    q = np.where(denom > 1e-6, q, 0.0)
    q = np.clip(q, 0.0, length)
    s_close = q * bde - dw  # ray parameter nearest to the clamped axis point
    s_close = np.maximum(s_close, 0)
    foot = A.astype(np.float32) + q[..., None] * e
    diff = C.astype(np.float32) + dirs * s_close[..., None] - foot
    rho = np.linalg.norm(diff, axis=-1)

    # Infinite cylinder: |w0 + s d - ((w0 + s d) . e) e|^2 = r^2.
    dp = dirs - bde[..., None] * e
    wp = w0 - ew * e
    qa = np.sum(dp * dp, axis=-1)
    qb = 2 * np.sum(dp * wp, axis=-1)
    qc = np.float32(wp @ wp - radius * radius)
    disc = qb * qb - 4 * qa * qc
    with np.errstate(invalid="ignore", divide="ignore"):
        s_cyl = (-qb - np.sqrt(np.maximum(disc, 0))) / (2 * np.maximum(qa, 1e-9))
    q_cyl = ew + s_cyl * bde
    s_cyl = np.where((disc >= 0) & (q_cyl >= 0) & (q_cyl <= length) & (s_cyl > 0), s_cyl, np.inf)

    sa, rha, na = hit_sphere(C, dirs, A, radius)
    sb, rhb, nb = hit_sphere(C, dirs, B, radius)
    sa = np.where(rha <= radius, sa, np.inf)
    sb = np.where(rhb <= radius, sb, np.inf)
    s = np.minimum(s_cyl, np.minimum(sa, sb))
    hit = np.isfinite(s)
    s = np.where(hit, s, s_close)

    p = C.astype(np.float32) + dirs * s[..., None]
    qq = np.clip((p - A.astype(np.float32)) @ e, 0, length)
    n = p - (A.astype(np.float32) + qq[..., None] * e)
    normal = n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-6)
    return s, rho, normal


def coverage(rho, radius, s, footprint) -> np.ndarray:
    """Anti-aliased coverage ``clip((radius - rho) / (s w) + 1/2, 0, 1)`` of a pixel."""
    pix = np.maximum(s * footprint, 1e-3)
    return np.clip((np.float32(radius) - rho) / pix + 0.5, 0.0, 1.0)


def bbox_of_points(uv, ok, size, pad: int = 3):
    """Integer ``(x0, y0, x1, y1)`` box (exclusive ends) around pixels, clipped; None if empty."""
    uv = np.asarray(uv)
    if not np.any(ok):
        return None
    pts = uv[ok & np.isfinite(uv).all(axis=1)]
    if pts.size == 0:
        return None
    w, h = size
    x0 = int(np.floor(pts[:, 0].min())) - pad
    y0 = int(np.floor(pts[:, 1].min())) - pad
    x1 = int(np.ceil(pts[:, 0].max())) + pad + 1
    y1 = int(np.ceil(pts[:, 1].max())) + pad + 1
    x0, y0 = max(x0, 0), max(y0, 0)
    x1, y1 = min(x1, w), min(y1, h)
    if x1 <= x0 or y1 <= y0:
        return None
    return x0, y0, x1, y1
