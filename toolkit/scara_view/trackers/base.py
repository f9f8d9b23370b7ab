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
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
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
    """

    marker: str
    status: str
    uv: np.ndarray = field(default_factory=_nan2)
    cov: np.ndarray = field(default_factory=_nan22)
    reason: str = ""
    coasted: int = 0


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
