"""A shared base for trackers that keep one filter per marker.

The bookkeeping follows norfair's: a marker's filter is created from its
first accepted measurement (`FilteredTracker.create_filter`), a counter
counts the frames since the last accepted measurement, and after
``max_coast`` frames of prediction with nothing accepted the filter is
dropped and the marker is ``lost`` with reason ``coasted-out``. The next
observation of a lost marker starts a new filter (no gate: a stale
prediction says nothing about where the marker is now).

Per marker and frame (``k`` = frames since the last accepted measurement)::

    never seen, or dropped              -> lost       (reason: the detector's)
    observation accepted                -> measured   (k = 0)
    missed, or rejected by the gate     -> predicted  (k = 1 .. max_coast)
    k > max_coast at predict            -> lost       (reason: coasted-out: <detector's>)

When a marker is not measured, its `TrackState.reason` carries why: the
detector's own reason (``outside-view: ...``), ``jump-too-large: ...`` when
the gate turned the observation away, or ``coasted-out: <the detector's
reason>`` once the track is dropped, so a gap in the output can be traced
to its cause.

The frame protocol (`FrameClock`): ``predict(t)`` opens a frame, ``update``
closes it. Time must not decrease. A second ``predict`` at the same ``t``
before ``update`` returns the same prior; a ``predict`` at a later ``t``
before ``update`` closes the open frame as if nothing had been observed
(reason ``no-observation``).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..detectors.base import MarkerObservation
from .base import COASTED_OUT, JUMP_TOO_LARGE, LOST, MEASURED, PREDICTED, Tracker, TrackState

# A marker the observations passed to `update` do not mention (or a frame
# closed by a later predict without any update).
NO_OBSERVATION = "no-observation"


class MarkerFilter(ABC):
    """One marker's filter: the part a `FilteredTracker` swaps.

    A filter lives in raw pixels. It is created from a first measurement and
    is then advanced with `predict` and corrected with `update` (or told of a
    miss with `miss`).
    """

    @abstractmethod
    def predict(self, t: float) -> None:
        """Advance the estimate to time `t` (seconds, never earlier than the last)."""

    @abstractmethod
    def update(self, z: np.ndarray) -> None:
        """Fold in a measurement `z` (2,) of the position, pixels."""

    def miss(self) -> None:  # noqa: B027 - optional hook
        """This frame had no accepted measurement (default: nothing to do)."""

    @property
    @abstractmethod
    def uv(self) -> np.ndarray:
        """Position estimate (2,), pixels."""

    @property
    @abstractmethod
    def cov(self) -> np.ndarray:
        """Position covariance (2, 2), pixels^2."""

    @abstractmethod
    def innovation(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Residual ``y = z - H x`` (2,) and its covariance ``S`` (2, 2) at the prior."""

    @property
    def pixel_velocity(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Image velocity (2,) px/s and its covariance (2, 2), or None when the filter has
        none (default)."""
        return None

    def mahalanobis(self, z: np.ndarray) -> float:
        """Mahalanobis distance of `z` from the prior, ``sqrt(y' S^-1 y)``, in sigmas."""
        y, S = self.innovation(z)
        return math.sqrt(float(y @ np.linalg.solve(S, y)))


class FrameClock:
    """The predict/update protocol of a tracker, shared by every tracker here.

    `begin` is called by ``predict(t)`` and says whether a new frame starts;
    `end` by ``update``.
    """

    def __init__(self):
        self.t: float | None = None   # time of the open or last frame
        self.open = False             # predict called, update not yet

    def begin(self, t) -> bool:
        """Open a frame at `t`; False when `t` repeats the open frame's time."""
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"t must be a finite time in seconds, got {t}")
        if self.t is not None and t < self.t:
            raise ValueError(f"t={t} is earlier than the previous frame's t={self.t}; "
                             "frames must come in time order (call reset() to start over)")
        if self.open and t == self.t:
            return False
        self.t = t
        self.open = True
        return True

    def end(self) -> None:
        if not self.open:
            raise RuntimeError("update() called without predict(t) for this frame")
        self.open = False


@dataclass
class _Track:
    filter: MarkerFilter | None = None
    seen: bool = False      # a filter existed once (so a loss is a coast-out)
    coasted: int = 0
    reason: str = ""        # why the last frame was not measured


def _check_observation(name: str, obs: MarkerObservation | None) -> MarkerObservation:
    if obs is None:
        return MarkerObservation.miss(name, NO_OBSERVATION)
    if obs.found:
        uv = np.asarray(obs.uv, dtype=np.float64)
        if uv.shape != (2,) or not np.all(np.isfinite(uv)):
            raise ValueError(f"observation of {name!r} is found but its uv is {obs.uv!r}; "
                             "a found observation needs a finite (u, v)")
    return obs


class FilteredTracker(Tracker):
    """A tracker that runs one `MarkerFilter` per marker.

    Subclasses implement `create_filter`.

    Parameters
    ----------
    markers : sequence of str
        Names of the markers to track.
    max_coast : int
        Frames a marker is predicted after its last accepted measurement
        before it is ``lost`` (``coasted-out``). 0: never predicted.
    gate : float or None
        Mahalanobis distance (in sigmas of the innovation covariance ``S``)
        beyond which an observation is rejected (``jump-too-large``); None
        accepts every observation.
    **options
        Unknown options raise ``TypeError``.
    """

    def __init__(self, markers: Sequence[str], *, max_coast: int = 3,
                 gate: float | None = None, **options):
        super().__init__(markers, **options)
        if isinstance(max_coast, bool) or int(max_coast) != max_coast or max_coast < 0:
            raise ValueError(f"max_coast must be an integer >= 0, got {max_coast!r}")
        if gate is not None and not (float(gate) > 0):
            raise ValueError(f"gate must be a positive number of sigmas or None, got {gate!r}")
        self.max_coast = int(max_coast)
        self.gate = None if gate is None else float(gate)
        self.reset()

    @abstractmethod
    def create_filter(self, uv: np.ndarray, t: float) -> MarkerFilter:
        """A new filter for a marker first measured at `uv` (2,) at time `t`."""

    def reset(self) -> None:
        self._tracks = {m: _Track() for m in self.markers}
        self._clock = FrameClock()
        self._prior: dict[str, TrackState] = {}

    # -- the frame protocol -------------------------------------------------

    def predict(self, t: float) -> dict[str, TrackState]:
        if self._clock.open and float(t) != self._clock.t:
            self.update({})          # the open frame saw nothing
        if not self._clock.begin(t):
            return _copy_states(self._prior)
        states = {}
        for name, tr in self._tracks.items():
            if tr.seen:
                tr.coasted += 1
            if tr.filter is not None:
                if tr.coasted > self.max_coast:
                    tr.filter = None
                else:
                    tr.filter.predict(self._clock.t)
            states[name] = self._state(name, tr, PREDICTED, tr.reason)
        self._prior = states
        return _copy_states(states)

    def update(self, observations: Mapping[str, MarkerObservation]) -> dict[str, TrackState]:
        self._clock.end()
        states = {}
        for name, tr in self._tracks.items():
            obs = _check_observation(name, observations.get(name))
            z = np.asarray(obs.uv, dtype=np.float64) if obs.found else None
            if tr.filter is None:
                if z is not None:
                    tr.filter = self.create_filter(z.copy(), self._clock.t)
                    tr.seen, tr.coasted, tr.reason = True, 0, ""
                else:
                    tr.reason = obs.reason
                states[name] = self._state(name, tr, MEASURED, tr.reason)
                continue
            if z is not None and self.gate is not None:
                d = tr.filter.mahalanobis(z)
                if not d <= self.gate:
                    tr.filter.miss()
                    tr.reason = f"{JUMP_TOO_LARGE}: {d:.1f} sigma > gate {self.gate:g}"
                    states[name] = self._state(name, tr, PREDICTED, tr.reason)
                    continue
            if z is not None:
                tr.filter.update(z)
                tr.coasted, tr.reason = 0, ""
                states[name] = self._state(name, tr, MEASURED, "")
            else:
                tr.filter.miss()
                tr.reason = obs.reason
                states[name] = self._state(name, tr, PREDICTED, tr.reason)
        return states

    # -- helpers ------------------------------------------------------------

    def _state(self, name: str, tr: _Track, status: str, reason: str) -> TrackState:
        """The state of a track whose filter is `status` (lost when it has none)."""
        if tr.filter is None:
            if tr.seen:
                reason = f"{COASTED_OUT}: {reason}" if reason else COASTED_OUT
            return TrackState(name, LOST, reason=reason, coasted=tr.coasted if tr.seen else 0)
        vel = tr.filter.pixel_velocity
        v, vc = (np.full(2, np.nan), np.full((2, 2), np.nan)) if vel is None else vel
        return TrackState(name, status, uv=np.array(tr.filter.uv, dtype=np.float64),
                          cov=np.array(tr.filter.cov, dtype=np.float64),
                          reason="" if status == MEASURED else reason, coasted=tr.coasted,
                          velocity=np.array(v, dtype=np.float64),
                          velocity_cov=np.array(vc, dtype=np.float64))

    def filter_of(self, marker: str) -> MarkerFilter | None:
        """The live filter of `marker` (None when lost), for inspection and logging."""
        return self._tracks[marker].filter


def _copy_states(states: Mapping[str, TrackState]) -> dict[str, TrackState]:
    return {k: TrackState(s.marker, s.status, s.uv.copy(), s.cov.copy(), s.reason, s.coasted,
                          s.velocity.copy(), s.velocity_cov.copy())
            for k, s in states.items()}
