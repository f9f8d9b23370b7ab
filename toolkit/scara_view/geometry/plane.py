"""The marker plane: undistorted normalized image coordinates <-> world millimetres.

A plane ``Z = 0`` in the world seen by a camera ``[R | t]`` maps to normalized
coordinates by a homography (paper Eq. 1-7)::

    s [x, y, 1]^T = H [X, Y, 1]^T,   H = [r1 r2 t]

so ``[X, Y, 1]^T ~ H^-1 [x, y, 1]^T``. `PlaneHomography` holds ``H`` as the
contract's ``world_to_normalized`` and chains it with a `CameraModel` for
pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import CameraModel


def apply_homography(H, pts) -> np.ndarray:
    """Map points ``(..., 2)`` through a 3x3 homography (NaN in, NaN out).

    ``[x', y', w]^T = H [x, y, 1]^T`` and the result is ``(x' / w, y' / w)``;
    points mapped to infinity (``w = 0``) come back inf or NaN.
    """
    H = np.asarray(H, dtype=np.float64).reshape(3, 3)
    pts = np.asarray(pts, dtype=np.float64)
    flat = pts.reshape(-1, 2)
    hom = flat @ H[:, :2].T + H[:, 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        out = hom[:, :2] / hom[:, 2:3]
    return out.reshape(pts.shape)


@dataclass(frozen=True, eq=False)
class PlaneHomography:
    """World plane (mm) <-> normalized camera coordinates.

    Parameters
    ----------
    world_to_normalized : (3, 3) ndarray
        Homography from world ``(X, Y, 1)`` in mm to normalized ``(x, y, 1)``.
    rms_mm : float, optional
        How well the homography fit its target, NaN when unknown.
    """

    world_to_normalized: np.ndarray
    rms_mm: float = float("nan")

    def __post_init__(self):
        H = np.asarray(self.world_to_normalized, dtype=np.float64)
        if H.shape != (3, 3) or not np.isfinite(H).all():
            raise ValueError(f"world_to_normalized must be a finite 3x3 matrix, got {H.tolist()}")
        if np.linalg.cond(H) > 1e15:
            raise ValueError("world_to_normalized is singular")
        object.__setattr__(self, "world_to_normalized", H)
        object.__setattr__(self, "_inv", np.linalg.inv(H))
        object.__setattr__(self, "rms_mm", float(self.rms_mm))

    def __eq__(self, other):
        if not isinstance(other, PlaneHomography):
            return NotImplemented
        return np.array_equal(self.world_to_normalized, other.world_to_normalized)

    __hash__ = None

    @property
    def normalized_to_world(self) -> np.ndarray:
        return self._inv

    def to_world(self, xy) -> np.ndarray:
        """Normalized coordinates -> world millimetres."""
        return apply_homography(self._inv, xy)

    def to_normalized(self, XY) -> np.ndarray:
        """World millimetres -> normalized coordinates."""
        return apply_homography(self.world_to_normalized, XY)

    def pixel_to_world(self, camera: CameraModel, uv) -> np.ndarray:
        """Raw pixels -> world millimetres on the marker plane."""
        return self.to_world(camera.pixel_to_normalized(uv))

    def world_to_rays(self, XY) -> np.ndarray:
        """World millimetres on the marker plane -> camera-frame rays ``(..., 3)``.

        ``H [X, Y, 1]^T`` is the camera-frame point up to a scale whose sign
        is that of ``H[2, 2]``: ``H[2, 2]`` is (up to the same scale) the
        depth of the world origin, the base marker, which is in front of the
        camera. So the rays returned have ``Z_c > 0`` exactly for plane
        points in front of the camera, whichever sign the file's matrix has.
        """
        XY = np.asarray(XY, dtype=np.float64)
        flat = XY.reshape(-1, 2)
        H = self.world_to_normalized
        rays = flat @ H[:, :2].T + H[:, 2]
        if H[2, 2] < 0:
            rays = -rays
        return rays.reshape(XY.shape[:-1] + (3,))

    def world_to_pixel(self, camera: CameraModel, XY) -> np.ndarray:
        """World millimetres on the marker plane -> raw pixels.

        NaN for plane points behind the camera (see `world_to_rays`) or
        outside the lens model's reach.
        """
        XY = np.asarray(XY, dtype=np.float64)
        return camera.rays_to_pixel(self.world_to_rays(XY).reshape(-1, 3)).reshape(XY.shape)


def homography_from_pose(R, t, offset_mm: float = 0.0) -> np.ndarray:
    """``world_to_normalized`` of the plane ``Z = offset_mm`` for a camera pose.

    Parameters
    ----------
    R : (3, 3) ndarray
        Rotation world -> camera.
    t : (3,) ndarray
        Translation world -> camera (camera frame, mm).
    offset_mm : float
        Height of the plane above world ``Z = 0`` along world +Z.
    """
    R = np.asarray(R, dtype=np.float64).reshape(3, 3)
    t = np.asarray(t, dtype=np.float64).ravel() + R[:, 2] * offset_mm
    H = np.column_stack([R[:, 0], R[:, 1], t])
    return H / H[2, 2] if abs(H[2, 2]) > 1e-12 else H
