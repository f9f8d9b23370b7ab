"""Joint angles <-> marker positions in the world plane: the one angle convention.

World frame (the session contract): millimetres in the marker plane, origin on
the axis of joint 1 (the base marker), ``+y`` along link 1 at ``joint1 = 0``,
``+x`` where link 1 points at ``joint1 = +90 deg``.

Forward kinematics::

    elbow = L1 (sin a, cos a)
    tip   = elbow + L2 (sin(a + b), cos(a + b))

Inverse, from measured markers (paper Eq. 8-11), relative to the base::

    a     = pi/2 - atan2(y_e, x_e)                    (Eq. 8)
    theta = atan2(v2) - atan2(v1),  v1 = base - elbow, v2 = tip - elbow
    b     = pi - theta                                (Eq. 11)

both wrapped to ``(-pi, pi]``. Note ``atan2(y, x)`` measures from ``+x``
counter-clockwise, while ``a`` measures from ``+y`` towards ``+x``, hence the
``pi/2 - ...``.
"""

from __future__ import annotations

import numpy as np


def wrap_angle(a):
    """Wrap angles to ``(-pi, pi]``."""
    a = np.asarray(a, dtype=np.float64)
    w = np.mod(a + np.pi, 2 * np.pi) - np.pi  # [-pi, pi)
    w = np.where(w <= -np.pi, w + 2 * np.pi, w)
    return w if w.ndim else float(w)


def forward_kinematics(joint1, joint2, link_lengths=(350.0, 260.0)):
    """Elbow and tip positions for joint angles.

    Parameters
    ----------
    joint1, joint2 : float or ndarray
        Radians, contract convention.
    link_lengths : (float, float)
        Base->elbow and elbow->tip marker distances, mm.

    Returns
    -------
    elbow, tip : ndarray, shape ``(..., 2)``
        World millimetres, relative to the base marker.
    """
    a = np.asarray(joint1, dtype=np.float64)
    b = np.asarray(joint2, dtype=np.float64)
    L1, L2 = link_lengths
    elbow = np.stack([L1 * np.sin(a), L1 * np.cos(a)], axis=-1)
    tip = elbow + np.stack([L2 * np.sin(a + b), L2 * np.cos(a + b)], axis=-1)
    return elbow, tip


def joint_angles(base, elbow, tip):
    """Joint angles from world positions of the three markers (paper Eq. 8-11).

    Parameters
    ----------
    base, elbow, tip : (..., 2) array_like
        World millimetres. NaN in any gives NaN for the angles that need it.

    Returns
    -------
    joint1, joint2 : float or ndarray
        Radians in ``(-pi, pi]``.
    """
    base = np.asarray(base, dtype=np.float64)
    elbow = np.asarray(elbow, dtype=np.float64)
    tip = np.asarray(tip, dtype=np.float64)
    e = elbow - base
    joint1 = wrap_angle(np.pi / 2 - np.arctan2(e[..., 1], e[..., 0]))
    v1 = base - elbow
    v2 = tip - elbow
    theta = np.arctan2(v2[..., 1], v2[..., 0]) - np.arctan2(v1[..., 1], v1[..., 0])
    joint2 = wrap_angle(np.pi - theta)
    return joint1, joint2
