"""Joint-space tracking: one unscented Kalman filter (filterpy) over the arm's joints.

The marker trackers follow each marker's pixel on its own; this one tracks
what moves them, the two joint angles, and predicts every marker from them.

State and motion (constant joint rates, white-noise joint acceleration of
spectral density ``q``, the same model as `kalman`'s ``cv`` preset, in joint space)::

    x = [a, b, da, db]                 joint 1, joint 2 (rad), their rates (rad/s)
    x- = F x,  F = [[I, dt I], [0, I]],  Q = q [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]]

Measurement: the raw pixels of the markers seen this frame, each optional::

    z = [u_e, v_e, u_t, v_t]  (or only the elbow's, or only the tip's)
    h(x) = lens(plane(base + FK(a, b)))      (`arm_view.ArmView.pixels`)
    R = r I

The lens model (OpenCV's fisheye or Brown-Conrady) has no handy derivative:
the unscented transform needs none. filterpy's ``UnscentedKalmanFilter.update(z,
R=R_k, hx=hx_k)`` is called with the ``hx`` and ``R`` of the visible set, so
an elbow alone updates joint 1 (and the rates), and the tip both joints.

Iterated update. The prior must admit jumps of 15 degrees between frames
seconds apart (sigma ~ 10 degrees) while the measurement fixes an angle to
a few hundredths of a degree, so one linearisation about the prior would
leave the nonlinearity of ``h`` in the result (a 15-degree step on a circle
is underestimated by ``1 - sin(15)/rad(15)`` = 1.1 %, 0.17 degree). The update
is therefore iterated (Gauss-Newton on the MAP cost): at iterate ``x_i`` the
sigma points are drawn about ``x_i`` with the prior's ``P-``, filterpy's update
gives ``x_f = x_i + K (z - h(x_i))`` and ``P+``, and the prior's pull is
restored by

    x_{i+1} = x_f - P+ P-^-1 (x_i - x-)

(the iterated-Kalman step ``x- + K (z - h(x_i) - H (x- - x_i))`` with
``K H = I - P+ P-^-1``). The first iterate is the prior with the joints the
observation implies; two or three iterations converge to 1e-9 rad.

Sigma points. filterpy's ``MerweScaledSigmaPoints(4, alpha=0.01, beta=2)``
put the points ``2 alpha = 0.02`` prior sigmas from the iterate (a fraction of
a degree), and the update takes the measurement's moments about the
iterate's own prediction, ``S = sum_k Wc_k (h_k - h(x_i))(h_k - h(x_i))' + R``
(a ``UT=`` function passed to filterpy's ``update``; the cross-covariance is
filterpy's). That is a derivative-free linearisation of the lens model at
the iterate, central differences in the directions of ``P-``, and the
iterations take the curvature. The unscented transform proper (moments about
its own mean) is kept where spread matters: the markers' pixel covariances,
which size the search windows. Its mean and covariance of the measurement,
in the update, would carry the curvature of ``h`` over the whole prior (the
``1 / alpha^2`` weights restore it however close the points are): from
behind the base, the tip's motion in depth moves its pixel by a few pixels
per radian, and over a 40-degree prior the curvature of that motion
swamped it, leaving a tip-only update 2-5 degrees off.

Gate, in joint space. Each observation is turned into the joint angles it
implies (`arm_view.ArmView`: the elbow gives joint 1; elbow and tip give
joint 2; a tip alone gives both, the solution nearer the prior) and judged
against the prior: ``d = |wrap(q_obs - q-)| / sqrt(P-_jj)`` in sigmas of what
the motion model lets the joint do in that time. Beyond ``gate`` sigmas, and
further than ``jump`` degrees (30 by default: the paper's rig jumps up to ~15
degrees between frames, and a constant-rate prediction of an arm that stops
or reverses is off by up to twice that, however short the interval), the
observation is refused (``jump-too-large``), and beyond the manifest's
``[arm] joint_limits_deg`` always (``outside-joint-limits``); the prior is
kept inside the limits too. A distractor on the right circle (the geometric
association cannot tell) is refused when it would make the arm jump further
than it can; a pixel-space gate would instead refuse a marker a millimetre
off the circle through a rough calibration.

Coasting and loss, per joint: joint 1 is constrained by the elbow or the
tip, joint 2 by the tip. A joint not constrained for more than ``max_coast``
frames is lost (joint 1 lost loses both); the next observation starts it
again from the angles it implies, without a gate.

Per-marker `TrackState` s are what every tracker gives: ``uv = h(x)`` for
each marker, ``cov`` its pixel covariance by the unscented transform of
``P`` (the pipeline sizes its search windows with the prior's). The joint
estimate and its covariance are `joint_estimate` (a `JointEstimate`), with
the prior's 2-sigma region of each marker mapped through the lens.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter, unscented_transform

from ..detectors.base import MarkerObservation
from ..geometry.kinematics import wrap_angle
from .arm_view import ArmView
from .base import (
    COASTED_OUT,
    JUMP_TOO_LARGE,
    LOST,
    MEASURED,
    PREDICTED,
    JointEstimate,
    Tracker,
    TrackerContext,
    TrackState,
)
from .filtered import NO_OBSERVATION, FrameClock, _check_observation

OUTSIDE_JOINT_LIMITS = "outside-joint-limits"
WAITING_FOR_ELBOW = "waiting-for-elbow"

Q_DEG = 50.0        # joint acceleration spectral density, deg^2/s^3: sigma 11.5 deg over 2 s
R_PX = 0.25         # pixel variance of a marker centre (sigma 0.5 px)
GATE = 5.0          # sigmas
JUMP_DEG = 30.0     # a move this small is never refused by the gate
V0_DEG_S = 20.0     # sigma of an unknown joint rate, deg/s
SIGMA0_DEG = 1.0    # sigma of a joint started from one observation
ALPHA = 0.01        # Merwe sigma-point spread, in prior sigmas (times 2): see "Sigma points"
_LOST_SIGMA = np.pi / 2   # a lost joint's variance is held here (it is not observed)


def _wrap_x(x):
    x = np.array(x, dtype=np.float64)
    x[:2] = wrap_angle(x[:2])
    return x


def _residual_x(a, b):
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    d[:2] = wrap_angle(d[:2])
    return d


def _state_add(x, dx):
    return _wrap_x(np.asarray(x, dtype=np.float64) + np.asarray(dx, dtype=np.float64))


def _x_mean(sigmas, Wm):
    """Weighted mean of sigma points, the angles averaged as offsets from the first point.

    The central weight of scaled sigma points is strongly negative (-99 at
    ``alpha = 0.1``), which defeats a circular mean of sines and cosines
    (its cosine sum changes sign once the points spread a few tenths of a
    radian); offsets wrapped about the central point are exact for any
    spread under pi.
    """
    ref = np.asarray(sigmas[0], dtype=np.float64)
    d = np.asarray(sigmas, dtype=np.float64) - ref
    d[:, :2] = wrap_angle(d[:, :2])
    return _wrap_x(ref + np.dot(Wm, d))


def cv_fx(x, dt):
    """Constant joint rates over `dt` seconds: ``[a + da dt, b + db dt, da, db]``."""
    x = np.asarray(x, dtype=np.float64)
    return _wrap_x(np.array([x[0] + x[2] * dt, x[1] + x[3] * dt, x[2], x[3]]))


class JointTracker(Tracker):
    """An unscented Kalman filter over the two joint angles and their rates, gated in joint space.

    Parameters
    ----------
    markers : sequence of str
        The tracked markers: the elbow and the tip (the base is the
        kinematic origin, not tracked).
    q : float
        Spectral density of the joints' white-noise acceleration, deg^2/s^3
        (default 50: a prior sigma of about 11.5 degrees over 2 s, 0.3 degree
        over 0.2 s). What the arm can do between two frames.
    r : float
        Pixel variance of a marker centre, px^2 (default 0.25).
    gate : float or None
        Joint-space gate in sigmas of the prior (default 5); None accepts
        every jump (joint limits still apply).
    jump : float
        Degrees a joint may always move between two frames, whatever the
        gate says (default 30; 0: the gate alone).
    max_coast : int
        Frames a joint is predicted without an observation before it is lost.
    v0 : float
        Sigma of a new joint's unknown rate, deg/s.
    """

    name = "joints"
    #: The pipeline refuses to build this tracker without a calibration.
    needs_calibration = True

    def __init__(self, markers: Sequence[str], *, q: float = Q_DEG, r: float = R_PX,
                 gate: float | None = GATE, max_coast: int = 3, v0: float = V0_DEG_S,
                 jump: float = JUMP_DEG, **options):
        super().__init__(markers, **options)
        for key, val in (("q", q), ("r", r), ("v0", v0)):
            if isinstance(val, bool) or not float(val) > 0:
                raise ValueError(f"{key} must be a positive number, got {val!r}")
        if gate is not None and (isinstance(gate, bool) or not float(gate) > 0):
            raise ValueError(f"gate must be a positive number of sigmas or None, got {gate!r}")
        if isinstance(max_coast, bool) or int(max_coast) != max_coast or max_coast < 0:
            raise ValueError(f"max_coast must be an integer >= 0, got {max_coast!r}")
        if isinstance(jump, bool) or not float(jump) >= 0:
            raise ValueError(f"jump must be a number of degrees >= 0, got {jump!r}")
        self.jump = float(np.radians(float(jump)))
        self.q = float(np.radians(np.sqrt(float(q))) ** 2)   # rad^2/s^3
        self.r = float(r)
        self.gate = None if gate is None else float(gate)
        self.max_coast = int(max_coast)
        self.v0 = float(np.radians(float(v0)))
        self.view: ArmView | None = None
        self.limits: np.ndarray | None = None
        self._names: dict[str, str] = {}
        self.reset()

    # -- set-up ---------------------------------------------------------------
    def bind(self, context: TrackerContext) -> None:
        """Take the calibration, the link lengths and the base from the pipeline."""
        roles = dict(context.roles)
        if context.base_mode == "detected" or roles.get("base") in self.markers:
            raise ValueError("the joints tracker turns the arm about a fixed base: use base=fixed "
                             "(the mean of the base's detections) or base=origin")
        want = {roles.get("elbow"), roles.get("tip")}
        if set(self.markers) != want:
            raise ValueError(f"the joints tracker follows the elbow and the tip "
                             f"({', '.join(sorted(n for n in want if n))}), got {', '.join(self.markers)}")
        self.view = ArmView(context)
        self.limits = None if context.joint_limits is None else np.asarray(context.joint_limits,
                                                                              dtype=np.float64)
        self._names = {"elbow": roles["elbow"], "tip": roles["tip"]}
        self.reset()

    def reset(self) -> None:
        self._clock = FrameClock()
        self._ukf: UnscentedKalmanFilter | None = None
        self._alive = [False, False]
        self._seen = [False, False]
        self._coast = [0, 0]
        self._t_state: float | None = None
        self._reason = {m: "" for m in self.markers}
        self._prior: dict[str, TrackState] = {}
        self._prior_x = np.full(4, np.nan)
        self._prior_P = np.full((4, 4), np.nan)
        self.joint_estimate: JointEstimate | None = None

    def _new_filter(self) -> UnscentedKalmanFilter:
        points = MerweScaledSigmaPoints(4, alpha=ALPHA, beta=2.0, kappa=0.0,
                                        subtract=_residual_x)
        ukf = UnscentedKalmanFilter(dim_x=4, dim_z=2, dt=1.0, hx=None, fx=cv_fx, points=points,
                                    x_mean_fn=_x_mean, residual_x=_residual_x,
                                    state_add=_state_add)
        return ukf

    def _need_view(self) -> ArmView:
        if self.view is None:
            raise RuntimeError("the joints tracker was not bound to a calibration: the pipeline "
                               "calls bind(context) before the first frame")
        return self.view

    # -- the frame protocol -------------------------------------------------
    def predict(self, t: float) -> dict[str, TrackState]:
        self._need_view()
        if self._clock.open and float(t) != self._clock.t:
            self.update({})
        if not self._clock.begin(t):
            return {k: _copy(s) for k, s in self._prior.items()}
        for j in (0, 1):
            if self._alive[j]:
                self._coast[j] += 1
                if self._coast[j] > self.max_coast:
                    self._lose(j)
        if not self._alive[1] and self._alive[0]:
            self._park_joint2()
        if self._alive[0]:
            ukf = self._ukf
            dt = float(self._clock.t - self._t_state)
            ukf.P = _sym(ukf.P)
            if dt > 0:
                ukf.Q = Q_continuous_white_noise(dim=2, dt=dt, spectral_density=self.q,
                                                 block_size=2, order_by_dim=False)
                ukf.predict(dt=dt)
            else:
                ukf.sigmas_f = ukf.points_fn.sigma_points(ukf.x, ukf.P)
            self._t_state = float(self._clock.t)
            self._clip_to_limits()
            self._prior_x, self._prior_P = ukf.x.copy(), ukf.P.copy()
        else:
            self._prior_x, self._prior_P = np.full(4, np.nan), np.full((4, 4), np.nan)
        self._prior = self._states(self._prior_x, self._prior_P, PREDICTED)
        return {k: _copy(s) for k, s in self._prior.items()}

    def update(self, observations: Mapping[str, MarkerObservation]) -> dict[str, TrackState]:
        view = self._need_view()
        self._clock.end()
        names = self._names
        obs = {role: _check_observation(names[role], observations.get(names[role]))
               for role in ("elbow", "tip")}
        uv = {role: (np.asarray(o.uv, dtype=np.float64) if o.found else None)
              for role, o in obs.items()}
        for role, o in obs.items():
            if not o.found:
                self._reason[names[role]] = o.reason or NO_OBSERVATION
        accepted: dict[str, np.ndarray] = {}
        if not self._alive[0]:
            self._start(uv, accepted)
        else:
            self._gate_and_update(view, uv, accepted)
        measured = {role: role in accepted for role in ("elbow", "tip")}
        if measured["elbow"] or measured["tip"]:
            self._coast[0] = 0
        if measured["tip"]:
            self._coast[1] = 0
        for role in accepted:
            self._reason[names[role]] = ""
        x = self._ukf.x.copy() if self._alive[0] else np.full(4, np.nan)
        P = self._ukf.P.copy() if self._alive[0] else np.full((4, 4), np.nan)
        states = self._states(x, P, None, measured)
        self.joint_estimate = self._estimate(x, P, measured)
        return states

    # -- starting and losing joints ------------------------------------------
    def _start(self, uv, accepted) -> None:
        """No joint yet: joint 1 from the elbow, joint 2 too when the tip is seen with it."""
        view = self.view
        if uv["elbow"] is None:
            if uv["tip"] is not None:
                self._reason[self._names["tip"]] = (f"{WAITING_FOR_ELBOW}: a tip alone cannot "
                                                    "start the arm (two elbow positions fit it)")
            return
        a = view.joint1_from_elbow(uv["elbow"])
        if not self._within(0, a):
            self._reason[self._names["elbow"]] = self._limit_reason(0, a)
            return
        b = 0.0
        with_tip = uv["tip"] is not None
        if with_tip:
            b = view.joint2_from_pair(uv["elbow"], uv["tip"])
            if not self._within(1, b):
                self._reason[self._names["tip"]] = self._limit_reason(1, b)
                with_tip = False
                b = 0.0
        ukf = self._new_filter()
        s0 = np.radians(SIGMA0_DEG)
        ukf.x = np.array([a, b, 0.0, 0.0])
        ukf.P = np.diag([s0 ** 2, (s0 if with_tip else _LOST_SIGMA) ** 2, self.v0 ** 2,
                         self.v0 ** 2])
        self._ukf = ukf
        self._t_state = float(self._clock.t)
        self._alive = [True, with_tip]
        self._seen = [True, self._seen[1] or with_tip]
        self._coast = [0, 0]
        z_uv = {"elbow": uv["elbow"]}
        if with_tip:
            z_uv["tip"] = uv["tip"]
        self._iterated_update(z_uv, ukf.x.copy())
        accepted.update(z_uv)

    def _lose(self, j: int) -> None:
        if j == 0:
            self._alive = [False, False]
            self._ukf = None
        else:
            self._alive[1] = False

    def _park_joint2(self) -> None:
        """Hold a lost joint 2 at a fixed wide variance, uncorrelated (it is not observed)."""
        ukf = self._ukf
        for k in (1, 3):
            ukf.P[k, :] = 0.0
            ukf.P[:, k] = 0.0
        ukf.x[3] = 0.0
        ukf.P[1, 1] = _LOST_SIGMA ** 2
        ukf.P[3, 3] = self.v0 ** 2

    def _restart_joint2(self, b: float) -> None:
        """Joint 2 seen again (or first seen): start it from the angle it shows."""
        ukf = self._ukf
        for k in (1, 3):
            ukf.P[k, :] = 0.0
            ukf.P[:, k] = 0.0
        ukf.x[1], ukf.x[3] = wrap_angle(b), 0.0
        ukf.P[1, 1] = np.radians(SIGMA0_DEG) ** 2
        ukf.P[3, 3] = self.v0 ** 2
        ukf.sigmas_f = ukf.points_fn.sigma_points(ukf.x, ukf.P)
        self._alive[1] = True
        self._seen[1] = True
        self._coast[1] = 0

    # -- gate and update -----------------------------------------------------
    def _gate_and_update(self, view: ArmView, uv, accepted) -> None:
        ukf = self._ukf
        xp, Pp = ukf.x.copy(), ukf.P.copy()
        names = self._names
        x0 = xp.copy()
        # Elbow: joint 1.
        if uv["elbow"] is not None:
            a = view.joint1_from_elbow(uv["elbow"])
            why = self._judge(0, a, xp, Pp)
            if why:
                self._reason[names["elbow"]] = why
            else:
                accepted["elbow"] = uv["elbow"]
                x0[0] = a
        # Tip: joint 2 (and joint 1 when the elbow is not seen).
        if uv["tip"] is not None:
            if not self._alive[1]:
                if "elbow" in accepted:
                    b = view.joint2_from_pair(uv["elbow"], uv["tip"])
                else:
                    e_pred = view.pixels(xp[:2], ("elbow",))[0]
                    b = view.joint2_from_pair(e_pred, uv["tip"]) if np.isfinite(e_pred).all() else np.nan
                if np.isfinite(b) and self._within(1, b):
                    self._restart_joint2(b)
                    xp, Pp = ukf.x.copy(), ukf.P.copy()
                    x0[1], x0[3] = xp[1], xp[3]
                    accepted["tip"] = uv["tip"]
                else:
                    self._reason[names["tip"]] = (self._limit_reason(1, b) if np.isfinite(b)
                                                  else "rejected-geometry: no joint 2 puts the tip there")
            elif "elbow" in accepted:
                b = view.joint2_from_pair(uv["elbow"], uv["tip"])
                why = self._judge(1, b, xp, Pp)
                if why:
                    self._reason[names["tip"]] = why
                else:
                    accepted["tip"] = uv["tip"]
                    x0[1] = b
            else:
                qt = view.joints_from_tip(uv["tip"], xp[:2])
                if qt is None:
                    self._reason[names["tip"]] = ("rejected-geometry: the tip lies beyond the "
                                                  "arm's reach")
                else:
                    why = self._judge(0, qt[0], xp, Pp) or self._judge(1, qt[1], xp, Pp)
                    if why:
                        self._reason[names["tip"]] = why
                    else:
                        accepted["tip"] = uv["tip"]
                        x0[:2] = qt
        if accepted:
            self._iterated_update(accepted, x0)
        else:
            ukf.x_post, ukf.P_post = ukf.x.copy(), ukf.P.copy()

    def _judge(self, j: int, value: float, xp, Pp) -> str:
        """Why joint `j` may not take `value` (empty when it may)."""
        if not self._within(j, value):
            return self._limit_reason(j, value)
        if self.gate is None:
            return ""
        move = abs(wrap_angle(value - xp[j]))
        d = move / np.sqrt(max(Pp[j, j], 1e-18))
        if d > self.gate and move > self.jump:
            return (f"{JUMP_TOO_LARGE}: joint {j + 1} would move {np.degrees(wrap_angle(value - xp[j])):+.1f}"
                    f" deg, {d:.1f} sigma > gate {self.gate:g} (and more than {np.degrees(self.jump):g})")
        return ""

    def _iterated_update(self, z_uv: dict, x0) -> None:
        """Iterated UKF update with the markers in `z_uv` (see the module docstring)."""
        view = self.view
        ukf = self._ukf
        roles = tuple(r for r in ("elbow", "tip") if r in z_uv)
        z = np.concatenate([z_uv[r] for r in roles])
        R = self.r * np.eye(2 * len(roles))

        def hx(x):
            return view.pixels(x[:2], roles).ravel()

        xp, Pp = ukf.x.copy(), _sym(ukf.P)
        xi = _wrap_x(x0)
        for _ in range(6):
            ukf.x, ukf.P = xi.copy(), Pp.copy()
            ukf.sigmas_f = ukf.points_fn.sigma_points(xi, Pp)
            if not np.isfinite(hx(xi)).all():
                xi = xp.copy()   # the iterate left the lens's reach: linearise at the prior
                ukf.x = xi.copy()
                ukf.sigmas_f = ukf.points_fn.sigma_points(xi, Pp)
            h_i = hx(xi)

            def ut(sigmas, Wm, Wc, noise_cov, mean_fn=None, residual_fn=None, h_i=h_i):
                # Moments about the iterate's own prediction h(x_i), not the UT mean: the
                # scaled UT's weights (1 / alpha^2) restore the curvature of h over the
                # whole prior however close the points, which for a prior of tens of
                # degrees buries the measurement ("Sigma points" above).
                d = sigmas - h_i
                return h_i, (d.T * Wc) @ d + noise_cov

            ukf.update(z, R=R, hx=hx, UT=ut)
            P_post = _sym(ukf.P)
            x_next = _state_add(ukf.x, -P_post @ np.linalg.solve(Pp, _residual_x(xi, xp)))
            step = np.abs(_residual_x(x_next, xi)).max()
            xi = x_next
            if step < 1e-9:
                break
        ukf.x, ukf.P = xi, P_post
        ukf.x_post, ukf.P_post = xi.copy(), P_post.copy()

    # -- limits ----------------------------------------------------------------
    def _within(self, j: int, value: float) -> bool:
        if self.limits is None:
            return True
        lo, hi = self.limits[j]
        return bool(lo - 1e-9 <= value <= hi + 1e-9)

    def _limit_reason(self, j: int, value: float) -> str:
        lo, hi = np.degrees(self.limits[j])
        return (f"{OUTSIDE_JOINT_LIMITS}: joint {j + 1} would be at {np.degrees(value):.1f} deg, "
                f"limits [{lo:g}, {hi:g}]")

    def _clip_to_limits(self) -> None:
        """Keep the prior inside the joint limits: a joint predicted beyond one stops there."""
        if self.limits is None:
            return
        ukf = self._ukf
        for j in (0, 1):
            lo, hi = self.limits[j]
            if not lo <= ukf.x[j] <= hi:
                ukf.x[j] = np.clip(ukf.x[j], lo, hi)
                ukf.x[j + 2] = 0.0
        ukf.sigmas_f = ukf.points_fn.sigma_points(ukf.x, ukf.P)

    # -- what is reported ------------------------------------------------------
    def _marker_pixel(self, role: str, x, P):
        """Pixel and pixel covariance of a marker by the unscented transform of ``(x, P)``."""
        view = self.view
        uv = view.pixels(x[:2], (role,))[0]
        if not np.isfinite(uv).all():
            return uv, np.full((2, 2), np.nan)
        pts = self._ukf.points_fn if self._ukf is not None else None
        if pts is None:
            return uv, np.full((2, 2), np.nan)
        sig = pts.sigma_points(x, _sym(P))
        hs = np.array([view.pixels(s[:2], (role,))[0] for s in sig])
        if not np.isfinite(hs).all():
            return uv, np.full((2, 2), np.nan)
        _, cov = unscented_transform(hs, pts.Wm, pts.Wc)
        return uv, _sym(cov)

    def _states(self, x, P, status, measured=None) -> dict[str, TrackState]:
        out = {}
        for role in ("elbow", "tip"):
            name = self._names[role]
            j = 0 if role == "elbow" else 1
            alive = self._alive[0] and (role == "elbow" or self._alive[1])
            if not alive:
                reason = self._reason[name]
                if self._seen[j] and not reason.startswith(COASTED_OUT):
                    reason = f"{COASTED_OUT}: {reason}" if reason else COASTED_OUT
                out[name] = TrackState(name, LOST, reason=reason or NO_OBSERVATION,
                                       coasted=self._coast[j] if self._seen[j] else 0)
                continue
            uv, cov = self._marker_pixel(role, x, P)
            st = status if status is not None else (MEASURED if measured[role] else PREDICTED)
            k = self._coast[0] if role == "elbow" else self._coast[1]
            out[name] = TrackState(name, st, uv=uv, cov=cov,
                                   reason="" if st == MEASURED else self._reason[name],
                                   coasted=0 if st == MEASURED else k)
        return out

    def _estimate(self, x, P, measured) -> JointEstimate | None:
        if not self._alive[0]:
            return None
        q = np.array([x[0], x[1] if self._alive[1] else np.nan])
        cov = P[:2, :2].copy()
        if not self._alive[1]:
            cov[1, :] = cov[:, 1] = np.nan
        status = (MEASURED if measured["elbow"] or measured["tip"] else PREDICTED,
                  (MEASURED if measured["tip"] else PREDICTED) if self._alive[1] else LOST)
        outlines = {}
        if np.isfinite(self._prior_x).all():
            for role in ("elbow", "tip"):
                if role == "tip" and not self._alive[1]:
                    continue
                o = self.view.outline(self._prior_x[:2], self._prior_P[:2, :2], role)
                if o is not None:
                    outlines[self._names[role]] = o
        pq = self._prior_x[:2].copy()
        pc = self._prior_P[:2, :2].copy()
        return JointEstimate(q=q, cov=cov, rate=np.array([x[2], x[3] if self._alive[1] else np.nan]),
                             status=status, prior_q=pq, prior_cov=pc, outlines=outlines)


def _sym(P):
    """``P`` made symmetric positive definite (eigenvalues at least 1e-14 rad^2).

    ``P- - K S K'`` loses definiteness to rounding when the measurement is a
    thousand times sharper than the prior; filterpy's Cholesky then fails.
    """
    P = np.asarray(P, dtype=np.float64)
    P = 0.5 * (P + P.T)
    vals, vecs = np.linalg.eigh(P)
    floor = max(1e-14, 1e-12 * float(vals.max()))
    if vals.min() >= floor:
        return P
    return (vecs * np.maximum(vals, floor)) @ vecs.T


def _copy(s: TrackState) -> TrackState:
    return TrackState(s.marker, s.status, s.uv.copy(), s.cov.copy(), s.reason, s.coasted)
