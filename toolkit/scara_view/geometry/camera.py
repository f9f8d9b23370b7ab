"""Camera intrinsics: raw (distorted) pixels <-> undistorted normalized coordinates.

Two lens models, both OpenCV's:

* ``fisheye`` -- Kannala-Brandt, ``cv2.fisheye``, 4 coefficients ``k1..k4``.
  A ray at angle ``theta`` from the optical axis lands at radius
  ``theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)``
  in the normalized image, then ``u = fx x_d + cx``, ``v = fy y_d + cy``.
* ``pinhole`` -- Brown-Conrady, ``cv2.undistortPoints`` / ``cv2.projectPoints``
  with 4, 5, 8, 12 or 14 coefficients.

*Normalized* coordinates are the ray ``(X_c / Z_c, Y_c / Z_c)`` in the camera
frame; pixels follow OpenCV's convention, ``(u, v) = (column, row)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

MODELS = ("fisheye", "pinhole")
# Iterate the inverse distortion to convergence (OpenCV's pinhole default is 5 fixed steps).
_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-14)


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics of one camera.

    Parameters
    ----------
    model : {'fisheye', 'pinhole'}
        Lens model.
    K : (3, 3) ndarray
        Camera matrix.
    D : (N,) ndarray
        Distortion coefficients (4 for fisheye).
    image_size : (int, int)
        ``(width, height)`` in pixels of the raw images.
    rms_px : float, optional
        Reprojection RMS of the calibration, NaN when unknown.
    """

    model: str
    K: np.ndarray
    D: np.ndarray
    image_size: tuple[int, int]
    rms_px: float = float("nan")
    _cache: dict = field(default_factory=dict, repr=False, compare=False, hash=False)

    def __post_init__(self):
        if self.model not in MODELS:
            raise ValueError(f"camera model {self.model!r} is not one of {', '.join(MODELS)}")
        K = np.asarray(self.K, dtype=np.float64).reshape(3, 3)
        D = np.asarray(self.D, dtype=np.float64).ravel()
        if self.model == "fisheye" and D.size != 4:
            raise ValueError(f"a fisheye camera has 4 distortion coefficients, got {D.size}")
        if self.model == "pinhole" and D.size not in (4, 5, 8, 12, 14):
            raise ValueError(
                f"a pinhole camera has 4, 5, 8, 12 or 14 distortion coefficients, got {D.size}"
            )
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "D", D)
        object.__setattr__(self, "image_size", (int(self.image_size[0]), int(self.image_size[1])))

    @property
    def width(self) -> int:
        return self.image_size[0]

    @property
    def height(self) -> int:
        return self.image_size[1]

    # -- points -------------------------------------------------------------
    def pixel_to_normalized(self, uv) -> np.ndarray:
        """Undistort raw pixels to normalized coordinates.

        Parameters
        ----------
        uv : (N, 2) or (2,) array_like
            Raw pixel coordinates. NaN rows stay NaN.

        Returns
        -------
        xy : ndarray, same shape as `uv`
            Normalized coordinates ``(X_c / Z_c, Y_c / Z_c)``.
        """
        uv = np.asarray(uv, dtype=np.float64)
        pts = uv.reshape(-1, 1, 2)
        out = np.full_like(pts, np.nan)
        ok = np.isfinite(pts).all(axis=2).ravel()
        if ok.any():
            undistort = cv2.fisheye.undistortPoints if self.model == "fisheye" else cv2.undistortPoints
            out[ok] = undistort(pts[ok], self.K, self.D, criteria=_UNDISTORT_CRITERIA)
        return out.reshape(uv.shape)

    def normalized_to_pixel(self, xy) -> np.ndarray:
        """Distort normalized coordinates to raw pixels (inverse of `pixel_to_normalized`)."""
        xy = np.asarray(xy, dtype=np.float64)
        pts = xy.reshape(-1, 1, 2)
        out = np.full_like(pts, np.nan)
        ok = np.isfinite(pts).all(axis=2).ravel()
        if ok.any():
            out[ok] = self.rays_to_pixel(
                np.concatenate([pts[ok].reshape(-1, 2), np.ones((int(ok.sum()), 1))], axis=1)
            ).reshape(-1, 1, 2)
        return out.reshape(xy.shape)

    def rays_to_pixel(self, rays) -> np.ndarray:
        """Project camera-frame points or rays ``(N, 3)`` to raw pixels ``(N, 2)``.

        Points behind the camera (``Z_c <= 0``) are valid for a fisheye only
        within its model; for a pinhole camera they come back NaN.
        """
        rays = np.asarray(rays, dtype=np.float64).reshape(-1, 1, 3)
        zero = np.zeros(3)
        if self.model == "fisheye":
            px, _ = cv2.fisheye.projectPoints(rays, zero, zero, self.K, self.D)
        else:
            px, _ = cv2.projectPoints(rays, zero, zero, self.K, self.D)
            px[rays[:, :, 2] <= 0] = np.nan
        return px.reshape(-1, 2)

    # -- images -------------------------------------------------------------
    def valid_mask_radius(self) -> float | None:
        """Radius in pixels of the fisheye's image circle around the principal point.

        A Kannala-Brandt model is only monotonic up to some ray angle; beyond
        that it folds back. This returns the radius where ``theta_d`` stops
        growing (capped at 90 degrees off-axis for a fisheye), or ``None`` for
        a pinhole camera.
        """
        if self.model != "fisheye":
            return None
        if "circle" not in self._cache:
            theta = np.linspace(0, np.pi / 2, 2000)
            k1, k2, k3, k4 = self.D
            t2 = theta * theta
            theta_d = theta * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
            grows = np.diff(theta_d) > 0
            last = int(np.argmin(grows)) if not grows.all() else len(grows)
            f = 0.5 * (self.K[0, 0] + self.K[1, 1])
            self._cache["circle"] = float(theta_d[last] * f)
        return self._cache["circle"]

    def in_view(self, uv, margin: float = 0.0) -> np.ndarray:
        """True where a raw pixel lies inside the image (and the fisheye circle)."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        u, v = uv[:, 0], uv[:, 1]
        ok = (u >= -0.5 + margin) & (v >= -0.5 + margin)
        ok &= (u <= self.width - 0.5 - margin) & (v <= self.height - 0.5 - margin)
        r = self.valid_mask_radius()
        if r is not None:
            ok &= np.hypot(u - self.K[0, 2], v - self.K[1, 2]) <= r - margin
        return ok & np.isfinite(uv).all(axis=1)

    def undistort_maps(self, size: tuple[int, int] | None = None, balance: float = 0.0):
        """Cached ``cv2.remap`` maps from the raw image to an undistorted pinhole view.

        Parameters
        ----------
        size : (int, int), optional
            ``(width, height)`` of the undistorted image; default the raw size.
        balance : float
            Fisheye only: 0 keeps the centre sharp, 1 keeps the whole field.

        Returns
        -------
        map1, map2 : ndarray
            For ``cv2.remap(raw, map1, map2, cv2.INTER_LINEAR)``.
        P : (3, 3) ndarray
            Camera matrix of the undistorted view.
        """
        size = tuple(int(s) for s in (size or self.image_size))
        key = ("maps", size, float(balance))
        if key not in self._cache:
            scale = size[0] / self.width
            if self.model == "fisheye":
                P = cv2.fisheye.estimateNewCameraMatrixForUndistortRectify(
                    self.K, self.D, self.image_size, np.eye(3), balance=balance
                )
                P = P.copy()
                P[:2] *= scale
                m1, m2 = cv2.fisheye.initUndistortRectifyMap(
                    self.K, self.D, np.eye(3), P, size, cv2.CV_16SC2
                )
            else:
                P, _ = cv2.getOptimalNewCameraMatrix(self.K, self.D, self.image_size, balance)
                P = P.copy()
                P[:2] *= scale
                m1, m2 = cv2.initUndistortRectifyMap(
                    self.K, self.D, np.eye(3), P, size, cv2.CV_16SC2
                )
            self._cache[key] = (m1, m2, P)
        return self._cache[key]

    def undistort_image(self, image, size=None, balance: float = 0.0) -> np.ndarray:
        """Undistort a raw image with cached maps (see `undistort_maps`)."""
        m1, m2, _ = self.undistort_maps(size, balance)
        return cv2.remap(image, m1, m2, cv2.INTER_LINEAR)
