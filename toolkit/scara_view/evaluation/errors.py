"""Errors of estimates against the encoders, computed in one place.

Everything that shows an error (the Rerun error series, the replay summary,
``report``'s tables) calls these functions, so the numbers agree.

Joint errors are ``wrap(estimate - encoder)`` in degrees, in ``(-180, 180]``.
The tip error is the distance in mm between the estimated tip (relative to
the base marker) and the tip that forward kinematics puts at the encoder
angles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.kinematics import forward_kinematics, wrap_angle


def joint_errors_deg(est, enc) -> np.ndarray:
    """``wrap(est - enc)`` in degrees; NaN where either is NaN.

    Parameters
    ----------
    est, enc : (..., 2) array_like
        Joint angles in radians.
    """
    d = wrap_angle(np.asarray(est, dtype=np.float64) - np.asarray(enc, dtype=np.float64))
    return np.degrees(d)


def tip_error_mm(tip_est, enc, link_lengths) -> np.ndarray:
    """Distance (mm) of the estimated tip from the encoders' tip (``(...,)``)."""
    _, tip_true = forward_kinematics(np.asarray(enc)[..., 0], np.asarray(enc)[..., 1], link_lengths)
    return np.linalg.norm(np.asarray(tip_est, dtype=np.float64) - tip_true, axis=-1)


@dataclass(frozen=True)
class ErrorStats:
    """Summary of one error series over the frames where it is defined."""

    n: int
    mean: float
    std: float
    mae: float
    rmse: float
    p95: float

    @classmethod
    def of(cls, err) -> ErrorStats:
        e = np.asarray(err, dtype=np.float64)
        e = e[np.isfinite(e)]
        nan = float("nan")
        if e.size == 0:
            return cls(0, nan, nan, nan, nan, nan)
        a = np.abs(e)
        # The sample std of one value is undefined (NaN, shown as "-"), not 0.
        return cls(int(e.size), float(e.mean()), float(e.std(ddof=1)) if e.size > 1 else nan,
                   float(a.mean()), float(np.sqrt(np.mean(e * e))), float(np.percentile(a, 95)))
