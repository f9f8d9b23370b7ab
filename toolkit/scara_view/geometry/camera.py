"""Camera intrinsics: raw (distorted) pixels <-> undistorted normalized coordinates.

Two lens models, both OpenCV's:

* ``fisheye`` -- Kannala-Brandt, ``cv2.fisheye``, 4 coefficients ``k1..k4``.
  A ray at angle ``theta`` from the optical axis lands at radius
  ``theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)``
  in the normalized image, then ``u = fx x_d + cx``, ``v = fy y_d + cy``.
* ``pinhole`` -- Brown-Conrady, ``cv2.undistortPoints`` / ``cv2.projectPoints``
  with 4, 5, 8, 12 or 14 coefficients.

*Normalized* coordinates are the ray ``(X_c / Z_c, Y_c / Z_c)`` in the camera
frame; pixels follow OpenCV's convention, ``(u, v) = (column, row)``, origin
at the centre of the top-left pixel. The camera matrix maps distorted
normalized coordinates to pixels, skew included::

    u = fx x_d + s y_d + cx,   v = fy y_d + cy,   K = [[fx, s, cx], [0, fy, cy], [0, 0, 1]]
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

MODELS = ("fisheye", "pinhole")
# Iterate the inverse distortion to convergence (OpenCV's pinhole default is 5 fixed steps).
_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-14)
# The lens functions of OpenCV are called with an identity camera matrix and K is applied
# here: OpenCV's fisheye and pinhole point functions ignore the skew K[0, 1] (the fisheye
# ones take it as a separate `alpha`), so applying K ourselves keeps both directions exact.
_EYE3 = np.eye(3)


def cross3(a, b) -> np.ndarray:
    """``a x b`` of two 3-vectors: the terms of `np.cross` (the same floats), without its
    overhead on one pair (tens of microseconds, more than the arithmetic)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


