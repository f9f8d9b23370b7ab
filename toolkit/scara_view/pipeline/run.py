"""`Pipeline`: detector -> association -> tracker -> plane -> joint angles, one frame at a time.

Per frame::

    prior  = tracker.predict(t)                 # where each marker should be
    hints  = windows around prior.uv            # search only there once locked
    obs    = detector.detect(frame, hints)      # candidates per marker
    obs   += detector.detect(frame, None, lost) # whole-frame search to re-acquire
    obs    = associate(obs)                     # base fixed, |elbow-base| = L1, |tip-elbow| = L2
    post   = tracker.update(obs)
    angles = joint_angles(plane(camera^-1(post.uv)))
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .. import plugins
from ..detectors.base import (
    FRAME_UNREADABLE,
    MERGED,
    NO_CALIBRATION,
    OUTSIDE_VIEW,
    KnownBlob,
    MarkerObservation,
    SearchHint,
)
from ..detectors.sizes import (
    RADII_ROUGH,
    ExpectedRadii,
    SizeScale,
    drop_misfits,
    marker_sizes,
    radius_bounds,
)
from ..geometry.camera import CameraModel
from ..geometry.kinematics import JOINT_ROLES, forward_kinematics, inverse_kinematics, joint_angles
from ..geometry.plane import PlaneHomography
from ..geometry.uncertainty import joint_covariance
from ..session.frames import Frame
from ..session.manifest import Manifest
from ..trackers.base import LOST, MEASURED, PREDICTED, TrackerContext
from .association import (
    REJECTED_GEOMETRY,
    Constraint,
    best_pair,
    candidate_costs,
    candidates_world,
    choose,
)
from .distractors import DistractorMemory
from .estimate import (
    MAX_PREDICTED_SD_DEG,
    NONE,
    FrameEstimate,
    MarkerEstimate,
    combined_status,
)
from .spec import PipelineSpec

#: In a marker's reason: several candidates fit the arm at acquisition (`_unambiguous`).
AMBIGUOUS = "ambiguous"
#: `_unambiguous`: a marker's scatter about its circle, as a share of the geometric tolerance,
#: and the odds by which the best candidate must beat the next to be taken at acquisition.
AMBIGUITY_SD = 1.0 / 6.0
AMBIGUITY_ODDS = 99.0

# Detections of the base needed before `base="fixed"` stops looking for it.
BASE_LOCK_FRAMES = 5


def check_numeric_options(cls, opts: dict, what: str) -> None:
    """Turn away a word where a plugin's constructor takes a number (``min_area=abc``).

    A parameter counts as numeric when its default is a number or its
    annotation names only ``int`` / ``float`` (and ``None``).
    """
    import inspect

    try:
        params = inspect.signature(cls.__init__).parameters
    except (TypeError, ValueError):
        return
    for name, value in opts.items():
        p = params.get(name)
        if p is None or value is None or isinstance(value, (int, float)) and not isinstance(value, bool):
            continue
        ann = p.annotation if isinstance(p.annotation, str) else getattr(p.annotation, "__name__", "")
        kinds = {k.strip() for k in str(ann).split("|")} - {"None", ""}
        numeric_default = isinstance(p.default, (int, float)) and not isinstance(p.default, bool)
        if (kinds and kinds <= {"int", "float"}) or (not kinds and numeric_default):
            raise ValueError(f"option {name}={value!r} must be a number")


def _chosen_radius(o: MarkerObservation) -> float:
    """The radius (px) of the candidate an observation's ``uv`` is (``candidate_radii``).

    The association moves ``uv`` to the candidate it chooses but leaves ``radius_px``
    the detector's best candidate's, which may be a merged blob twice the marker's size.
    """
    radii = o.extra.get("candidate_radii")
    cands = np.asarray(o.candidates, dtype=np.float64).reshape(-1, 2)
    if radii is None or len(radii) != len(cands) or not len(cands):
        return float(o.radius_px)
    d = np.hypot(*(cands - np.asarray(o.uv, dtype=np.float64)).T)
    i = int(np.argmin(d))
    return float(radii[i]) if d[i] < 1e-6 else float("nan")


def _motion(state, since) -> tuple[np.ndarray | None, float]:
    """``(motion_px, motion_sd_px)`` of a `SearchHint`: the tracker's velocity times the time
    since the last frame, and the largest standard deviation of that; ``(None, nan)`` when the
    tracker has no velocity."""
    v = np.asarray(getattr(state, "velocity", np.full(2, np.nan)), dtype=np.float64)
    if since is None or not since > 0 or not np.all(np.isfinite(v)):
        return None, float("nan")
    sd = _sigma(getattr(state, "velocity_cov", np.full((2, 2), np.nan)))
    return v * since, (sd * since if np.isfinite(sd) else float("nan"))


def _sigma(cov) -> float:
    cov = np.asarray(cov, dtype=np.float64)
    if not np.isfinite(cov).all():
        return np.inf
    return float(np.sqrt(max(np.linalg.eigvalsh(cov).max(), 0.0)))


def _drop_worthless(est: FrameEstimate) -> FrameEstimate:
    """A predicted angle whose standard deviation exceeds `MAX_PREDICTED_SD_DEG` is left
    empty (NaN), with the tip it would place: a number there would read as data."""
    limit = np.radians(MAX_PREDICTED_SD_DEG)
    for k, st in enumerate(est.joint_status):
        if st == PREDICTED and not est.joint_sd[k] <= limit:
            if k == 0:
                est.joint1 = float("nan")
            else:
                est.joint2 = float("nan")
            est.tip_world = np.full(2, np.nan)
    return est


def _unambiguous(chosen: MarkerObservation, seen: MarkerObservation, world, constraint,
                 prior_uv, exclude) -> MarkerObservation:
    """`chosen`, unless it was acquired (no prediction) among candidates that fit the arm
    about equally well: then nothing yet tells the marker from, say, a tomato that happens to
    lie at the right distance, and none is measured ("ambiguous") until the arm moves or a
    prediction tells them apart.

    A candidate at distance r from the constraint's circle is the marker with likelihood
    exp(-r^2 / 2 sd^2) (sd = `AMBIGUITY_SD` of the tolerance), a distractor anywhere in the
    gate about equally likely; the best candidate is kept when it is at least
    `AMBIGUITY_ODDS` times likelier than every other:
    r_other^2 - r_best^2 >= 2 sd^2 ln(odds).
    """
    if not chosen.found or world is None or constraint is None or constraint.centre is None:
        return chosen
    if prior_uv is not None and np.all(np.isfinite(prior_uv)):
        return chosen
    cost, _ = candidate_costs(seen, world, constraint, exclude=exclude)
    fits = np.isfinite(cost)
    if fits.sum() < 2:
        return chosen
    r2 = np.sort((np.linalg.norm(world[fits] - constraint.centre[None, :], axis=1)
                  - constraint.radius) ** 2)
    sd = AMBIGUITY_SD * constraint.tol
    if r2[1] - r2[0] >= 2.0 * sd * sd * np.log(AMBIGUITY_ODDS):
        return chosen
    n = int(np.sum(r2 - r2[0] < 2.0 * sd * sd * np.log(AMBIGUITY_ODDS)))
    miss = MarkerObservation.miss(
        seen.marker, f"{REJECTED_GEOMETRY}: {AMBIGUOUS}: {n} candidates fit the arm about "
                     "equally well and nothing tells them apart yet (no track to follow)",
        **seen.extra)
    miss.candidates = np.asarray(seen.candidates, dtype=np.float64).reshape(-1, 2)
    miss.candidate_scores = np.asarray(seen.candidate_scores, dtype=np.float64)
    return miss


class _Evidence:
    """The candidates of one marker that evidence beyond the frame's geometry turns away."""

    def __init__(self, name: str, candidates: np.ndarray):
        self.name = name
        self.mask = np.zeros(len(candidates), dtype=bool)
        self.why: list[str] = [""] * len(candidates)

    def turn_away(self, i: int, why: str) -> None:
        if not self.mask[i]:
            self.mask[i], self.why[i] = True, why

    def explain(self, chosen: MarkerObservation, seen: MarkerObservation) -> MarkerObservation:
        """`chosen`, what `association.choose` made of the detector's `seen`; when it is a
        miss and the evidence turned candidates away, its reason says why (and it keeps
        every candidate seen, for the viewer)."""
        if chosen.found or not self.mask.any():
            return chosen
        counts: dict[str, int] = {}
        for w, m in zip(self.why, self.mask, strict=True):
            if m:
                counts[w] = counts.get(w, 0) + 1
        told = "; ".join(f"{n} {w}" if n > 1 else w for w, n in counts.items())
        if chosen.reason_code == REJECTED_GEOMETRY and "none at the right distance" in chosen.reason:
            reason = f"{chosen.reason}; turned away: {told}"
        else:
            reason = f"{REJECTED_GEOMETRY}: {int(self.mask.sum())} candidate(s) turned away: {told}"
        miss = MarkerObservation.miss(chosen.marker, reason, **chosen.extra)
        miss.candidates = np.asarray(seen.candidates, dtype=np.float64).reshape(-1, 2)
        miss.candidate_scores = np.asarray(seen.candidate_scores, dtype=np.float64)
        return miss


