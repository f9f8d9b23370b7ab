"""The arm as the camera sees it: joint angles -> marker pixels, and pixels -> joint angles.

The measurement model of the joint-space tracker, as plain functions of the
calibration (`TrackerContext`)::

    world  = base + FK(q)        elbow = L1 (sin a, cos a), tip = elbow + L2 (sin(a+b), cos(a+b))
    ray    = H [world, 1]        geometry.plane.PlaneHomography.world_to_rays
    pixel  = lens(ray)           geometry.camera.CameraModel.rays_to_pixel

and its inverse for the gate: a pixel undistorted and mapped to the plane,
then the paper's angles (`geometry.kinematics.joint_angles`); a tip seen
without its elbow has two solutions (elbow on either side of the line
base-tip), of which the one nearer the prior is taken.
"""

from __future__ import annotations

import numpy as np

from ..geometry.kinematics import forward_kinematics, wrap_angle
from .base import TrackerContext

ROLES = ("elbow", "tip")


class ArmView:
    """Joint angles <-> raw pixels of the elbow and the tip, through one calibration.

    Parameters
    ----------
    context : TrackerContext
        Camera, plane, link lengths and the base (must be calibrated).
    """

    def __init__(self, context: TrackerContext):
        if not context.calibrated:
            raise ValueError("needs a calibration (calibration/camera.yaml and plane.yaml): "
                             "it predicts the markers' pixels through the lens and the plane")
        self.camera = context.camera
        self.plane = context.plane
        self.L = tuple(float(v) for v in context.link_lengths_mm)
        self._base = context.base_world

    def base(self) -> np.ndarray:
        """The kinematic origin, world mm (the base marker as the pipeline knows it now)."""
        b = np.asarray(self._base(), dtype=np.float64).reshape(2)
        return b if np.isfinite(b).all() else np.zeros(2)

    # -- joints -> pixels ---------------------------------------------------
    def world(self, q) -> np.ndarray:
        """World positions ``(..., 2, 2)`` (elbow, tip) for joint angles ``(..., 2)``."""
        q = np.asarray(q, dtype=np.float64)
        elbow, tip = forward_kinematics(q[..., 0], q[..., 1], self.L)
        return np.stack([elbow, tip], axis=-2) + self.base()

    def pixels(self, q, roles=ROLES) -> np.ndarray:
        """Raw pixels ``(len(roles), 2)`` of the markers for joint angles ``(2,)``.

        NaN for a marker the lens cannot image (behind the camera, beyond the
        fisheye's reach).
        """
        w = self.world(q)
        pts = np.array([w[ROLES.index(r)] for r in roles]).reshape(-1, 2)
        return self.plane.world_to_pixel(self.camera, pts)

    # -- pixels -> joints ---------------------------------------------------
    def to_world(self, uv) -> np.ndarray:
        """Raw pixels ``(N, 2)`` on the marker plane, world mm relative to the base."""
        return self.plane.pixel_to_world(self.camera, np.asarray(uv, dtype=np.float64)) - self.base()

    def joint1_from_elbow(self, elbow_uv) -> float:
        """Joint 1 of an elbow pixel: ``atan2(x_e, y_e)`` about the base (Eq. 8)."""
        e = self.to_world(np.asarray(elbow_uv).reshape(1, 2))[0]
        return float(np.arctan2(e[0], e[1]))

    def joint2_from_pair(self, elbow_uv, tip_uv) -> float:
        """Joint 2 from an elbow and a tip pixel (Eq. 9-11)."""
        e, t = self.to_world(np.array([elbow_uv, tip_uv], dtype=np.float64))
        d1, d2 = e, t - e
        return float(np.arctan2(d1[1] * d2[0] - d1[0] * d2[1], d1 @ d2))

    def joints_from_tip(self, tip_uv, prior_q) -> np.ndarray | None:
        """Both joints from a tip pixel alone: the solution nearer `prior_q`, or None.

        ``|tip| = d`` gives ``cos b = (d^2 - L1^2 - L2^2) / (2 L1 L2)`` (two signs of
        ``b``) and ``a = atan2(x_t, y_t) - atan2(L2 sin b, L1 + L2 cos b)``. None
        when the tip lies out of the arm's reach (by more than 1 %).
        """
        t = self.to_world(np.asarray(tip_uv).reshape(1, 2))[0]
        L1, L2 = self.L
        d2 = float(t @ t)
        c = (d2 - L1 * L1 - L2 * L2) / (2 * L1 * L2)
        if not np.isfinite(c) or abs(c) > 1.02:
            return None
        b = np.arccos(np.clip(c, -1.0, 1.0))
        phi = np.arctan2(t[0], t[1])
        sols = []
        for bb in (b, -b):
            aa = phi - np.arctan2(L2 * np.sin(bb), L1 + L2 * np.cos(bb))
            sols.append(np.array([wrap_angle(aa), wrap_angle(bb)]))
        prior = np.asarray(prior_q, dtype=np.float64)
        dist = [np.abs(wrap_angle(s - prior)).sum() for s in sols]
        return sols[int(np.argmin(dist))]

    # -- uncertainty through the lens ----------------------------------------
    def outline(self, q, cov, role: str, n_sigma: float = 2.0, n: int = 48) -> np.ndarray | None:
        """The `n_sigma` region of joint angles ``(q, cov)`` as the camera sees `role`'s marker.

        The elbow depends on joint 1 only: its region is the arc of the L1
        circle over ``a +- n_sigma sigma_a``, mapped to pixels. The tip's is
        the boundary of the 2-D ellipse ``(dq' cov^-1 dq = n_sigma^2)`` mapped
        through the kinematics, the plane and the lens: not an ellipse in the
        image, but the picture of one in joint space.
        """
        q = np.asarray(q, dtype=np.float64)
        cov = np.asarray(cov, dtype=np.float64)
        if not (np.isfinite(q).all() and np.isfinite(cov).all()):
            return None
        if role == "elbow":
            s = n_sigma * np.sqrt(max(cov[0, 0], 0.0))
            a = q[0] + np.linspace(-s, s, n)
            qq = np.stack([a, np.full(n, q[1])], axis=1)
            pts = self.world(qq)[:, 0]
        else:
            vals, vecs = np.linalg.eigh(0.5 * (cov + cov.T))
            ang = np.linspace(0, 2 * np.pi, n)
            circ = np.stack([np.cos(ang), np.sin(ang)], axis=1) * (n_sigma * np.sqrt(np.maximum(vals, 0)))
            pts = self.world(q + circ @ vecs.T)[:, 1]
        uv = self.plane.world_to_pixel(self.camera, pts)
        uv = uv[np.isfinite(uv).all(axis=1)]
        return uv if len(uv) >= 2 else None
