"""Geometry: camera models, the marker-plane homography and the arm's kinematics."""

from .camera import CameraModel
from .kinematics import forward_kinematics, joint_angles, wrap_angle
from .plane import PlaneHomography, apply_homography, homography_from_pose

__all__ = [
    "CameraModel",
    "PlaneHomography",
    "apply_homography",
    "forward_kinematics",
    "homography_from_pose",
    "joint_angles",
    "wrap_angle",
]
