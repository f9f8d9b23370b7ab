"""Kalman-filter marker tracking (filterpy), one filter per marker.

Two presets of the same linear filter on the state ``x = [u, v, du, dv]``
(pixels and pixels per unit of the transition), measurement ``z = [u, v]``::

    prior:      x- = F x,            P- = F P F' + Q
    innovation: y  = z - H x-,       S  = H P- H' + R
    posterior:  K  = P- H' S^-1,     x  = x- + K y,    P = (I - K H) P-
    H = [[1, 0, 0, 0],
         [0, 1, 0, 0]]

Gate: an observation is rejected (``jump-too-large``) when its Mahalanobis
distance ``d = sqrt(y' S^-1 y)`` exceeds ``gate`` sigmas. ``d^2`` is
chi-square with 2 degrees of freedom for a correct model, so
``P(d > g) = exp(-g^2 / 2)``: ``g = 6`` turns away 1.5e-8 of the true
observations.

``paper`` (the paper's filter, as printed)::

    F = I4,  Q = 0.1 I4,  R = 0.1 I2,  x0 = [z0, 0, 0],  P0 = 0.1 I4

With ``F = I`` the velocity is never propagated into the position and is
never observed: the position is a random walk per frame, whatever the time
between frames, and the velocity states are inert. Since ``Q`` and ``R``
are equal, the steady state is ``P- = (1 + sqrt 5)/20 = 0.162 px^2``, gain
``K = P-/(P- + R) = (sqrt 5 - 1)/2 = 0.618``: an exponential moving average
``u_k = u_{k-1} + 0.618 (z_k - u_{k-1})``. Measured, it follows the
measurement closely for a still marker but trails a moving one by about
``(1 - K)/K = 0.62`` of its step per frame (tens of pixels for a marker that
moves a hundred per frame); unmeasured, it holds still at the last estimate.
Its ``S`` is about 0.26 px^2 (a half-pixel sigma), so any gate would reject
every real move: the preset's gate defaults to None.

``cv`` (the project's default): constant velocity over the real time between
frames ``dt = t_k - t_{k-1}`` (seconds; irregular allowed), driven by
continuous white-noise acceleration of spectral density ``q`` (px^2/s^3),
filterpy's ``Q_continuous_white_noise(dim=2, dt, q, block_size=2,
order_by_dim=False)``::

    F = [[1, 0, dt, 0 ],       Q = q [[dt^3/3, 0,      dt^2/2, 0     ],
         [0, 1, 0,  dt],              [0,      dt^3/3, 0,      dt^2/2],
         [0, 0, 1,  0 ],              [dt^2/2, 0,      dt,     0     ],
         [0, 0, 0,  1 ]]              [0,      dt^2/2, 0,      dt    ]]

    R = r I2,  x0 = [z0, 0, 0],  P0 = diag(r, r, v0^2, v0^2)

From rest, the prior's position sigma is about ``sqrt(q dt^3 / 3)`` plus
what the velocity's own uncertainty adds: with the default ``q = 3e4`` about
140 px for ``dt = 1 s`` and 50 px for ``dt = 0.5 s``; it grows as
``dt^1.5``. For a rig whose frames are much closer in time but still jump
hundreds of pixels, raise ``q`` (keep ``q dt^3`` about 3e4 px^2).

Camera rate (``step_px``). A fixed ``q`` suits frames seconds apart, not
video: at 30 frames/s the prior's position sigma from ``q = 3e4`` is
``sqrt(q dt^3 / 3)`` = 0.6 px a step, while a ball thrown by hand, or a
handheld camera, changes the image velocity by several pixels a frame (the
gate turned away real motion: "jump-too-large: 6.1 sigma > gate 6"). What a
frame's motion can do is bounded in pixels, whatever the rate: so the
process noise of a step has a floor in pixels, ``step_px``, and the
spectral density used for a step of ``dt`` is

    q(dt) = max(q, 3 step_px^2 / dt^3)

(the floor term makes ``sqrt(q dt^3 / 3)`` = ``step_px``: one step's
position sigma; its velocity sigma is ``sqrt(3) step_px / dt``, about
``1.7 step_px`` per frame). By default ``step_px`` is ``STEP_SHARE`` = 1 %
of the image diagonal (11 px at 960x540, 24 px at 1920x1440), told by the
pipeline (`KalmanTracker.bind`). The floor only acts when frames are close
in time: at 1920x1440 it passes ``q = 3e4`` for ``dt`` under 0.39 s
(2.6 frames/s; ``dt = (3 step_px^2 / q)^(1/3)``), so the rig's frames,
seconds apart (the simulator's 0.5 frames/s), are filtered as before.

The floor then follows the image motion the session shows (``follow``):
each filter keeps an exponential mean (weight ``FOLLOW_WEIGHT``) of its
accepted innovations' squared length, and a step's floor is the larger of
``step_px`` and ``FOLLOW_GAIN`` times its root, up to ``FOLLOW_CAP`` times
``step_px``. A handheld or vibrating camera moves every marker together and
so raises every filter's floor; a still camera and a smooth motion leave it
at ``step_px``. Measured on the simulator at 30 and 60 frames/s
(``benchmarks/camera_rate.py``, docs/accuracy.md "Camera rate"): the fixed
``q`` turns real motion away ("jump-too-large"), the floor does not, and at
the rig's 0.5 frames/s the two are the same.

Why the continuous form and not the discrete (piecewise-constant)
``Q_discrete_white_noise``: the discrete ``Q`` is rank one per axis (position
and velocity noise fully correlated), and with the wide prior chosen below
its steady-state velocity gain tends to ``2/dt``: the velocity over-reacts to
every measurement's noise. Measured on a straight line at 50 px/frame with
0.5 px noise, coasting one missed frame was off by 7.1 px with the discrete
form and 1.8 px with the continuous one, for any ``q`` in 1e3..1e5.

Trade-off chosen for ``cv``: the measurement is what is accurate (sub-pixel
centres), and the joint angles need well under a degree, so the posterior of
a measured marker must not trail it. The arm may also move 15 degrees
(200-300 px) between frames seconds apart, from rest or reversing, which a
constant-velocity prior cannot foresee; the gate and the detector's search
window must still admit such a move. Both ask for a prior that is wide
compared with the measurement, ``P- >> R`` (``R`` = 0.25 px^2, ``P-`` ~ 1e4
px^2): the gain is close to 1, the posterior sits on the measurement (no
lag, no bias from a wrong motion model), and the filter's work is done
*between* measurements -- the gate, the search window (``TrackState.cov`` =
``P-[:2, :2]``), and coasting on the estimated velocity through short
misses. What is given up is smoothing: a still marker's estimate is barely
smoother than its measurements (the measured RMS ratio is 1.00). Getting
real smoothing back needs a second, quiet motion mode: a two-mode IMM
(quiet ``q`` 0.1-10 and this one) was tried and smoothed a still marker to
0.75-0.87 of the noise, but on slow curved sweeps (2-5 deg/frame) it was
1.15-1.4 times worse than the raw measurement, so it was not adopted.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import KalmanFilter

from .filtered import FilteredTracker, MarkerFilter

PRESETS = ("paper", "cv")

H_UV = np.array([[1.0, 0.0, 0.0, 0.0],
                 [0.0, 1.0, 0.0, 0.0]])

# Defaults of the presets: process noise q, measurement noise r, gate (sigmas).
PAPER_Q = 0.1
PAPER_R = 0.1
CV_Q = 3.0e4        # white-noise acceleration spectral density, px^2/s^3
CV_R = 0.25         # measurement sigma 0.5 px
CV_V0 = 300.0       # sigma of the unknown initial velocity, px/s
CV_GATE = 6.0
STEP_SHARE = 0.01   # the floor of a step's position sigma, share of the image diagonal
FOLLOW_WEIGHT = 0.3  # weight of the newest innovation in the followed motion
FOLLOW_GAIN = 1.0    # the floor follows this many times the innovations' RMS ...
FOLLOW_CAP = 3.0     # ... up to this many times step_px


def paper_filter(uv, q: float = PAPER_Q, r: float = PAPER_R) -> KalmanFilter:
    """The paper's filter: ``F = I4``, ``Q = q I4``, ``R = r I2``, started at `uv`.

    Parameters
    ----------
    uv : (2,) array_like
        First measurement, pixels.
    q, r : float
        Process and measurement noise variances (0.1 in the paper).

    Returns
    -------
    filterpy.kalman.KalmanFilter
    """
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.x = np.array([[uv[0]], [uv[1]], [0.0], [0.0]], dtype=np.float64)
    kf.F = np.eye(4)
    kf.H = H_UV.copy()
    kf.Q = q * np.eye(4)
    kf.R = r * np.eye(2)
    kf.P = 0.1 * np.eye(4)
    return kf


def cv_transition(dt: float) -> np.ndarray:
    """Constant-velocity ``F`` for a step of `dt` seconds (state ``[u, v, du, dv]``)."""
    F = np.eye(4)
    F[0, 2] = F[1, 3] = dt
    return F


def cv_process_noise(dt: float, q: float) -> np.ndarray:
    """Continuous white-noise acceleration ``Q`` of spectral density `q` over `dt`.

    State order ``[u, v, du, dv]``; per axis ``q [[dt^3/3, dt^2/2], [dt^2/2, dt]]``.
    """
    return Q_continuous_white_noise(dim=2, dt=dt, spectral_density=q, block_size=2,
                                    order_by_dim=False)


def rate_q(dt: float, q: float, step_px: float | None) -> float:
    """The spectral density of a step of `dt` s: ``max(q, 3 step_px^2 / dt^3)`` (module docstring).

    Parameters
    ----------
    dt : float
        Time since the last step, seconds.
    q : float
        Spectral density of the white-noise acceleration, px^2/s^3.
    step_px : float or None
        Floor of the step's position sigma, pixels; None: `q` as it is.

    Returns
    -------
    float

    Examples
    --------
    >>> rate_q(0.5, 3e4, 24.0)      # frames seconds apart: q itself
    30000.0
    >>> round(rate_q(1 / 30, 3e4, 11.0))   # video: the floor, 11 px a step
    9801000
    """
    if step_px is None or not dt > 0:
        return q
    return max(q, 3.0 * step_px * step_px / dt ** 3)


def cv_filter(uv, q: float = CV_Q, r: float = CV_R, v0: float = CV_V0) -> KalmanFilter:
    """A constant-velocity filter started at `uv` with an unknown velocity.

    Parameters
    ----------
    uv : (2,) array_like
        First measurement, pixels.
    q : float
        Spectral density of the white-noise acceleration, px^2/s^3.
    r : float
        Measurement variance, px^2.
    v0 : float
        Standard deviation of the initial velocity, px/s.

    Returns
    -------
    filterpy.kalman.KalmanFilter
        ``F`` and ``Q`` are set per step by `KalmanMarkerFilter.predict`.
    """
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.x = np.array([[uv[0]], [uv[1]], [0.0], [0.0]], dtype=np.float64)
    kf.H = H_UV.copy()
    kf.R = r * np.eye(2)
    kf.P = np.diag([r, r, v0 ** 2, v0 ** 2]).astype(np.float64)
    return kf


class KalmanMarkerFilter(MarkerFilter):
    """A filterpy `KalmanFilter` behind the `MarkerFilter` interface.

    Parameters
    ----------
    kf : filterpy.kalman.KalmanFilter
        State ``[u, v, du, dv]``, measurement ``[u, v]``.
    t : float
        Time of the filter's state, seconds.
    step : callable, optional
        ``step(dt) -> (F, Q)`` for a step of `dt` seconds; None keeps the
        filter's own ``F`` and ``Q`` (one step per frame, whatever `dt`).
    """

    def __init__(self, kf: KalmanFilter, t: float,
                 step: Callable[..., tuple[np.ndarray, np.ndarray]] | None = None,
                 follow: bool = False):
        self.kf = kf
        self.t = float(t)
        self.step = step
        self.follow = follow
        self.motion = 0.0   # exponential mean of accepted innovations' squared length, px^2

    def predict(self, t: float) -> None:
        if self.step is not None:
            dt = float(t) - self.t
            self.kf.F, self.kf.Q = (self.step(dt, self.motion) if self.follow
                                    else self.step(dt))
        self.kf.predict()
        self.t = float(t)

    def update(self, z) -> None:
        z = np.asarray(z, dtype=np.float64).reshape(2, 1)
        if self.follow:
            y = z[:, 0] - (self.kf.H @ self.kf.x)[:, 0]
            self.motion += FOLLOW_WEIGHT * (float(y @ y) - self.motion)
        self.kf.update(z)

    @property
    def uv(self) -> np.ndarray:
        return self.kf.x[:2, 0].copy()

    @property
    def cov(self) -> np.ndarray:
        return self.kf.P[:2, :2].copy()

    @property
    def velocity(self) -> np.ndarray:
        """Velocity estimate (2,): px/s for ``cv``, px/frame (inert) for ``paper``."""
        return self.kf.x[2:, 0].copy()

    @property
    def pixel_velocity(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``cv``'s velocity (px/s) and its covariance; None for ``paper`` (its velocity
        states are inert)."""
        if self.step is None:
            return None
        return self.kf.x[2:, 0].copy(), self.kf.P[2:, 2:].copy()

    def innovation(self, z):
        kf = self.kf
        y = np.asarray(z, dtype=np.float64) - (kf.H @ kf.x)[:, 0]
        S = kf.H @ kf.P @ kf.H.T + kf.R
        return y, S