class Pipeline:
    """One detector + tracker pair over a session's frames.

    Parameters
    ----------
    spec : PipelineSpec
    manifest : Manifest
        The session's markers and link lengths.
    image_size : (int, int)
        ``(width, height)`` of the raw frames.
    camera : CameraModel, optional
    plane : PlaneHomography, optional
        Without both, pixels are tracked but no angles are computed.
    annotations : dict, optional
        ``annotations.csv`` contents, for the ``annotations`` detector.
    search_sigmas : float
        Half-size of a search window in prediction standard deviations.
    """

    def __init__(self, spec: PipelineSpec, manifest: Manifest, image_size, *,
                 camera: CameraModel | None = None, plane: PlaneHomography | None = None,
                 annotations=None, search_sigmas: float = 4.0, geometry_tol_mm: float | None = None):
        self.spec = spec
        self.manifest = manifest
        self.camera = camera
        self.plane = plane
        self.image_size = tuple(image_size)
        self.roles = {m.role: m.name for m in manifest.markers}
        self.L1, self.L2 = manifest.link_lengths_mm
        tol = geometry_tol_mm if geometry_tol_mm is not None else spec.tol_mm
        self.tol = tol if tol is not None else max(20.0, 0.06 * self.L1)
        self.search_sigmas = search_sigmas
        # Each marker's apparent size: the manifest's diameter_px, else the calibration's
        # geometry, else a wide range (detectors.sizes); a detector's own options still win.
        self.sizes = marker_sizes(manifest.markers, self.image_size, camera, plane,
                                  manifest.link_lengths_mm)
        self.markers = tuple(replace(m, diameter_px=self.sizes[m.name].pair)
                             for m in manifest.markers)
        self._spec = {m.name: m for m in self.markers}
        det_cls = plugins.load("detector", spec.detector)
        det_opts = dict(spec.detector_options)
        if getattr(det_cls, "uses_annotations", False):
            det_opts.setdefault("annotations", annotations)
        try:
            check_numeric_options(det_cls, det_opts, f"detector {spec.detector!r}")
            self.detector = det_cls(self.markers, self.image_size, camera, **det_opts)
        except (TypeError, ValueError) as e:
            raise ValueError(f"pipeline {spec.name!r}: detector {spec.detector!r}: {e}") from None
        trk_cls = plugins.load("tracker", spec.tracker)
        self.tracked = [self.roles["elbow"], self.roles["tip"]]
        if spec.base == "detected":
            self.tracked.insert(0, self.roles["base"])
        if getattr(trk_cls, "needs_calibration", False) and not (camera is not None
                                                                  and plane is not None):
            raise ValueError(f"pipeline {spec.name!r}: tracker {spec.tracker!r} needs a calibration "
                             "(calibration/camera.yaml and plane.yaml; run scara-view calibrate)")
        try:
            check_numeric_options(trk_cls, spec.tracker_options, f"tracker {spec.tracker!r}")
            self.tracker = trk_cls(self.tracked, **spec.tracker_options)
            # Trackers that need the rig (a joint-space model) say so with bind().
            bind = getattr(self.tracker, "bind", None)
            if callable(bind):
                bind(self.tracker_context())
        except (TypeError, ValueError) as e:
            raise ValueError(f"pipeline {spec.name!r}: tracker {spec.tracker!r}: {e}") from None
        self._base_sum = np.zeros(2)  # world mm when calibrated, else pixels
        self._base_n = 0
        self._base_radius: list[float] = []  # the base's apparent radius (px), per detection
        self._last_status: dict[str, str] = {}
        # Evidence beyond one frame's geometry (`_evidence`): the still blobs of each marker's
        # colour seen while the chain was measured elsewhere, and which tracks began in (or
        # passed through) a frame whose whole chain closed.
        self._memory = DistractorMemory({m.name: 0.25 * (self.sizes[m.name].lo + self.sizes[m.name].hi)
                                         for m in manifest.markers})
        self._verified = {m: False for m in self.tracked}
        # Each marker's measured size over the calibration's, from frames whose chain closed:
        # what a size is judged against (`sizes.drop_misfits`, `SearchHint.marker_radius_px`).
        self._size_scale = {m.name: SizeScale() for m in manifest.markers}
        self._expected = ExpectedRadii(self.camera, self.plane)  # the calibration's, kept
        # The sizes a marker may have anywhere, for a detector's search without a window.
        self.detector.marker_radii = self._marker_radii
        self._elbow_suspect = False
        self._frame_index = -1
        self._prev_t: float | None = None  # the last frame's time: what a smear may span
        # Search windows are at least a few marker sizes and at most half the frame.
        w, h = self.image_size
        self._min_radius = 0.03 * max(w, h)
        self._window_radius = 0.08 * max(w, h)

    def tracker_context(self) -> TrackerContext:
        """What a tracker that asks (``bind``) is told about the rig."""
        return TrackerContext(camera=self.camera, plane=self.plane,
                              link_lengths_mm=(self.L1, self.L2), roles=dict(self.roles),
                              joint_limits=self.manifest.joint_limits,
                              base_world=self._base_world, image_size=self.image_size,
                              base_mode=self.spec.base)

    # -- base ---------------------------------------------------------------
    @property
    def _calibrated(self) -> bool:
        return self.camera is not None and self.plane is not None

    def _base_world(self) -> np.ndarray:
        """The base in the world: the mean of its detections, or the origin before any."""
        if self.spec.base == "origin" or self._base_n == 0 or not self._calibrated:
            return np.zeros(2)
        return self._base_sum / self._base_n

    def _base_pixel(self):
        """The base's pixel: from the world position when calibrated, else the mean detection."""
        if self._calibrated:
            return self.plane.world_to_pixel(self.camera, self._base_world())
        return self._base_sum / self._base_n if self._base_n else None

    # -- one frame ----------------------------------------------------------
    def step(self, frame: Frame) -> FrameEstimate:
        """Process one frame; return the pipeline's estimate for it."""
        names = self.roles
        prior = self.tracker.predict(frame.t)
        base_name = names["base"]
        need_base = self.spec.base == "detected" or (
            self.spec.base == "fixed" and self._base_n < BASE_LOCK_FRAMES
        )
        if not frame.ok:
            obs = {m: MarkerObservation.miss(m, f"{FRAME_UNREADABLE}: {frame.error}")
                   for m in self.tracked}
            post = self.tracker.update(obs)
            return self._finish(frame, prior, obs, post, events=[f"frame skipped: {frame.error}"])

        # Once locked, search a window around the prediction: its radius follows the
        # prediction's spread but stays small, since a coasting constant-velocity
        # prediction is within tens of pixels on smooth motion. What is not found
        # there (or is turned away by the geometry) is searched over the whole frame.
        hints = {}
        since = None if self._prev_t is None else float(frame.t) - self._prev_t
        self._prev_t = float(frame.t)
        for m in self.tracked:
            p = prior.get(m)
            if p is not None and p.status != LOST and np.all(np.isfinite(p.uv)):
                r = self._search_radius(_sigma(p.cov))
                hints[m] = SearchHint(np.asarray(p.uv, dtype=np.float64), float(r),
                                      self._marker_radius(m, p.uv), *_motion(p, since))
        wanted = list(self.tracked)
        if need_base and base_name not in wanted:
            wanted.insert(0, base_name)
            bp = self._base_pixel()
            if bp is not None and np.all(np.isfinite(bp)):
                hints[base_name] = SearchHint(np.asarray(bp), self._window_radius)
        self._frame_index = frame.index
        raw = self.detector.detect(frame, hints, wanted)
        whole = {m for m in wanted if m not in hints}  # searched over the whole frame
        obs = self._associate(dict(raw), prior)
        # A marker the window did not give (or whose candidates the geometry turned away)
        # is searched over the whole frame. Twice at most: a tip that passed against the
        # base's annulus may fail once the elbow, found by the first retry, places it.
        searched: set[str] = set()
        # A marker the window saw merged with something of its colour keeps that reason when
        # the whole frame gives nothing better.
        merged = {m: obs[m] for m in wanted if obs[m].reason_code == MERGED}
        for _ in range(2):
            retry = [m for m in wanted if m in hints and m not in searched and not obs[m].found]
            if not retry:
                break
            searched.update(retry)
            whole.update(retry)
            known = self._known_blobs(need_base)
            again = (self.detector.detect(frame, None, retry, known=known) if known
                     else self.detector.detect(frame, None, retry))
            for m in retry:
                if again[m].found or again[m].candidates.size:
                    raw[m] = again[m]
                elif self.camera is not None and not self.camera.in_view(hints[m].uv)[0]:
                    raw[m] = MarkerObservation.miss(
                        m, f"{OUTSIDE_VIEW}: predicted at ({hints[m].uv[0]:.0f}, "
                           f"{hints[m].uv[1]:.0f}), outside the image", **again[m].extra)
                else:
                    raw[m] = again[m]
            obs = self._associate(dict(raw), prior)
        elbow_name, tip_name = names["elbow"], names["tip"]
        if (self._elbow_suspect and elbow_name in hints and elbow_name not in searched
                and tip_name in wanted):
            # The tip fits the arm's reach but not link 2 from the elbow the window gave: that
            # elbow may be a leaf on its circle while the real one lies outside the window.
            # Both are searched over the whole frame and chosen together.
            again = self.detector.detect(frame, None, [elbow_name, tip_name])
            for m in (elbow_name, tip_name):
                if again[m].found or again[m].candidates.size:
                    raw[m] = again[m]
                whole.add(m)
            obs = self._associate(dict(raw), prior)
        obs.update({m: o for m, o in merged.items() if not obs[m].found})
        # The base's detection counts before the tracker's update: a tracker that turns
        # the arm about the base (joints) uses this frame's base too.
        if need_base and base_name not in self.tracked:
            b = obs[base_name]
            if b.found:
                self._base_sum += (self.plane.pixel_to_world(self.camera, b.uv)
                                   if self._calibrated else b.uv)
                self._base_n += 1
                if np.isfinite(b.radius_px):
                    self._base_radius.append(float(b.radius_px))
        for m in self.tracked:
            p = prior.get(m)
            if (not obs[m].found and not obs[m].candidates.size and p is not None
                    and p.status != LOST and not np.all(np.isfinite(p.uv))):
                # A model-based prior (joints) that the lens cannot image: the marker is
                # predicted beyond the camera's view, which says more than "no colour".
                obs[m] = MarkerObservation.miss(
                    m, f"{OUTSIDE_VIEW}: predicted beyond the lens's reach", **obs[m].extra)
        post = self.tracker.update({m: obs[m] for m in self.tracked})
        for m in whole:
            self._memory.view(m, raw[m].candidates, frame.index)
        self._learn(frame, obs, post)
        return self._finish(frame, prior, obs, post)

    def _learn(self, frame: Frame, obs, post) -> None:
        """What this frame teaches beyond itself: a track is confirmed once its marker is
        measured in a frame whose whole chain closed (the elbow on its circle around the base,
        the tip on its circle around the elbow), and in such a frame every other candidate
        of a marker's colour is something else (`distractors.DistractorMemory`)."""
        for m in self.tracked:
            if post[m].status == LOST:
                self._verified[m] = False
        if not self._calibrated:
            return
        chain = [self.roles["elbow"], self.roles["tip"]]
        if all(post[m].status == MEASURED and obs[m].found for m in chain):
            for m in chain:
                self._verified[m] = True
                if not obs[m].extra.get(RADII_ROUGH, False):
                    self._size_scale[m].add(_chosen_radius(obs[m]), self._spec[m], obs[m].uv,
                                            expected=self._expected)
                self._memory.learn(m, obs[m].candidates, obs[m].uv, frame.index,
                                   obs[m].radius_px)

    def _marker_radius(self, m: str, uv) -> float | None:
        """The marker's apparent radius (px) at `uv`: the calibration's times its measured scale,
        or None until that scale is known (a wrong diameter_mm or plane would otherwise make
        the marker itself look merged or too large)."""
        scale = self._size_scale[m].value
        exp = self._expected(self._spec[m], uv)
        return None if scale is None or exp is None else exp * scale

    def _marker_radii(self, m: str, uv) -> tuple[float, float] | None:
        """The radii (px) marker `m` may have at `uv` (`sizes.radius_bounds`): what
        `_associate` keeps of a candidate there; None without a calibration."""
        exp = self._expected(self._spec[m], uv)
        if exp is None:
            return None
        lo, hi = radius_bounds(exp, self._size_scale[m].value)
        return float(lo), float(hi)

    def _known_blobs(self, need_base: bool) -> list[KnownBlob]:
        """The locked base's blob, for a whole-frame search that need not measure it again.

        Only for a fixed base that is no longer searched, with a calibration (its
        pixel comes from its world position) and a detector that takes ``known``:
        the elbow's association turns away any candidate this close to the base.
        """
        if (need_base or self.spec.base != "fixed" or not self._calibrated
                or not getattr(self.detector, "takes_known", False) or not self._base_radius):
            return []
        uv = np.asarray(self._base_pixel(), dtype=np.float64)
        if not np.all(np.isfinite(uv)):
            return []
        return [KnownBlob(self.roles["base"], uv, float(np.median(self._base_radius)))]

    def _associate(self, obs, prior):
        names = self.roles
        base_name, elbow_name, tip_name = names["base"], names["elbow"], names["tip"]
        cam, plane = self.camera, self.plane
        # A candidate of another size than the marker's where it lies is not the marker.
        for m in (elbow_name, tip_name):
            obs[m] = drop_misfits(obs[m], self._spec[m], cam, plane, self._size_scale[m].value,
                                  expected=self._expected)

        def pr(m):
            p = prior.get(m)
            if p is None or p.status == LOST:
                return None, np.inf
            return p.uv, max(_sigma(p.cov), self._min_radius)

        B = self._base_world()
        self._elbow_suspect = False
        # Base: must sit where the base is (the world origin, or its running mean).
        taken = {}
        if base_name in obs:
            o = obs[base_name]
            wb = candidates_world(cam, plane, o)
            tol_b = max(self.tol, 0.1 * self.L1) if self._base_n == 0 else self.tol
            uv, s = pr(base_name)
            obs[base_name] = choose(o, wb, Constraint(B, 0.0, tol_b), uv, s)
            if obs[base_name].found:
                taken[base_name] = obs[base_name].uv
                # The elbow's circle is centred on this detection when the base is tracked,
                # and on the first one ever (base=fixed has no mean yet: the calibration's
                # origin may be tens of mm off the base).
                if wb is not None and (self.spec.base == "detected" or self._base_n == 0):
                    B = plane.pixel_to_world(cam, obs[base_name].uv)
        # Elbow: on the circle of radius L1 around the base; not the base's blob; not a
        # still blob seen while the elbow was elsewhere; within the joint limits.
        o = obs[elbow_name]
        we = candidates_world(cam, plane, o)
        excl = self._exclude(o, taken.values())
        ev_e = None
        if we is not None:
            # The base's own blob is green too; the elbow is never near the base.
            near_base = np.linalg.norm(we - B[None, :], axis=1) < max(self.tol, 0.25 * self.L1)
            excl = near_base if excl is None else (excl | near_base)
            ev_e = self._evidence(elbow_name, o, we - B[None, :], None)
            excl = excl | ev_e.mask
        uv, s = pr(elbow_name)
        c_elbow = Constraint(B, self.L1, self.tol)
        to = obs[tip_name]
        wt = candidates_world(cam, plane, to)
        if we is not None and len(we) > 1:
            # Elbow and tip together: of the elbow candidates on their circle, the one whose
            # tip is where link 2 puts it wins (a leaf on the elbow's circle has no tip).
            cost, _ = candidate_costs(o, we, c_elbow, uv, s, excl)
            if np.isfinite(cost).sum() > 1:
                tuv, ts = pr(tip_name)
                tip_excl = None if wt is None else self._evidence(tip_name, to, None, None).mask
                i = best_pair(cost, we, to, wt, self.L2, self.tol, tuv, ts, tip_excl)
                if i is not None:
                    excl = np.arange(len(we)) != i
        chosen = _unambiguous(choose(o, we, c_elbow, uv, s, excl), o, we, c_elbow, uv, excl)
        obs[elbow_name] = ev_e.explain(chosen, o) if ev_e is not None else chosen
        E = None
        if obs[elbow_name].found and cam is not None and plane is not None:
            E = plane.pixel_to_world(cam, obs[elbow_name].uv)
        # Tip: on the circle of radius L2 around the elbow; without an elbow, within the
        # arm's reach, and only as the continuation of a track that the chain confirmed.
        o = to
        uv, s = pr(tip_name)
        # Without an elbow, the tip lies within an annulus around the base.
        reach = Constraint(B, 0.5 * (self.L1 + self.L2 + abs(self.L1 - self.L2)),
                           0.5 * (self.L1 + self.L2 - abs(self.L1 - self.L2)) + self.tol)
        c = Constraint(E, self.L2, self.tol) if E is not None else reach
        ev_t = None if wt is None else self._evidence(tip_name, o, wt - B[None, :],
                                                       None if E is None else E - B)
        tip_excl = None if ev_t is None else ev_t.mask
        tip = _unambiguous(choose(o, wt, c, uv, s, tip_excl), o, wt, c, uv, tip_excl)
        if ev_t is not None:
            tip = ev_t.explain(tip, o)
        if (E is not None and not tip.found and tip.reason_code == REJECTED_GEOMETRY
                and AMBIGUOUS not in tip.reason):
            k = int(np.isfinite(candidate_costs(
                tip, wt, reach, exclude=None if ev_t is None else ev_t.mask)[0]).sum())
            if k:
                # A tip where the arm can reach, but not L2 from this elbow: the elbow may be the
                # one that is wrong (a leaf on its circle), so say so instead of blaming the tip.
                self._elbow_suspect = True
                tip = replace(tip, reason=f"{tip.reason}; {k} within the arm's reach: the "
                                          f"{elbow_name} may be on something else")
                obs[elbow_name] = self._elbow_jump(obs[elbow_name], tip, pr)
        obs[tip_name] = tip
        return obs

    def _search_radius(self, sigma: float) -> float:
        """The radius (px) of the window a track with spread `sigma` is searched in."""
        return float(np.clip(self.search_sigmas * sigma, self._min_radius, self._window_radius))

    def _elbow_jump(self, elbow: MarkerObservation, tip: MarkerObservation, pr):
        """`elbow`, unless it jumped away from its track while the tip stayed on its own.

        Asked when the tip's candidates fit the arm's reach but not link 2 from `elbow`. If
        both tracks were measured in the last frame (the tip's confirmed by a closed chain),
        a tip candidate continues its track (within its search window about the
        prediction) and the elbow lies outside its own window, the elbow is the one that moved: a
        leaf on its circle, taken because the real elbow was turned away (a frame's
        whole-frame search finds only what the detector accepts). It is then not measured.
        """
        names = self.roles
        e, t = names["elbow"], names["tip"]
        if not (elbow.found and self._verified.get(t)
                and self._last_status.get(e) == MEASURED and self._last_status.get(t) == MEASURED):
            return elbow
        (euv, es), (tuv, ts) = pr(e), pr(t)
        if euv is None or tuv is None:
            return elbow
        jump = float(np.hypot(*(np.asarray(elbow.uv) - euv)))
        cands = np.asarray(tip.candidates, dtype=np.float64).reshape(-1, 2)
        window = [self._search_radius(x) for x in (es, ts)]
        if not len(cands) or jump <= window[0]:
            return elbow
        if np.min(np.hypot(*(cands - np.asarray(tuv)[None, :]).T)) > window[1]:
            return elbow
        miss = MarkerObservation.miss(
            e, f"{REJECTED_GEOMETRY}: a candidate at ({elbow.uv[0]:.0f}, {elbow.uv[1]:.0f}), "
               f"{jump:.0f} px from its track, leaves the tracked {t} off link 2: something "
               "else on its circle", **elbow.extra)
        miss.candidates = np.asarray(elbow.candidates, dtype=np.float64).reshape(-1, 2)
        miss.candidate_scores = np.asarray(elbow.candidate_scores, dtype=np.float64)
        return miss

    def _evidence(self, name: str, o: MarkerObservation, rel_world, elbow_rel) -> _Evidence:
        """Which candidates of marker `name` the evidence beyond this frame's geometry turns
        away (`_Evidence`): still blobs seen while the marker was elsewhere
        (`distractors.DistractorMemory`), poses outside the manifest's joint limits, and, for
        a tip without an elbow, any candidate that does not continue a confirmed track.

        `rel_world` are the candidates' world positions relative to the base (None: only
        the memory is asked), `elbow_rel` the elbow's when it is measured.
        """
        cands = np.asarray(o.candidates, dtype=np.float64).reshape(-1, 2)
        if not len(cands) and o.found:
            cands = np.asarray(o.uv, dtype=np.float64).reshape(1, 2)
        ev = _Evidence(name, cands)
        if not len(cands) or not self._calibrated:
            return ev
        for i, place in enumerate(self._memory.match(name, cands)):
            if place is not None:
                ev.turn_away(i, f"a still blob of its colour seen at ({place.uv[0]:.0f}, "
                                f"{place.uv[1]:.0f}) while the {name} was elsewhere")
        if rel_world is None:
            return ev
        limits = self.manifest.joint_limits
        role = next(m.role for m in self.manifest.markers if m.name == name)
        if role == "elbow":
            if limits is not None:
                q1 = np.arctan2(rel_world[:, 0], rel_world[:, 1])
                for i in np.flatnonzero((q1 < limits[0, 0]) | (q1 > limits[0, 1])):
                    ev.turn_away(int(i), "outside joint 1's limits")
            return ev
        if elbow_rel is None:
            anchored = (self._verified.get(name, False)
                        and self._last_status.get(name) == MEASURED)
            if not anchored:
                # Nothing ties it to the arm (no elbow; no track a closed chain confirmed, or
                # not measured in the last frame): a blob that has not moved could be anything.
                before, unmoved = self._memory.unmoved(name, cands, self._frame_index)
                for i, still in enumerate(unmoved):
                    if still:
                        ev.turn_away(i, f"nothing ties it to the arm: the {self.roles['elbow']} "
                                        "is not measured and "
                                        + (f"it has not moved since frame {before}"
                                           if before is not None else "it has not been seen move"))
            if limits is not None:
                q = inverse_kinematics(rel_world, (self.L1, self.L2))  # (K, 2, 2)
                ok = ((q >= limits[None, None, :, 0]) & (q <= limits[None, None, :, 1])).all(-1)
                for i in np.flatnonzero(~ok.any(axis=1)):
                    ev.turn_away(int(i), "no pose within the joint limits puts it there")
        elif limits is not None:
            d1 = elbow_rel
            d2 = rel_world - elbow_rel[None, :]
            q2 = np.arctan2(d1[1] * d2[:, 0] - d1[0] * d2[:, 1], d2 @ d1)
            for i in np.flatnonzero((q2 < limits[1, 0]) | (q2 > limits[1, 1])):
                ev.turn_away(int(i), "outside joint 2's limits")
        return ev

    @staticmethod
    def _exclude(o: MarkerObservation, taken_uvs) -> np.ndarray | None:
        cands = np.asarray(o.candidates, dtype=np.float64).reshape(-1, 2)
        taken = list(taken_uvs)
        if not len(cands) or not taken:
            return None
        ex = np.zeros(len(cands), dtype=bool)
        for t in taken:
            ex |= np.linalg.norm(cands - np.asarray(t)[None, :], axis=1) < 1.0
        return ex

    def _finish(self, frame, prior, obs, post, events=None) -> FrameEstimate:
        names = self.roles
        events = list(events or [])
        cam, plane = self.camera, self.plane
        markers: dict[str, MarkerEstimate] = {}
        for m in self.manifest.markers:
            if m.name in self.tracked:
                tr = post[m.name]
                status, uv, reason = tr.status, np.asarray(tr.uv, dtype=np.float64), tr.reason
                if status != MEASURED and not reason and m.name in obs:
                    reason = obs[m.name].reason
            elif self.spec.base == "fixed" and self._base_n == 0:
                # Never seen: no position is made up for it (base=origin assumes one).
                tr, uv, status = None, np.full(2, np.nan), LOST
                o = obs.get(m.name)
                reason = (o.reason if o is not None and o.reason else "") or "not detected yet"
            else:  # a base that is not tracked: it does not move
                uv = self._base_pixel()
                uv = np.full(2, np.nan) if uv is None else np.asarray(uv, dtype=np.float64)
                status, reason, tr = (MEASURED if np.all(np.isfinite(uv)) else LOST), "", None
                if status == LOST and not self._calibrated:
                    # base=origin puts the base at the plane's origin: no plane, no base.
                    reason = f"{NO_CALIBRATION}: base={self.spec.base} needs plane.yaml to place it"
            world = np.full(2, np.nan)
            if cam is not None and plane is not None and np.all(np.isfinite(uv)):
                world = plane.pixel_to_world(cam, uv)
            if (m.role == "base" and self.spec.base != "detected" and self._calibrated
                    and status == MEASURED):
                world = self._base_world()
            markers[m.name] = MarkerEstimate(m.name, m.role, status, uv, world, reason,
                                             obs.get(m.name), prior.get(m.name), tr)
            last = self._last_status.get(m.name)
            if m.name in self.tracked and last is not None and last != status:
                if status == LOST:
                    events.append(f"{m.name} lost: {reason or 'no detection'}")
                elif last == LOST:
                    events.append(f"{m.name} found again ({status})")
                elif status == PREDICTED:
                    events.append(f"{m.name} coasting: {reason or 'no detection'}")
            if m.name in self.tracked:
                self._last_status[m.name] = status
        est = FrameEstimate(frame.index, frame.file, frame.t, self.spec.name, NONE,
                            markers=markers, events=events, error=frame.error)
        est.joints = getattr(self.tracker, "joint_estimate", None)
        if cam is None or plane is None:
            return _drop_worthless(est)
        by_role = {r: markers[names[r]] for r in ("base", "elbow", "tip")}
        b, e, t = by_role["base"], by_role["elbow"], by_role["tip"]
        je = est.joints
        if je is not None and np.isfinite(je.q).any():
            # A joint-space tracker says itself which joint this frame constrained (an elbow
            # alone updates joint 1); its angles are its estimate, its markers their image.
            word = {MEASURED: MEASURED, PREDICTED: PREDICTED}
            s1, s2 = (word.get(s, NONE) if np.isfinite(q) else NONE
                      for s, q in zip(je.status, je.q, strict=True))
            if not frame.ok:
                s1, s2 = (PREDICTED if s == MEASURED else s for s in (s1, s2))
            est.status_joint1, est.status_joint2 = s1, s2
            est.status = combined_status(s1, s2)
            est.joint_cov = np.asarray(je.cov, dtype=np.float64).copy()
            est.joint_sd = np.sqrt(np.clip(np.diag(est.joint_cov), 0.0, None))
            if s1 != NONE:
                est.joint1 = float(je.q[0])
            if s2 != NONE and s1 != NONE:
                est.joint2 = float(je.q[1])
                _, tip = forward_kinematics(je.q[0], je.q[1], (self.L1, self.L2))
                est.tip_world = np.asarray(tip, dtype=np.float64)
            return _drop_worthless(est)

        def joint_status(joint):
            # Each joint from the markers it needs: joint 1 stays while the tip is out of view.
            st = {by_role[r].status for r in JOINT_ROLES[joint]}
            if LOST in st:
                return NONE
            return MEASURED if st == {MEASURED} and frame.ok else PREDICTED

        est.status_joint1, est.status_joint2 = joint_status("joint1"), joint_status("joint2")
        est.status = combined_status(*est.joint_status)
        j1, j2 = joint_angles(b.world, e.world, t.world)
        if est.status_joint1 != NONE:
            est.joint1 = float(j1)
            cov_e = e.track.cov if e.track is not None else np.zeros((2, 2))
            cov_t = t.track.cov if t.track is not None else np.zeros((2, 2))
            tip_uv = t.uv if est.status_joint2 != NONE else np.full(2, np.nan)
            cov = joint_covariance(cam, plane, b.world, e.uv, tip_uv, cov_e, cov_t)
            est.joint_sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        if est.status_joint2 != NONE:
            est.joint2 = float(j2)
            est.tip_world = t.world - b.world
        return _drop_worthless(est)
