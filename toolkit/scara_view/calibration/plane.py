"""The marker-plane homography from one photo of a flat target (paper Eq. 1-7).

A target lying in the world plane has corners at world ``(X, Y, 0)`` mm
(``[X, Y] = board_to_world @ [x_b, y_b, 1]``). With the camera's intrinsics
the raw corner pixels become normalized coordinates ``x = (X_c/Z_c, Y_c/Z_c)``
and, for the target's pose ``X_c = R X + t``,

    s [x, y, 1]^T = [r1 r2 t] [X, Y, 1]^T = H [X, Y, 1]^T.

Fit, robust first, exact last:

1. ``cv2.findHomography(world, normalized, cv2.LMEDS)`` finds the corners
   that agree (inliers: reprojection within ``max(inlier_px, 3 sigma)`` raw
   pixels);
2. the pose ``(R, t)`` of the inliers by ``cv2.solvePnP`` (IPPE, planar),
   then refined by least squares on the *raw pixel* residuals through the
   lens model (``scipy.optimize.least_squares``), so that corners far off
   axis in a fisheye are weighted as the detector measured them;
3. the marker centres lie in a parallel plane ``offset_mm`` nearer the
   camera: the plane ``Z = s offset`` with ``s = sign(C_Z)``, ``C = -R^T t``
   the camera centre, so ``H = [r1 r2 t + s offset r3]``
   (`scara_view.geometry.homography_from_pose`).

``method="homography"`` keeps the general 8-parameter homography of step 1
refined on the inliers (``cv2.findHomography`` least squares), shifted by the
offset the same way; the default ``"pose"`` has 6 parameters, which
extrapolates better beyond the target (the arm's workspace is larger than
any target).

The fit RMS is in world millimetres: corner pixels mapped through the target
plane's homography back to the world, against their true world positions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.optimize import least_squares

from ..geometry.camera import CameraModel
from ..geometry.plane import PlaneHomography, homography_from_pose

MIN_PLANE_CORNERS = 6
METHODS = ("pose", "homography")


@dataclass
class PlaneResult:
    """The fitted marker plane.

    Attributes
    ----------
    plane : PlaneHomography
        ``world_to_normalized`` of the marker plane (offset applied) and ``rms_mm``.
    target_plane : PlaneHomography
        The same for the target's own plane (``offset 0``).
    R, t : ndarray
        Pose of the world (target) frame in the camera: ``X_c = R X + t``.
    offset_mm : float
    world_points : (N, 2) ndarray
        World mm of the detected corners.
    image_points : (N, 2) ndarray
        Their raw pixels.
    inliers : (N,) ndarray of bool
    residuals_mm : (N, 2) ndarray
        Corner pixels mapped to the world through ``target_plane`` minus their true world.
    residuals_px : (N, 2) ndarray
        Observed minus reprojected raw pixels.
    warnings : list of str
    """

    plane: PlaneHomography
    target_plane: PlaneHomography
    R: np.ndarray
    t: np.ndarray
    offset_mm: float
    world_points: np.ndarray
    image_points: np.ndarray
    inliers: np.ndarray
    residuals_mm: np.ndarray
    residuals_px: np.ndarray
    warnings: list[str] = field(default_factory=list)

    @property
    def rms_mm(self) -> float:
        r = self.residuals_mm[self.inliers]
        return float(np.sqrt(np.mean(np.sum(r * r, axis=1))))

    @property
    def rms_px(self) -> float:
        r = self.residuals_px[self.inliers]
        return float(np.sqrt(np.mean(np.sum(r * r, axis=1))))

    @property
    def camera_centre(self) -> np.ndarray:
        """Camera centre in world mm (``Z`` is its height over the target plane)."""
        return -self.R.T @ self.t


def board_to_world_points(board_to_world, board_points) -> np.ndarray:
    """World mm ``(N, 2)`` of board points ``(N, 2|3)``: ``[x_w, y_w] = M @ [x_b, y_b, 1]``."""
    M = np.asarray(board_to_world, np.float64).reshape(2, 3)
    b = np.asarray(board_points, np.float64).reshape(len(board_points), -1)[:, :2]
    return b @ M[:, :2].T + M[:, 2]


def _check_geometry(world: np.ndarray) -> None:
    if len(world) < MIN_PLANE_CORNERS:
        raise ValueError(f"degenerate plane fit: {len(world)} corners, at least "
                         f"{MIN_PLANE_CORNERS} are needed")
    c = world - world.mean(axis=0)
    s = np.linalg.svd(c, compute_uv=False)
    if s[1] < 1e-3 * max(s[0], 1e-12) or s[1] / np.sqrt(len(world)) < 1e-6:
        raise ValueError("degenerate plane fit: the corners are collinear, a homography needs "
                         "corners spread in two directions")


def _pixel_residuals(camera, world3, uv, rvec, tvec):
    rvec = np.ascontiguousarray(rvec, np.float64)
    tvec = np.ascontiguousarray(tvec, np.float64)
    if camera.model == "fisheye":
        px, _ = cv2.fisheye.projectPoints(world3.reshape(-1, 1, 3), rvec.reshape(3, 1),
                                          tvec.reshape(3, 1), camera.K, camera.D)
    else:
        px, _ = cv2.projectPoints(world3.reshape(-1, 1, 3), rvec.reshape(3, 1),
                                  tvec.reshape(3, 1), camera.K, camera.D)
    return uv - px.reshape(-1, 2)


def _pose_from_homography(H):
    """``(R, t)`` from ``H ~ [r1 r2 t]`` (scale from the rotation columns, ``t_z > 0``)."""
    lam = 2.0 / (np.linalg.norm(H[:, 0]) + np.linalg.norm(H[:, 1]))
    if H[2, 2] * lam < 0:
        lam = -lam
    A = H * lam
    U, _, Vt = np.linalg.svd(np.column_stack([A[:, 0], A[:, 1], np.cross(A[:, 0], A[:, 1])]))
    R = U @ Vt
    if np.linalg.det(R) < 0:
        R = U @ np.diag([1, 1, -1]) @ Vt
    return R, A[:, 2], lam


def fit_plane(camera: CameraModel, world_points, image_points, offset_mm: float = 0.0, *,
              inlier_px: float = 2.0, method: str = "pose") -> PlaneResult:
    """Fit the marker plane's ``world_to_normalized`` homography.

    Parameters
    ----------
    camera : CameraModel
        Intrinsics of the camera that took the photo.
    world_points : (N, 2) array_like
        World mm of the target's corners (`board_to_world_points`).
    image_points : (N, 2) array_like
        Their raw pixels.
    offset_mm : float
        How far the marker-centre plane lies above the target, towards the camera.
    inlier_px : float
        Corners reprojecting within ``max(inlier_px, 3 sigma)`` raw pixels are inliers.
    method : {'pose', 'homography'}
        6-parameter pose (default) or general 8-parameter homography.

    Returns
    -------
    PlaneResult

    Raises
    ------
    ValueError
        Too few corners, collinear corners, or corners the camera cannot undistort.
    """
    if method not in METHODS:
        raise ValueError(f"plane fit method {method!r} is not one of {', '.join(METHODS)}")
    world = np.asarray(world_points, np.float64).reshape(-1, 2)
    uv = np.asarray(image_points, np.float64).reshape(-1, 2)
    if len(world) != len(uv):
        raise ValueError(f"{len(world)} world points but {len(uv)} image points")
    _check_geometry(world)
    xy = camera.pixel_to_normalized(uv)
    ok = np.isfinite(xy).all(axis=1)
    if ok.sum() < MIN_PLANE_CORNERS:
        raise ValueError("degenerate plane fit: the corners cannot be undistorted with this "
                         "camera (outside its model)")
    world3 = np.column_stack([world, np.zeros(len(world))])
    warnings = []

    # 1. robust homography, inliers by raw-pixel residual
    H0, _ = cv2.findHomography(world[ok], xy[ok], cv2.LMEDS)
    if H0 is None:
        raise ValueError("degenerate plane fit: no homography fits the corners")
    R0, t0, _ = _pose_from_homography(H0)
    rvec0 = cv2.Rodrigues(R0)[0].ravel()
    res0 = np.linalg.norm(_pixel_residuals(camera, world3, uv, rvec0, t0), axis=1)
    res0[~ok] = np.inf
    med = np.median(res0[ok])
    sigma = 1.4826 * np.median(np.abs(res0[ok] - med))
    inl = res0 <= max(inlier_px, med + 3 * sigma)
    if inl.sum() < MIN_PLANE_CORNERS:
        raise ValueError(f"degenerate plane fit: only {int(inl.sum())} corners agree on one "
                         "plane; is the target flat and the camera calibration right?")
    _check_geometry(world[inl])

    # 2. the pose on the inliers, refined on raw pixels
    okp, rvec, tvec = cv2.solvePnP(world3[inl], xy[inl].reshape(-1, 1, 2), np.eye(3), None,
                                   flags=cv2.SOLVEPNP_IPPE)
    if not okp:
        rvec, tvec = rvec0.reshape(3, 1), t0.reshape(3, 1)
    rvec, tvec = cv2.solvePnPRefineLM(world3[inl], xy[inl].reshape(-1, 1, 2), np.eye(3), None,
                                      rvec, tvec)

    def fun(p):
        return _pixel_residuals(camera, world3[inl], uv[inl], p[:3], p[3:]).ravel()

    sol = least_squares(fun, np.concatenate([rvec.ravel(), tvec.ravel()]), method="lm",
                        x_scale="jac")
    rvec, tvec = sol.x[:3], sol.x[3:]
    R = cv2.Rodrigues(rvec)[0]
    C = -R.T @ tvec
    side = 1.0 if C[2] >= 0 else -1.0

    if method == "pose":
        H_target = homography_from_pose(R, tvec, 0.0)
        H_marker = homography_from_pose(R, tvec, side * offset_mm)
    else:
        Hh, _ = cv2.findHomography(world[inl], xy[inl], 0)
        Rh, _, lam = _pose_from_homography(Hh)
        H_target = Hh / Hh[2, 2]
        H_marker = Hh + np.outer(Rh[:, 2] * side * offset_mm / lam, [0, 0, 1])
        H_marker = H_marker / H_marker[2, 2]

    target_plane = PlaneHomography(H_target)
    res_mm = target_plane.to_world(xy) - world
    res_px = _pixel_residuals(camera, world3, uv, rvec, tvec)
    rms_mm = float(np.sqrt(np.mean(np.sum(res_mm[inl] ** 2, axis=1))))
    if (~inl).any():
        warnings.append(f"{int((~inl).sum())} of {len(inl)} plane-target corners disagree "
                        "with the rest and were left out")
    tilt = np.degrees(np.arccos(min(1.0, abs(R[2, 2]))))
    if tilt > 75:
        warnings.append(f"the target is seen at {tilt:.0f} degrees from face-on: the plane "
                        "fit is weak; a steeper camera view or a larger target helps")
    return PlaneResult(PlaneHomography(H_marker, rms_mm), PlaneHomography(H_target, rms_mm),
                       R, np.asarray(tvec, float), float(offset_mm), world, uv, inl, res_mm,
                       res_px, warnings)