@dataclass(frozen=True, eq=False)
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
        K = np.asarray(self.K, dtype=np.float64)
        if K.shape != (3, 3) or not np.isfinite(K).all():
            raise ValueError(f"camera matrix must be a finite 3x3 matrix, got shape {K.shape}")
        if not (K[0, 0] > 0 and K[1, 1] > 0 and np.allclose(K[2], [0, 0, 1])
                and K[1, 0] == 0):
            raise ValueError(
                "camera matrix must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0, "
                f"got {K.tolist()}"
            )
        D = np.asarray(self.D, dtype=np.float64).ravel()
        if not np.isfinite(D).all():
            raise ValueError("distortion coefficients must be finite")
        if self.model == "fisheye" and D.size != 4:
            raise ValueError(f"a fisheye camera has 4 distortion coefficients, got {D.size}")
        if self.model == "pinhole" and D.size not in (4, 5, 8, 12, 14):
            raise ValueError(
                f"a pinhole camera has 4, 5, 8, 12 or 14 distortion coefficients, got {D.size}"
            )
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "D", D)
        w, h = (int(self.image_size[0]), int(self.image_size[1]))
        if w <= 0 or h <= 0:
            raise ValueError(f"image size must be positive, got {(w, h)}")
        object.__setattr__(self, "image_size", (w, h))
        object.__setattr__(self, "rms_px", float(self.rms_px))

    def __eq__(self, other):
        if not isinstance(other, CameraModel):
            return NotImplemented
        return (self.model == other.model and np.array_equal(self.K, other.K)
                and np.array_equal(self.D, other.D) and self.image_size == other.image_size)

    __hash__ = None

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
        xd = self._pixel_to_distorted(uv.reshape(-1, 2))  # NaN rows stay NaN
        # Beyond the radius where the lens model folds back there is no unique ray.
        ok = np.hypot(xd[:, 0], xd[:, 1]) <= self.distorted_radius_limit()  # False for NaN
        if ok.all():  # the usual case, without the masked copies
            return self._undistort(xd).reshape(uv.shape)
        out = np.full_like(xd, np.nan)
        if ok.any():
            out[ok] = self._undistort(xd[ok])
        return out.reshape(uv.shape)

    def _undistort(self, xd) -> np.ndarray:
        """Distorted normalized coordinates ``(N, 2)``, inside the model's one-to-one radius,
        to normalized ones ``(N, 2)``."""
        xd = xd.reshape(-1, 1, 2)
        undistort = cv2.fisheye.undistortPoints if self.model == "fisheye" else cv2.undistortPoints
        xy = undistort(xd, _EYE3, self.D, criteria=_UNDISTORT_CRITERIA).reshape(-1, 2)
        if self.model == "pinhole":
            xy = self._newton_polish(xy, xd.reshape(-1, 2))
        return xy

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

        Rays beyond `ray_radius_limit` (where the lens model folds back)
        and points on or behind the camera plane (``Z_c <= 0``) come back NaN for
        both models: OpenCV's fisheye model computes ``theta = atan(r)`` from
        ``(X/Z, Y/Z)``, so it cannot represent rays at 90 degrees or more and
        would mirror them into the image. NaN rows stay NaN.
        """
        rays = np.asarray(rays, dtype=np.float64).reshape(-1, 1, 3)
        ok = np.isfinite(rays).all(axis=2).ravel() & (rays[:, 0, 2] > 0)
        with np.errstate(invalid="ignore", divide="ignore"):
            r = np.hypot(rays[:, 0, 0], rays[:, 0, 1]) / rays[:, 0, 2]
        ok &= ~(r > self.ray_radius_limit())
        if ok.all():  # the usual case, without the masked copies
            return self._distorted_to_pixel(self._project(rays))
        out = np.full((rays.shape[0], 2), np.nan)
        if ok.any():
            out[ok] = self._distorted_to_pixel(self._project(rays[ok]))
        return out

    def _project(self, rays) -> np.ndarray:
        """Rays ``(N, 1, 3)`` in front of the camera and inside the model's one-to-one radius
        to distorted normalized coordinates ``(N, 2)``."""
        zero = np.zeros(3)
        if self.model == "fisheye":
            xd, _ = cv2.fisheye.projectPoints(rays, zero, zero, _EYE3, self.D)
        else:
            xd, _ = cv2.projectPoints(rays, zero, zero, _EYE3, self.D)
        return xd.reshape(-1, 2)

    # -- images -------------------------------------------------------------
    def valid_mask_radius(self) -> float | None:
        """Radius in pixels of the fisheye's valid image circle around the principal point.

        A Kannala-Brandt model is only monotonic up to some ray angle; beyond
        that it folds back. This is `distorted_radius_limit` in pixels (with
        the mean focal length), or ``None`` for a pinhole camera.
        """
        if self.model != "fisheye":
            return None
        return self.distorted_radius_limit() * 0.5 * (self.K[0, 0] + self.K[1, 1])

    def distorted_radius_limit(self) -> float:
        """Largest distorted normalized radius ``|K^-1 (u, v, 1)|`` the lens model maps one-to-one.

        Fisheye: ``theta_d`` at the angle where it stops growing, at most 90
        degrees off-axis (OpenCV's model cannot go further), and at most
        ``pi / 2`` (``cv2.fisheye.undistortPoints`` clamps ``theta_d`` there, so
        pixels beyond cannot be undistorted by OpenCV). Pinhole: the
        radius where the radial factor of the Brown-Conrady model folds back
        (tangential terms ignored), ``inf`` when it does not fold within 85
        degrees off-axis.
        """
        return self._limits()[1]

    def ray_radius_limit(self) -> float:
        """Largest undistorted normalized radius ``|(X_c/Z_c, Y_c/Z_c)|`` inside the valid region.

        The ray at the edge of `distorted_radius_limit`; ``inf`` when the
        model is one-to-one out to 90 degrees (fisheye) or 85 degrees
        (pinhole). Rays beyond it would fold back into the image at a wrong
        place, so `rays_to_pixel` returns NaN for them.
        """
        return self._limits()[0]

    def _limits(self) -> tuple[float, float]:
        if "limits" not in self._cache:
            if self.model == "fisheye":
                theta = np.linspace(0, np.pi / 2, 20001)
                k1, k2, k3, k4 = self.D
                t2 = theta * theta
                rd = theta * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
                r = np.tan(theta)
                r[-1] = np.inf
            else:
                r = np.linspace(0, np.tan(np.radians(85)), 20001)
                d = np.zeros(14)
                d[: self.D.size] = self.D
                k1, k2, _, _, k3, k4, k5, k6 = d[:8]
                r2 = r * r
                num = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
                den = 1 + r2 * (k4 + r2 * (k5 + r2 * k6))
                with np.errstate(divide="ignore", invalid="ignore"):
                    rd = r * num / den
            ok = np.diff(rd) > 0
            if self.model == "fisheye":
                ok &= rd[1:] <= np.pi / 2
            if ok.all():
                limits = (float("inf"), float(rd[-1]) if self.model == "fisheye" else float("inf"))
            else:
                last = int(np.argmin(ok))
                limits = (float(r[last]), float(rd[last]))
            self._cache["limits"] = limits
        return self._cache["limits"]

    def _newton_polish(self, xy, xd, steps: int = 3) -> np.ndarray:
        """Refine undistorted points ``xy (N, 2)`` so that they distort onto ``xd`` (pinhole).

        ``cv2.undistortPoints`` iterates a fixed point, which crawls where the
        radial factor flattens (towards the edge of a strongly barrelled
        lens). A few Newton steps ``xy += J^-1 (xd - distort(xy))``, with the
        Jacobian ``J`` from ``cv2.projectPoints`` (its derivative by the
        translation is the derivative by the point when R = I), restore full
        precision there.
        """
        zero = np.zeros(3)
        for _ in range(steps):
            pts = np.c_[xy, np.ones(len(xy))].reshape(-1, 1, 3)
            proj, jac = cv2.projectPoints(pts, zero, zero, _EYE3, self.D)
            r = xd - proj.reshape(-1, 2)
            J = jac[:, 3:5].reshape(-1, 2, 2)
            with np.errstate(invalid="ignore", divide="ignore"):
                det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
                dx = (J[:, 1, 1] * r[:, 0] - J[:, 0, 1] * r[:, 1]) / det
                dy = (J[:, 0, 0] * r[:, 1] - J[:, 1, 0] * r[:, 0]) / det
            step = np.c_[dx, dy]
            good = np.isfinite(step).all(axis=1) & (np.abs(det) > 1e-12)
            xy = np.where(good[:, None], xy + step, xy)
        return xy

    @property
    def _k(self) -> tuple[float, float, float, float, float]:
        """``(fx, s, cx, fy, cy)`` as Python floats (cached: the point functions run a few
        hundred times a frame, and unpacking `K` each time costs more than their arithmetic)."""
        k = self._cache.get("k")
        if k is None:
            k = self._cache["k"] = tuple(float(v) for v in (*self.K[0], self.K[1, 1], self.K[1, 2]))
        return k

    def _pixel_to_distorted(self, uv) -> np.ndarray:
        """``K^-1 (u, v, 1)``: raw pixels ``(N, 2)`` -> distorted normalized coordinates."""
        fx, s, cx, fy, cy = self._k
        xd = np.empty((len(uv), 2))
        y = xd[:, 1]
        np.divide(uv[:, 1] - cy, fy, out=y)
        np.divide(uv[:, 0] - cx - s * y, fx, out=xd[:, 0])
        return xd

    def _distorted_to_pixel(self, xd) -> np.ndarray:
        """``K (x_d, y_d, 1)``: distorted normalized coordinates ``(N, 2)`` -> raw pixels."""
        fx, s, cx, fy, cy = self._k
        uv = np.empty((len(xd), 2))
        uv[:, 0] = fx * xd[:, 0] + s * xd[:, 1] + cx
        uv[:, 1] = fy * xd[:, 1] + cy
        return uv

    def _distorted_radius(self, uv) -> np.ndarray:
        """``|K^-1 (u, v, 1)|``: the distorted normalized radius of raw pixels ``(N, 2)``."""
        xd = self._pixel_to_distorted(uv)
        return np.hypot(xd[:, 0], xd[:, 1])

    def in_view(self, uv, margin: float = 0.0) -> np.ndarray:
        """True where a raw pixel lies inside the image and inside the lens model's valid region.

        The image spans ``[-0.5, W - 0.5] x [-0.5, H - 0.5]`` (pixel centres at
        integers); `margin` pixels are taken off every edge and off the valid
        circle of `distorted_radius_limit`.
        """
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        u, v = uv[:, 0], uv[:, 1]
        ok = (u >= -0.5 + margin) & (v >= -0.5 + margin)
        ok &= (u <= self.width - 0.5 - margin) & (v <= self.height - 0.5 - margin)
        limit = self.distorted_radius_limit()
        if np.isfinite(limit):
            f = 0.5 * (self.K[0, 0] + self.K[1, 1])
            with np.errstate(invalid="ignore"):
                ok &= self._distorted_radius(uv) <= limit - margin / f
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
            if self.model == "fisheye":
                P = cv2.fisheye.estimateNewCameraMatrixForUndistortRectify(
                    self.K, self.D, self.image_size, np.eye(3), balance=balance
                )
                P = _rescale_camera_matrix(P, self.image_size, size)
                m1, m2 = cv2.fisheye.initUndistortRectifyMap(
                    self.K, self.D, np.eye(3), P, size, cv2.CV_16SC2
                )
            else:
                P, _ = cv2.getOptimalNewCameraMatrix(self.K, self.D, self.image_size, balance)
                P = _rescale_camera_matrix(P, self.image_size, size)
                m1, m2 = cv2.initUndistortRectifyMap(
                    self.K, self.D, np.eye(3), P, size, cv2.CV_16SC2
                )
            self._cache[key] = (m1, m2, P)
        return self._cache[key]

    def undistort_image(self, image, size=None, balance: float = 0.0,
                        interpolation: int = cv2.INTER_LINEAR) -> np.ndarray:
        """Undistort a raw image with cached maps (see `undistort_maps`); `interpolation` is
        ``cv2.remap``'s.

        Nearest sampling uses the maps rounded to whole pixels once
        (``cv2.convertMaps(..., nninterpolation=True)``): the same pixels as
        the fixed-point maps but for rounding ties (about 2 % of them, one
        pixel over), and about a fifth less of the remap's time, which no
        longer looks up the fractional table per pixel.
        """
        if interpolation == cv2.INTER_NEAREST:
            return cv2.remap(image, self._nearest_map(size, balance), None, cv2.INTER_NEAREST)
        m1, m2, _ = self.undistort_maps(size, balance)
        return cv2.remap(image, m1, m2, interpolation)

    def _nearest_map(self, size, balance: float) -> np.ndarray:
        """`undistort_maps`'s maps rounded to whole source pixels (CV_16SC2), cached."""
        size = tuple(int(s) for s in (size or self.image_size))
        key = ("nearest", size, float(balance))
        if key not in self._cache:
            m1, m2, _ = self.undistort_maps(size, balance)
            fx, fy = cv2.convertMaps(m1, m2, cv2.CV_32FC1)
            self._cache[key] = cv2.convertMaps(fx, fy, cv2.CV_16SC2, nninterpolation=True)[0]
        return self._cache[key]


def _rescale_camera_matrix(P, size, new_size) -> np.ndarray:
    """A camera matrix for `size` re-expressed for an image resized to `new_size`.

    With pixel centres at integers, a pixel ``u`` of the original lies at
    ``(u + 0.5) s - 0.5`` in the resized image, for ``s = new_w / w`` (and the
    same in v with its own scale).
    """
    sx = new_size[0] / size[0]
    sy = new_size[1] / size[1]
    S = np.array([[sx, 0, 0.5 * sx - 0.5], [0, sy, 0.5 * sy - 0.5], [0, 0, 1]])
    return S @ np.asarray(P, dtype=np.float64)
