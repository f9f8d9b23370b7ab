"""``calibrate --refine-plane``: find the markers in the session's frames, refit the plane.

::

    run = refine_session_plane(session, use_encoders=False, progress=print)
    print("\\n".join(format_refinement(run)))
    write_refined_plane(session, run, force=True)

Two passes. The first collects the markers with the geometric gate opened
wide (a wrong plane puts them tens of millimetres off their circles, and the
usual gate would turn them away) and refits the plane
(`calibration.plane_refine.refine_plane`, robust to the odd distractor that
the wide gate lets in). The second collects them again through the refined
plane with the usual gate, and refits from there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..calibration.plane_refine import (
    PlaneRefinement,
    link_residuals,
    plane_in_camera,
    refine_plane,
)
from ..geometry.plane import PlaneHomography
from ..pipeline.run import Pipeline
from ..pipeline.spec import PRESETS
from ..session.calibration_files import write_plane
from ..session.errors import SessionError
from ..session.session import Session

#: The first pass's geometric gate: wide enough for a plane 10-20 mm off.
LOOSE_TOL_FRACTION = 0.2


@dataclass
class Sightings:
    """Measured marker pixels per frame (NaN rows where not measured)."""

    frames: list[int] = field(default_factory=list)
    base: list[np.ndarray] = field(default_factory=list)
    elbow: list[np.ndarray] = field(default_factory=list)
    tip: list[np.ndarray] = field(default_factory=list)

    def arrays(self):
        nan = np.full(2, np.nan)
        return (np.array(self.base or [nan]).reshape(-1, 2), np.array(self.elbow).reshape(-1, 2),
                np.array(self.tip).reshape(-1, 2))


@dataclass
class RefinePlaneRun:
    """What ``--refine-plane`` found: the refinement and where it came from."""

    refinement: PlaneRefinement
    path: Path
    n_frames: int
    original: PlaneHomography
    tol_mm: tuple[float, float]
    written: bool = False


def collect_sightings(session: Session, plane: PlaneHomography, tol_mm: float,
                      progress: Callable[[str], None] | None = None) -> Sightings:
    """Run the default pipeline's detector over every frame; keep the measured markers' pixels.

    The pixels are the detector's (after the geometric association), not a
    tracker's posterior.
    """
    spec = replace(PRESETS["default"], tol_mm=float(tol_mm))
    p = Pipeline(spec, session.manifest, session.image_size, camera=session.camera, plane=plane)
    roles = {m.role: m.name for m in session.manifest.markers}
    out = Sightings()
    n = len(session)
    for frame in session.frames():
        est = p.step(frame)
        row = {}
        for role in ("base", "elbow", "tip"):
            me = est.markers[roles[role]]
            o = me.observation
            ok = o is not None and o.found and (role == "base" or me.status == "measured")
            row[role] = np.asarray(o.uv, dtype=np.float64) if ok else np.full(2, np.nan)
        if np.isfinite(row["base"]).all():
            out.base.append(row["base"])
        out.frames.append(frame.index)
        out.elbow.append(row["elbow"])
        out.tip.append(row["tip"])
        if progress is not None and ((frame.index + 1) % 20 == 0 or frame.index + 1 == n):
            progress(f"frames {frame.index + 1}/{n}")
    return out


def refine_session_plane(session: Session, *, use_encoders: bool = False,
                         progress: Callable[[str], None] | None = None) -> RefinePlaneRun:
    """Refine ``calibration/plane.yaml`` from the session's frames (two passes, see the module).

    Raises
    ------
    SessionError
        No camera.yaml or plane.yaml, no encoders with `use_encoders`, or too
        few frames where the arm was seen.
    """
    cal = session.calibration_dir
    if session.camera is None:
        raise SessionError(cal / "camera.yaml", "missing: --refine-plane needs the lens "
                           "(run scara-view calibrate first)")
    plane = session.plane
    if plane is None:
        raise SessionError(cal / "plane.yaml", "missing: --refine-plane refines an existing plane "
                           "(run scara-view calibrate first)")
    joint1 = None
    if use_encoders:
        if session.encoders is None:
            raise SessionError(session.root / "encoders.csv",
                               "missing: --use-encoders takes the rotation about the base from it")
        joint1 = session.encoder_angles()[:, 0]
    L = session.manifest.link_lengths_mm
    loose = max(60.0, LOOSE_TOL_FRACTION * L[0])
    say = progress or (lambda msg: None)
    current = plane
    tols = (loose, float(max(20.0, 0.06 * L[0])))
    refinement = None
    sightings = None
    for k, tol in enumerate(tols, start=1):
        say(f"pass {k}/2: markers with a {tol:.0f} mm gate")
        sightings = collect_sightings(session, current, tol, say)
        base, elbow, tip = sightings.arrays()
        j1 = None if joint1 is None else joint1[np.asarray(sightings.frames, dtype=int)]
        try:
            refinement = refine_plane(session.camera, current, base, elbow, tip, L, joint1=j1)
        except ValueError as e:
            raise SessionError(cal / "plane.yaml", f"cannot refine it from the frames: {e}") from None
        current = refinement.plane
    # Report against the original plane: its residuals on the final sightings, and the
    # change of distance, tilt, origin and axes over both passes.
    base, elbow, tip = sightings.arrays()
    b_uv = np.median(base[np.isfinite(base).all(axis=1)], axis=0)
    refinement.before = link_residuals(session.camera, plane, b_uv, elbow, tip, L)
    n0, d0, _, ey0, o0 = plane_in_camera(plane)
    n1, d1, _, ey1, o1 = plane_in_camera(refinement.plane)
    refinement.distance_mm = (d0, d1)
    refinement.tilt_deg = float(np.degrees(np.arccos(np.clip(n0 @ n1, -1.0, 1.0))))
    refinement.origin_shift_mm = float(np.linalg.norm(o0 * d1 / (o0 @ n1) - o1))
    ey0p = ey0 - (ey0 @ n1) * n1
    refinement.yaw_deg = float(np.degrees(np.arctan2(np.cross(ey0p, ey1) @ n1, ey0p @ ey1)))
    return RefinePlaneRun(refinement, cal / "plane.yaml", len(sightings.frames), plane, tols)


def write_refined_plane(run: RefinePlaneRun, *, force: bool) -> bool:
    """Write the refined plane over ``plane.yaml`` (atomically) when `force`; say whether it did."""
    if not force:
        return False
    r = run.refinement
    write_plane(run.path, r.plane, extra={"refined_from_frames": int(r.n_frames),
                                          "refined_axes_from": r.yaw_from})
    run.written = True
    return True


def format_refinement(run: RefinePlaneRun) -> list[str]:
    """The lines ``calibrate --refine-plane`` prints."""
    r = run.refinement
    b1, b2 = r.before.rms(), r.before.max_abs()
    a1, a2 = r.after.rms(), r.after.max_abs()
    n_tip = int(np.isfinite(r.after.tip).sum())
    n_elbow = int(np.isfinite(r.after.elbow).sum())
    lines = [f"plane refinement from {run.n_frames} frames (elbow in {n_elbow}, elbow and tip in "
             f"{n_tip})",
             "  link-length residuals, mm      before (RMS / max)   after (RMS / max)",
             f"    elbow to base (L1)           {b1[0]:7.2f} / {b2[0]:6.2f}      {a1[0]:7.2f} / {a2[0]:6.2f}",
             f"    tip to elbow (L2)            {b1[1]:7.2f} / {b2[1]:6.2f}      {a1[1]:7.2f} / {a2[1]:6.2f}",
             f"  plane {r.distance_mm[0]:.1f} -> {r.distance_mm[1]:.1f} mm from the camera, "
             f"tilted {r.tilt_deg:.2f} deg, world origin moved {r.origin_shift_mm:.1f} mm to the "
             "base marker",
             "  rotation about the base: " + ("from the existing plane" if r.yaw_from == "plane"
                                              else f"from the encoders ({r.yaw_deg:+.3f} deg)")]
    lines += [f"  {n}" for n in r.notes]
    return lines
