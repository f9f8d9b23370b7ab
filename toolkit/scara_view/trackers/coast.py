"""The simplest coasting tracker: hold the last measured position.

A zero-velocity model with no smoothing. Measured: the estimate is the
measurement, with covariance ``sigma_px^2 I``. Each missed frame adds
``growth_px^2 I`` to the covariance (a random walk per frame), so the
detector's search window and the drawn ellipse widen while the marker is
unseen::

    measured:        x = z,        P = sigma^2 I
    k frames missed: x = z_last,   P = (sigma^2 + k growth^2) I

After ``max_coast`` missed frames the marker is ``lost`` (``coasted-out``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .filtered import FilteredTracker, MarkerFilter


class HoldFilter(MarkerFilter):
    """Zero-velocity hold of the last measurement.

    Parameters
    ----------
    uv : (2,) array_like
        First measurement, pixels.
    sigma_px : float
        Standard deviation of a measurement, pixels.
    growth_px : float
        Standard deviation added (in quadrature) per predicted frame, pixels.
    """

    def __init__(self, uv, sigma_px: float, growth_px: float):
        self.x = np.asarray(uv, dtype=np.float64).copy()
        self.r = float(sigma_px) ** 2
        self.q = float(growth_px) ** 2
        self.P = self.r * np.eye(2)

    def predict(self, t: float) -> None:
        self.P = self.P + self.q * np.eye(2)

    def update(self, z) -> None:
        self.x = np.asarray(z, dtype=np.float64).copy()
        self.P = self.r * np.eye(2)

    @property
    def uv(self) -> np.ndarray:
        return self.x

    @property
    def cov(self) -> np.ndarray:
        return self.P

    def innovation(self, z):
        return np.asarray(z, dtype=np.float64) - self.x, self.P + self.r * np.eye(2)


class CoastTracker(FilteredTracker):
    """Hold the last measured position for up to ``max_coast`` missed frames.

    Parameters
    ----------
    markers : sequence of str
        Names of the markers to track.
    max_coast : int
        Missed frames predicted before ``lost`` (``coasted-out``).
    gate : float or None
        Mahalanobis gate in sigmas (see `FilteredTracker`); None (default)
        accepts every observation.
    sigma_px : float
        Measurement standard deviation, pixels (the covariance when measured).
    growth_px : float
        Standard deviation added per missed frame, pixels; about the largest
        plausible move of a marker between frames.
    """

    name = "coast"

    def __init__(self, markers: Sequence[str], *, max_coast: int = 3, gate: float | None = None,
                 sigma_px: float = 1.0, growth_px: float = 150.0, **options):
        for key, val in (("sigma_px", sigma_px), ("growth_px", growth_px)):
            if not float(val) > 0:
                raise ValueError(f"{key} must be a positive number of pixels, got {val!r}")
        self.sigma_px = float(sigma_px)
        self.growth_px = float(growth_px)
        super().__init__(markers, max_coast=max_coast, gate=gate, **options)

    def create_filter(self, uv, t):
        return HoldFilter(uv, self.sigma_px, self.growth_px)
