"""Marker trackers: smooth and bridge a detector's observations over time.

Registered names (entry-point group ``scara_view.trackers``):

* ``none``   -- `NoTracker`: the observations as they are;
* ``coast``  -- `CoastTracker`: hold the last measurement for a few frames;
* ``kalman`` -- `KalmanTracker`: filterpy Kalman filters, presets ``cv``
  (constant velocity, gated; the default) and ``paper`` (the paper's filter).

Load one by name with ``scara_view.plugins.load("tracker", name)``.
"""

from .base import COASTED_OUT, JUMP_TOO_LARGE, LOST, MEASURED, PREDICTED, Tracker, TrackState
from .coast import CoastTracker, HoldFilter
from .filtered import NO_OBSERVATION, FilteredTracker, FrameClock, MarkerFilter
from .kalman import KalmanMarkerFilter, KalmanTracker, cv_filter, paper_filter
from .passthrough import NoTracker

__all__ = [
    "COASTED_OUT", "JUMP_TOO_LARGE", "LOST", "MEASURED", "NO_OBSERVATION", "PREDICTED",
    "CoastTracker", "FilteredTracker", "FrameClock", "HoldFilter", "KalmanMarkerFilter",
    "KalmanTracker", "MarkerFilter", "NoTracker", "TrackState", "Tracker",
    "cv_filter", "paper_filter",
]
