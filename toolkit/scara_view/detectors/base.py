"""What every detector takes and gives.

A detector looks at one raw frame and says, per marker, where the marker is
(or why it is not found). It may keep state between frames (the HSV particle
filter does). Detectors are registered by name in the entry-point group
``scara_view.detectors`` (see `scara_view.plugins`).

``hints`` tell a detector where a tracker expects each marker, so that once a
marker is locked only a window around the prediction is searched; a marker
with no hint is searched over the whole frame (acquisition).

A detector that sets ``takes_known = True`` also takes ``known``: blobs the
caller has located for good (`KnownBlob`: a base that does not move, once
locked). It may leave a blob centred on one unmeasured and report it as a
candidate at the known place, ranked last: the pipeline assigns it as it
would the measured blob, so this only saves a full-resolution measurement
in a whole-frame search.

A detector reports *candidates*: every blob that passed its colour and shape
tests, best first. Markers that share a colour (base and elbow are both green)
see the same candidates; the pipeline assigns them using the arm's geometry,
which is also how distractors (a tomato, a leaf) are turned away.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..geometry.camera import CameraModel
from ..session.frames import Frame
from ..session.manifest import MarkerSpec

# Why a marker was not found. Values are stable: they reach exports and Rerun.
OUTSIDE_VIEW = "outside-view"        # the search window lies outside the image / fisheye circle
NO_COLOUR = "no-colour"              # no pixel passed the colour test
REJECTED_SIZE = "rejected-size"      # colour blobs found, all too small or too large
REJECTED_SHAPE = "rejected-shape"    # colour blobs of the right size, none circular enough
MERGED = "merged"                    # in a blob of its colour with something else, not told apart
NOT_ANNOTATED = "not-annotated"      # annotations.csv has no row for it
FRAME_UNREADABLE = "frame-unreadable"
NO_CALIBRATION = "no-calibration"    # the step needs camera.yaml / plane.yaml and there is none


@dataclass(frozen=True)
class SearchHint:
    """Where to look for a marker: a raw pixel and a radius in pixels.

    ``marker_radius_px``, when the rig's calibration knows it, is the marker's
    apparent radius at ``uv`` (`geometry.marker_size.apparent_radius_px`, times
    the marker's measured scale over it: `sizes.SizeScale`): a
    detector that separates a marker from a blob of its colour looks for a
    sphere of that size (`detectors.merged`), and measures a sphere smeared
    by motion as one of that size (`detectors.smear`).

    ``motion_px``, when the tracker estimates the marker's velocity (a
    camera-rate session), is how far it moves over the time since the last
    frame (velocity times that time, pixels, ``(2,)``), ``motion_sd_px`` the
    largest standard deviation of that: an exposure is never longer than the
    time between frames, so a smear longer than that, or across it, is not the
    marker's (`detectors.smear.capsule_roundness`).
    """

    uv: np.ndarray
    radius: float
    marker_radius_px: float | None = None
    motion_px: np.ndarray | None = None
    motion_sd_px: float = float("nan")


@dataclass(frozen=True)
class KnownBlob:
    """A blob the caller has located already: ``name`` (a marker), its pixel and radius."""

    name: str
    uv: np.ndarray
    radius: float

    def covers(self, uv) -> bool:
        """Whether a pixel lies on this blob (within its radius)."""
        return bool(np.hypot(*(np.asarray(uv, dtype=np.float64) - self.uv)) <= self.radius)


def _empty2():
    return np.empty((0, 2))


def _empty1():
    return np.empty((0,))


@dataclass
class MarkerObservation:
    """One detector's result for one marker in one frame.

    Attributes
    ----------
    marker : str
        Marker name.
    found : bool
        Whether the detector found it.
    uv : (2,) ndarray
        Best candidate, raw pixels; NaN when not found.
    score : float
        Confidence in [0, 1] of the best candidate (NaN when not found).
    reason : str
        Empty when found, else one of the module's reason constants, with
        detail after a colon (``"rejected-size: 3 blobs, largest 210 px^2 < 900"``).
    candidates : (K, 2) ndarray
        Every candidate that passed, best first (row 0 is `uv` when found).
    candidate_scores : (K,) ndarray
        Their scores.
    radius_px : float
        Apparent radius of the best candidate in pixels, NaN when unknown.
    extra : dict
        Detector-specific data for logging (``particles`` (N, 2), ``weights`` (N,)).
    """

    marker: str
    found: bool
    uv: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    score: float = float("nan")
    reason: str = ""
    candidates: np.ndarray = field(default_factory=_empty2)
    candidate_scores: np.ndarray = field(default_factory=_empty1)
    radius_px: float = float("nan")
    extra: dict = field(default_factory=dict)

    @classmethod
    def miss(cls, marker: str, reason: str, **extra) -> MarkerObservation:
        return cls(marker=marker, found=False, reason=reason, extra=dict(extra))

    @property
    def reason_code(self) -> str:
        """The reason without its detail (``rejected-size``)."""
        return self.reason.split(":", 1)[0]


class Detector(ABC):
    """Base class of detectors.

    Parameters
    ----------
    markers : sequence of MarkerSpec
        The session's markers (base, elbow, tip).
    image_size : (int, int)
        ``(width, height)`` of the raw frames.
    camera : CameraModel, optional
        Intrinsics, when known (used to drop pixels outside the fisheye circle
        and to size markers).
    **options
        Detector-specific settings; unknown ones raise ``TypeError``.
    """

    name: ClassVar[str] = ""
    #: Whether `detect` takes ``known`` (a sequence of `KnownBlob`); see the module docstring.
    takes_known: ClassVar[bool] = False
    #: ``marker_radii(name, uv) -> (lo, hi) | None``: the radii (px) the marker may have at a
    #: raw pixel, from the rig's calibration and the marker's measured scale (what the pipeline
    #: keeps: `sizes.radius_bounds`), or None where nothing knows them. The pipeline sets it;
    #: a detector may use it where no hint gives the size: a whole-frame search.
    marker_radii: Callable[[str, np.ndarray], tuple[float, float] | None] | None = None

    def __init__(self, markers: Sequence[MarkerSpec], image_size: tuple[int, int],
                 camera: CameraModel | None = None, **options):
        self.markers = tuple(markers)
        self.image_size = (int(image_size[0]), int(image_size[1]))
        self.camera = camera
        if options:
            from ..plugins import unknown_options_message

            raise TypeError(unknown_options_message(type(self), options))

    @abstractmethod
    def detect(self, frame: Frame, hints: Mapping[str, SearchHint] | None = None,
               markers: Sequence[str] | None = None) -> dict[str, MarkerObservation]:
        """Find markers in one frame.

        Parameters
        ----------
        frame : Frame
            The raw frame (``frame.image`` is BGR uint8).
        hints : mapping of marker name to SearchHint, optional
            Search windows from the tracker; markers without one are searched
            over the whole frame.
        markers : sequence of str, optional
            Names of the markers to look for; default all.

        Returns
        -------
        dict of str to MarkerObservation
            One entry for each requested marker.
        """

    def reset(self) -> None:  # noqa: B027 (optional hook, not abstract)
        """Forget any state kept between frames."""
