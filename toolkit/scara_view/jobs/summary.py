"""What a command prints after a replay: one function, so replay, compare and a sweep agree.

`summary_lines` returns ``(level, text)`` pairs; the command decides how to
show them (``info`` on stdout, ``warn`` on stderr in yellow).
"""

from __future__ import annotations

from ..evaluation.gaps import REJECTED_GEOMETRY
from ..evaluation.summary import format_summary_table
from .replay_job import ReplayJobResult

INFO, WARN = "info", "warn"

# Past this gate (mm) a wider one is not the fix: the calibration or the manifest is.
MAX_SUGGESTED_TOL_MM = 120.0


def geometry_hint(spec, tol_mm: float) -> str:
    """What to try when a pipeline turned many candidates away by the arm's geometry.

    The hint is written for `spec` itself (its detector, tracker and
    options), and once the gate is already wide it points at the set-up
    instead of suggesting a still wider one.
    """
    if tol_mm >= MAX_SUGGESTED_TOL_MM:
        return (f"hint: {spec.name} turned many candidates away by the arm's geometry although "
                f"its gate is already {tol_mm:.0f} mm: check the calibration (`scara-view info` "
                "shows the plane's RMS) and [arm] link_lengths_mm; the gap events in the "
                "recording say which marker was off and by how much")
    wider = min(MAX_SUGGESTED_TOL_MM, max(60.0, 2.0 * tol_mm))
    return (f"hint: {spec.name} turned many candidates away by the arm's geometry (gate "
            f"{tol_mm:.0f} mm); if the calibration is rough, widen the gate: "
            f"-p '{spec.text(tol_mm=wider)}' (the gap events in the recording say how far "
            "off they were)")


def off_the_arm(trace, tol_mm: float, share: float = 0.5) -> list[tuple[str, int, float]]:
    """Markers whose candidates land far off the arm's circles in most frames.

    A candidate more than ``4 tol_mm`` off the circle it must lie on is not a
    rough calibration but a wrong one (or wrong link lengths), when it happens
    in at least `share` of the frames.

    Returns
    -------
    list of (marker, frames, median mm off)
    """
    import numpy as np

    out = []
    n = len(trace.frames)
    for name, misfits in trace.marker_misfit.items():
        m = np.asarray(misfits, dtype=np.float64)
        far = m[np.isfinite(m) & (m > 4 * tol_mm)]
        if n and far.size >= max(2, share * n):
            out.append((name, int(far.size), float(np.median(far))))
    return out


def summary_lines(job: ReplayJobResult, *, table: bool = True) -> list[tuple[str, str]]:
    """The lines printed after a replay job.

    Parameters
    ----------
    job : ReplayJobResult
    table : bool
        Include the error table (replay and compare do; a sweep prints its own).

    Returns
    -------
    list of (level, text)
        ``level`` is ``"info"`` or ``"warn"``.
    """
    out: list[tuple[str, str]] = []
    res = job.result
    n = job.processed
    if job.export is not None:
        partial = " (partial)" if job.stopped else ""
        what = "replaced" if job.export_replaced else "wrote"
        out.append((INFO, f"{what} {job.export}{partial}  ({job.export_rows} rows)"))
    for idx, why in res.skipped:
        out.append((WARN, f"frame {idx} skipped: {why}"))
    rate = f" ({job.rate:.1f} frames/s)" if n and job.elapsed_s > 0 else ""
    out.append((INFO, f"{n} frames in {job.elapsed_s:.1f} s{rate}"))
    summaries = [r.summary for r in job.rows]
    if res.session.encoders is None:
        out.append((INFO, "no encoders.csv: no errors to report"))
        for s in summaries:
            out.append((INFO, f"{s.pipeline}: {s.measured} measured, {s.predicted} predicted, "
                              f"{s.none} none of {s.frames} frames"))
    elif table:
        out.append((INFO, format_summary_table(summaries)))
    for i, r in enumerate(job.rows):
        causes = r.frames_by_cause()
        if causes:
            text = ", ".join(f"{c} {k}" for c, k in causes.items())
            out.append((INFO, f"{r.pipeline}: {len(r.gaps)} gap(s), {r.gap_frames} frame(s) "
                              f"without a measurement: {text}"))
        far = off_the_arm(res.traces[i], job.tol_mm[i]) if i < len(job.specs) else []
        for name, k, off in far:
            out.append((WARN, f"{r.pipeline}: the {name} candidates land far off the arm's "
                              f"circles in {k} of {r.summary.frames} frames (median {off:.0f} mm "
                              f"off, gate {job.tol_mm[i]:.0f} mm): the calibration (plane.yaml) "
                              "or [arm] link_lengths_mm does not fit this rig; check "
                              "`scara-view info`, then recalibrate"))
        if (not far and causes.get(REJECTED_GEOMETRY, 0) >= max(2, 0.2 * r.summary.frames)
                and i < len(job.specs)):
            out.append((WARN, geometry_hint(job.specs[i], job.tol_mm[i])))
    out.extend((WARN, f"warning: {line}") for line in job.colour)
    if job.stopped:
        last = job.last_frame
        upto = f"up to frame {last}" if last is not None else "before the first frame"
        out.append((WARN, f"stopped {upto} ({n} of {len(job.frames)} frames processed): the "
                          "recording and the export hold those frames"))
    return out
