"""`FrameEstimate`: what one pipeline concludes from one frame."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..detectors.base import MarkerObservation
from ..trackers.base import TrackState

MEASURED = "measured"
PREDICTED = "predicted"
NONE = "none"


@dataclass
class MarkerEstimate:
    """One marker in one frame, after detection, association and tracking.

    Attributes
    ----------
    name, role : str
    status : str
        ``measured``, ``predicted`` or ``lost`` (the tracker's word).
    uv : (2,) ndarray
        Position used for the angles (the tracker's posterior), raw pixels.
    world : (2,) ndarray
        `uv` on the marker plane, mm (NaN without calibration).
    reason : str
        Why it is not measured: the detector's miss reason, the association's
        or the tracker's (empty when measured).
    observation : MarkerObservation or None
        The detector's result after association (None when not searched).
    prior : TrackState or None
        The tracker's prediction before this frame's observation.
    track : TrackState or None
        The tracker's posterior.
    """

    name: str
    role: str
    status: str
    uv: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    world: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    reason: str = ""
    observation: MarkerObservation | None = None
    prior: TrackState | None = None
    track: TrackState | None = None


@dataclass
class FrameEstimate:
    """A pipeline's estimate for one frame (one export row).

    ``status`` is ``measured`` when every marker the angles need was measured
    in this frame's image, ``predicted`` when some came from a coasting
    tracker, ``none`` when the angles cannot be estimated (then they are NaN).
    ``tip_world`` is the tip minus the base in mm: the contract's world frame,
    whose origin is the base as the pipeline measures it (the export's
    ``x_tip_mm``, ``y_tip_mm``).
    """

    index: int
    file: str
    t: float
    pipeline: str
    status: str
    joint1: float = float("nan")
    joint2: float = float("nan")
    tip_world: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    markers: dict[str, MarkerEstimate] = field(default_factory=dict)
    events: list[str] = field(default_factory=list)
    error: str | None = None  # the frame could not be read
    #: Covariance (2, 2) of (joint1, joint2), rad^2, from a joint-space tracker; None otherwise.
    joint_cov: np.ndarray | None = None
    #: The joint-space tracker's full belief (`trackers.base.JointEstimate`), for logging.
    joints: object | None = None