class KalmanTracker(FilteredTracker):
    """One filterpy Kalman filter per marker (see the module docstring for the maths).

    Parameters
    ----------
    markers : sequence of str
        Names of the markers to track.
    preset : {'cv', 'paper'}
        ``cv``: constant velocity over the frames' real time steps (default);
        ``paper``: the paper's ``F = I4`` random walk, one step per frame.
    max_coast : int
        Frames predicted after the last accepted measurement before
        ``lost`` (``coasted-out``).
    gate : float, None or 'default'
        Mahalanobis gate in sigmas; None disables it. Default: 6 for ``cv``,
        None for ``paper``.
    q : float, optional
        Process noise: ``cv`` the spectral density of the white-noise
        acceleration in px^2/s^3 (default 3e4); ``paper`` the diagonal of
        ``Q`` (default 0.1).
    r : float, optional
        Measurement variance, px^2 (``cv`` 0.25, ``paper`` 0.1).
    v0 : float, optional
        ``cv`` only: standard deviation of a new track's unknown velocity, px/s.
    step_px : float, 'auto' or None
        cv only: the smallest position sigma a step's prediction has, in
        pixels, whatever the frame rate (see "Camera rate" above); 'auto'
        (default) is 1 % of the image diagonal; None keeps q at every rate
        (frames seconds apart).
    follow : bool
        cv only: raise that floor with the motion the marker's own
        measurements show (a handheld camera), up to 3 times step_px;
        default True.
    """

    name = "kalman"

    def __init__(self, markers: Sequence[str], *, preset: str = "cv", max_coast: int = 3,
                 gate: float | None | str = "default", q: float | None = None,
                 r: float | None = None, v0: float | None = None,
                 step_px: float | None | str = "auto", follow: bool = True, **options):
        if preset not in PRESETS:
            raise ValueError(f"unknown kalman preset {preset!r}; valid: {', '.join(PRESETS)}")
        paper = preset == "paper"
        if paper and v0 is not None:
            raise ValueError("v0 applies to preset 'cv' only (the paper's velocity is inert)")
        self.preset = preset
        self.q = float((PAPER_Q if paper else CV_Q) if q is None else q)
        self.r = float((PAPER_R if paper else CV_R) if r is None else r)
        self.v0 = float(CV_V0 if v0 is None else v0)
        for key, val in (("q", self.q), ("r", self.r), ("v0", self.v0)):
            if not val > 0:
                raise ValueError(f"{key} must be a positive variance, got {val!r}")
        if gate == "default":
            gate = None if paper else CV_GATE
        if step_px not in ("auto", None) and not (isinstance(step_px, (int, float))
                                                  and not isinstance(step_px, bool)
                                                  and step_px > 0):
            raise ValueError(f"step_px must be 'auto', None or a positive number of pixels, "
                             f"got {step_px!r}")
        if paper and step_px not in ("auto", None):
            raise ValueError("step_px applies to preset 'cv' only (the paper's filter has no time step)")
        self.step_px = None if paper else step_px
        self.follow = bool(follow) and not paper
        self._step = step_px if isinstance(step_px, (int, float)) else None
        super().__init__(markers, max_coast=max_coast, gate=gate, **options)

    def bind(self, context) -> None:
        """Take the image size from the pipeline: the 'auto' floor of `step_px` (module docstring)."""
        if self.step_px == "auto" and context.image_size is not None:
            w, h = context.image_size
            self._step = STEP_SHARE * float(np.hypot(w, h))

    def step_noise(self, dt: float, motion: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """``(F, Q)`` of a ``cv`` step of `dt` s; `motion` the filter's followed motion, px^2."""
        step = self._step
        if step is not None and self.follow:
            step = min(FOLLOW_CAP * step, max(step, FOLLOW_GAIN * float(np.sqrt(motion))))
        return cv_transition(dt), cv_process_noise(dt, rate_q(dt, self.q, step))

    def create_filter(self, uv, t) -> KalmanMarkerFilter:
        if self.preset == "paper":
            return KalmanMarkerFilter(paper_filter(uv, self.q, self.r), t)
        return KalmanMarkerFilter(cv_filter(uv, self.q, self.r, self.v0), t,
                                  step=self.step_noise, follow=self.follow)
