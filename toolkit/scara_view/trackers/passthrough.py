"""No tracking: the detector's observations, passed through.

A marker is ``measured`` at the detector's position when found and
``lost`` (with the detector's reason) otherwise: no smoothing, no
coasting. `NoTracker.predict` still gives the detector a place to look:
the last measured position with a large covariance ``search_px^2 I``
(NaN for a marker never seen), so a detector that searches around its
hints keeps looking near where the marker was.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..detectors.base import MarkerObservation
from .base import LOST, MEASURED, PREDICTED, Tracker, TrackState
from .filtered import FrameClock, _check_observation, _copy_states


class NoTracker(Tracker):
    """Pass observations through unchanged.

    Parameters
    ----------
    markers : sequence of str
        Names of the markers.
    sigma_px : float
        Standard deviation reported for a measurement, pixels (`TrackState.cov`
        of a measured marker is ``sigma_px^2 I``).
    search_px : float
        Standard deviation of the prior around the last measured position,
        pixels: sizes the detector's search window.
    """

    name = "none"

    def __init__(self, markers: Sequence[str], *, sigma_px: float = 1.0,
                 search_px: float = 150.0, **options):
        for key, val in (("sigma_px", sigma_px), ("search_px", search_px)):
            if not float(val) > 0:
                raise ValueError(f"{key} must be a positive number of pixels, got {val!r}")
        super().__init__(markers, **options)
        self.sigma_px = float(sigma_px)
        self.search_px = float(search_px)
        self.reset()

    def reset(self) -> None:
        self._clock = FrameClock()
        self._last: dict[str, np.ndarray] = {}                 # last measured uv
        self._since = dict.fromkeys(self.markers, 0)           # frames since measured
        self._reason = dict.fromkeys(self.markers, "")
        self._prior: dict[str, TrackState] = {}

    def predict(self, t: float) -> dict[str, TrackState]:
        if self._clock.open and float(t) != self._clock.t:
            self.update({})
        if not self._clock.begin(t):
            return _copy_states(self._prior)
        states = {}
        for m in self.markers:
            if m in self._last:
                self._since[m] += 1
                states[m] = TrackState(m, PREDICTED, uv=self._last[m].copy(),
                                       cov=self.search_px ** 2 * np.eye(2),
                                       reason=self._reason[m], coasted=self._since[m])
            else:
                states[m] = TrackState(m, LOST, reason=self._reason[m])
        self._prior = states
        return _copy_states(states)

    def update(self, observations: Mapping[str, MarkerObservation]) -> dict[str, TrackState]:
        self._clock.end()
        states = {}
        for m in self.markers:
            obs = _check_observation(m, observations.get(m))
            if obs.found:
                uv = np.asarray(obs.uv, dtype=np.float64).copy()
                self._last[m], self._since[m], self._reason[m] = uv, 0, ""
                states[m] = TrackState(m, MEASURED, uv=uv.copy(),
                                       cov=self.sigma_px ** 2 * np.eye(2))
            else:
                self._reason[m] = obs.reason
                states[m] = TrackState(m, LOST, reason=obs.reason, coasted=self._since[m])
        return states
