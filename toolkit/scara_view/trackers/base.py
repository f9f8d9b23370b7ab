"""What every tracker takes and gives.

A tracker smooths and bridges one detector's observations over time, one
filter per marker. Each frame the pipeline calls `Tracker.predict` (the
prior at the frame's time, whose position and covariance become the
detector's search hints) and then `Tracker.update` with the observations.

Every marker ends each frame in one of three states:

* ``measured``  -- an observation was accepted this frame;
* ``predicted`` -- no accepted observation; the filter coasts on its model,
  for at most ``max_coast`` frames;
* ``lost``      -- never seen, or coasted too long; no position.

Trackers are registered by name in the entry-point group
``scara_view.trackers`` (see `scara_view.plugins`).

A tracker that needs more than pixels -- the calibration, the link lengths,
where the base is -- defines ``bind(context)``: the pipeline calls it once,
before the first frame, with a `TrackerContext`. Trackers without it are
never given one, so existing (and third-party) trackers need no change.
A tracker that estimates the joints itself exposes ``joint_estimate`` (a
`JointEstimate`, or None), which the pipeline then uses for the angles.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..detectors.base import MarkerObservation

MEASURED = "measured"
PREDICTED = "predicted"
LOST = "lost"

# Why a tracker did not take an observation (extends the detectors' reasons).
JUMP_TOO_LARGE = "jump-too-large"  # the observation fell outside the tracker's gate
COASTED_OUT = "coasted-out"        # predicted for more than max_coast frames


def _nan2():
    return np.full(2, np.nan)


def _nan22():
    return np.full((2, 2), np.nan)


@dataclass
class TrackState:
    """A tracker's belief about one marker at one frame.

    Attributes
    ----------
    marker : str
    status : str
        ``measured``, ``predicted`` or ``lost``.
    uv : (2,) ndarray
        Position, raw pixels; NaN when lost.
    cov : (2, 2) ndarray
        Position covariance, pixels^2; NaN when unknown.
    reason : str
        Why the status is not ``measured`` (a detector reason, ``jump-too-large``,
        ``coasted-out``); empty when measured.
    coasted : int
        Frames since the last accepted observation (0 when measured).
    velocity : (2,) ndarray
        Image velocity, px/s, from a tracker that estimates one (the default Kalman
        filter); NaN when unknown. What the pipeline tells the detector of the smear to
        expect (`detectors.base.SearchHint.motion_px`).
    velocity_cov : (2, 2) ndarray
        Its covariance, (px/s)^2; NaN when unknown.
    """

    marker: str
    status: str
    uv: np.ndarray = field(default_factory=_nan2)
    cov: np.ndarray = field(default_factory=_nan22)
    reason: str = ""
    coasted: int = 0
    velocity: np.ndarray = field(default_factory=_nan2)
    velocity_cov: np.ndarray = field(default_factory=_nan22)


@dataclass(frozen=True)
class TrackerContext:
    """What the pipeline knows about the rig, for trackers that ask (``bind``).

    Attributes
    ----------
    camera : CameraModel or None
        The lens (raw pixels <-> rays).
    plane : PlaneHomography or None
        The marker plane (world mm <-> normalized coordinates).
    link_lengths_mm : (float, float)
        Base->elbow and elbow->tip marker distances.
    roles : dict
        Role (``base``, ``elbow``, ``tip``) -> marker name.
    joint_limits : (2, 2) ndarray or None
        ``[[lo1, hi1], [lo2, hi2]]`` radians (the manifest's ``[arm] joint_limits_deg``).
    base_world : callable
        ``base_world() -> (2,) ndarray``: the base marker's world position in
        mm as the pipeline knows it at the time of the call (the mean of its
        detections for ``base=fixed``; the origin for ``base=origin``). The
        kinematic origin of the arm.
    image_size : (int, int)
        ``(width, height)`` of the raw frames.
    base_mode : str
        The pipeline's ``base`` option (``fixed``, ``detected``, ``origin``).
    """

    camera: object
    plane: object
    link_lengths_mm: tuple[float, float]
    roles: dict
    joint_limits: np.ndarray | None
    base_world: Callable[[], np.ndarray]
    image_size: tuple[int, int]
    base_mode: str = "fixed"

    @property
    def calibrated(self) -> bool:
        return self.camera is not None and self.plane is not None


@dataclass
class JointEstimate:
    """A joint-space tracker's belief at one frame (after its update).

    Attributes
    ----------
    q : (2,) ndarray
        ``(joint1, joint2)`` radians in ``(-pi, pi]``; NaN where a joint is lost.
    cov : (2, 2) ndarray
        Their covariance, rad^2 (NaN rows and columns for a lost joint).
    rate : (2,) ndarray
        Joint rates, rad/s.
    status : (str, str)
        Per joint: ``measured`` (an observation of this frame constrained
        it), ``predicted`` (coasting) or ``lost``.
    prior_q, prior_cov : ndarray
        The prediction before this frame's observations (the search used it).
    outlines : dict
        Marker name -> ``(N, 2)`` raw pixels: the prior's 2-sigma region in
        joint space mapped through the kinematics, the plane and the lens
        (an arc for the elbow, a closed curve for the tip); absent when lost.
    """

    q: np.ndarray
    cov: np.ndarray
    rate: np.ndarray
    status: tuple[str, str]
    prior_q: np.ndarray = field(default_factory=_nan2)
    prior_cov: np.ndarray = field(default_factory=_nan22)
    outlines: dict = field(default_factory=dict)


class Tracker(ABC):
    """Base class of trackers.

    Parameters
    ----------
    markers : sequence of str
        Names of the markers to track.
    **options
        Tracker-specific settings; unknown ones raise ``TypeError``.
    """

    name: ClassVar[str] = ""

    def __init__(self, markers: Sequence[str], **options):
        self.markers = tuple(markers)
        if options:
            from ..plugins import unknown_options_message

            raise TypeError(unknown_options_message(type(self), options))

    @abstractmethod
    def predict(self, t: float) -> dict[str, TrackState]:
        """Prior for every marker at time `t` (seconds). Lost markers have NaN `uv`."""

    @abstractmethod
    def update(self, observations: Mapping[str, MarkerObservation]) -> dict[str, TrackState]:
        """Posterior after this frame's observations (call after `predict`)."""

    def reset(self) -> None:  # noqa: B027 (optional hook, not abstract)
        """Forget every track."""
