"""Geometry of the paper's rig: the arm, its markers and the camera looking at them.

World frame (the session contract): millimetres, origin at the base marker's
centre, ``+y`` along link 1 at ``joint1 = 0``, ``+x`` where link 1 points at
``joint1 = +90 deg``, ``+Z`` up out of the marker plane. The three marker
centres lie in ``Z = 0``.

The camera sits at ``C = (0, -260, 190)`` (260 mm behind and 190 mm above the
base marker) and looks at ``look_at`` on the marker plane. Its rotation
``R`` (world -> camera, OpenCV axes: ``x`` right, ``y`` down, ``z`` forward) has
rows::

    z_c = (look_at - C) / |look_at - C|
    x_c = z_c x up / |z_c x up|,   up = (0, 0, 1)
    y_c = z_c x x_c

then a small roll about ``z_c``; ``t = -R C`` so that ``X_c = R X_w + t``.

The lens is chosen like the paper's (Fig. 5): with the default fisheye, all
three markers are in view for ``|joint1| <= 50 deg`` and the tip (and the
elbow) leave the image at ``joint1 = +-90 deg``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.camera import CameraModel
from ..geometry.kinematics import forward_kinematics
from ..geometry.plane import homography_from_pose

#: Lens models the simulator renders.
LENSES = ("fisheye", "pinhole")

# Intrinsics at the reference size 1920x1440; scaled with the image width.
_REF_WIDTH = 1920
_FISHEYE = {
    # Kannala-Brandt coefficients of the kind a Raspberry Pi M12 fisheye
    # calibrates to (theta_d grows a little slower than theta off-axis).
    "f": 1180.0,
    "pp_offset": (6.5, -4.0),
    "D": (0.021, -0.0068, 0.0021, -0.00042),
}
# A wide fisheye (``fov_deg``): close to equidistant, ``theta_d`` a little
# below ``theta`` towards the edge, monotonic out to 90 degrees.
_WIDE_FISHEYE_D = (-0.015, 0.002, -0.0004, 0.0)
_PINHOLE = {
    # A moderate-wide lens with barrel distortion (Brown-Conrady k1 k2 p1 p2 k3).
    "f": 1230.0,
    "pp_offset": (-5.0, 3.5),
    "D": (-0.21, 0.062, 0.0004, -0.0003, -0.006),
}


def camera_model(lens: str = "fisheye", size=(1920, 1440), fov_deg: float | None = None
                 ) -> CameraModel:
    """The rig's true intrinsics for a lens model and an image size.

    Parameters
    ----------
    lens : {'fisheye', 'pinhole'}
        ``fisheye`` is ``cv2.fisheye`` (Kannala-Brandt, 4 coefficients);
        ``pinhole`` is the ``cv2`` standard model with 5 coefficients.
    size : (int, int)
        ``(width, height)``. The focal length scales with the width (the
        same lens on a binned sensor), the principal point sits near the centre.
    fov_deg : float, optional
        Fisheye only: a wide lens whose horizontal field of view is
        `fov_deg` (the left and right image edges are ``fov_deg / 2`` off
        axis), between 60 and 178 degrees. Its coefficients are
        ``_WIDE_FISHEYE_D`` (nearly equidistant, ``theta_d ~ theta``); the
        focal length follows from the field of view. Beyond 90 degrees off
        axis (the corners of a lens wider than about 140 degrees) the image is
        black. Default: the rig's own lens (about 92 degrees).

    Returns
    -------
    CameraModel
    """
    if lens not in LENSES:
        raise ValueError(f"lens {lens!r} is not one of {', '.join(LENSES)}")
    w, h = int(size[0]), int(size[1])
    if w < 32 or h < 32:
        raise ValueError(f"image size {w}x{h} is too small (at least 32x32)")
    p = _FISHEYE if lens == "fisheye" else _PINHOLE
    s = w / _REF_WIDTH
    f = p["f"] * s
    D = p["D"]
    if fov_deg is not None:
        if lens != "fisheye":
            raise ValueError("a field of view applies to the fisheye lens only")
        if not 60.0 <= float(fov_deg) <= 178.0:
            raise ValueError(f"field of view must be 60-178 degrees, got {fov_deg}")
        D = _WIDE_FISHEYE_D
        half = np.deg2rad(float(fov_deg) / 2)
        t2 = half * half
        theta_d = half * (1 + t2 * (D[0] + t2 * (D[1] + t2 * (D[2] + t2 * D[3]))))
        f = (w / 2) / theta_d
    cx = (w - 1) / 2 + p["pp_offset"][0] * s
    cy = (h - 1) / 2 + p["pp_offset"][1] * s
    K = np.array([[f, 0.0, cx], [0.0, f * 1.0004, cy], [0.0, 0.0, 1.0]])
    return CameraModel(lens, K, np.array(D, dtype=np.float64), (w, h))


@dataclass(frozen=True)
class Rig:
    """The arm and the camera pose.

    Parameters
    ----------
    link_lengths_mm : (float, float)
        Base->elbow and elbow->tip marker distances (paper: 350, 260).
    marker_diameter_mm : float
        Diameter of the three spheres (paper: 25).
    camera_position_mm : (float, float, float)
        Camera centre in the world (paper: 260 behind, 190 above the base).
    look_at_mm : (float, float, float)
        Point the optical axis passes through.
    roll_deg : float
        Roll of the camera about its optical axis (a real mount is never level).
    table_z_mm : float
        Height of the table top (below the marker plane).
    link_axis_z_mm, link_radius_mm : float
        The arm's links are rounded bars (capsules) below the spheres.
    """

    link_lengths_mm: tuple[float, float] = (350.0, 260.0)
    marker_diameter_mm: float = 25.0
    camera_position_mm: tuple[float, float, float] = (0.0, -260.0, 190.0)
    look_at_mm: tuple[float, float, float] = (0.0, 230.0, 0.0)
    roll_deg: float = 0.7
    table_z_mm: float = -75.0
    link_axis_z_mm: float = -26.0
    link_radius_mm: float = 13.0

    @property
    def marker_radius_mm(self) -> float:
        return 0.5 * self.marker_diameter_mm

    @property
    def camera_centre(self) -> np.ndarray:
        return np.asarray(self.camera_position_mm, dtype=np.float64)

    def camera_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """World -> camera rotation ``R`` (3, 3) and translation ``t`` (3,)."""
        C = self.camera_centre
        z = np.asarray(self.look_at_mm, dtype=np.float64) - C
        z /= np.linalg.norm(z)
        x = np.cross(z, [0.0, 0.0, 1.0])
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        R = np.stack([x, y, z])
        r = np.deg2rad(self.roll_deg)
        roll = np.array([[np.cos(r), -np.sin(r), 0.0], [np.sin(r), np.cos(r), 0.0], [0, 0, 1.0]])
        R = roll @ R
        return R, -R @ C

    def world_to_normalized(self, offset_mm: float = 0.0) -> np.ndarray:
        """Homography of the plane ``Z = offset_mm`` to normalized coordinates."""
        R, t = self.camera_pose()
        return homography_from_pose(R, t, offset_mm)

    def marker_positions(self, joint1: float, joint2: float) -> np.ndarray:
        """World ``(3, 3)`` centres of base, elbow and tip (rows), ``Z = 0``."""
        elbow, tip = forward_kinematics(joint1, joint2, self.link_lengths_mm)
        out = np.zeros((3, 3))
        out[1, :2] = elbow
        out[2, :2] = tip
        return out

    def to_camera(self, X) -> np.ndarray:
        """World points ``(N, 3)`` -> camera frame ``(N, 3)``."""
        R, t = self.camera_pose()
        return np.asarray(X, dtype=np.float64).reshape(-1, 3) @ R.T + t

    def project(self, camera: CameraModel, X) -> np.ndarray:
        """World points ``(N, 3)`` -> raw pixels ``(N, 2)``."""
        return camera.rays_to_pixel(self.to_camera(X))
