"""Per-pipeline summaries of a replay: error statistics and coverage.

The statistics are taken over the frames whose status is ``measured`` and
that the encoders cover; ``predicted`` frames are counted but not scored
(they are the tracker's guess, not a measurement).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ErrorStats, joint_errors_deg, tip_error_mm


@dataclass(frozen=True)
class PipelineSummary:
    """Errors of one pipeline over one session."""

    pipeline: str
    frames: int
    measured: int
    predicted: int
    none: int
    joint1: ErrorStats
    joint2: ErrorStats
    tip_mm: ErrorStats

    @property
    def coverage(self) -> float:
        """Share of frames with a measured estimate."""
        return self.measured / self.frames if self.frames else float("nan")


def summarize(pipeline: str, status, joints, tip, encoder, link_lengths) -> PipelineSummary:
    """Summarize one pipeline's per-frame results against the encoders.

    Parameters
    ----------
    pipeline : str
    status : (N,) array_like of str
        ``measured`` / ``predicted`` / ``none`` per frame.
    joints : (N, 2) array_like
        Estimated angles, radians.
    tip : (N, 2) array_like
        Estimated tip, mm relative to the base.
    encoder : (N, 2) array_like
        Encoder angles at the same frames, radians (NaN where not covered).
    link_lengths : (float, float)
    """
    status = np.asarray(status, dtype=object)
    measured = status == "measured"
    err = joint_errors_deg(joints, encoder)
    tip_err = tip_error_mm(tip, encoder, link_lengths)
    m = measured[:, None]
    return PipelineSummary(
        pipeline, int(status.size), int(measured.sum()), int((status == "predicted").sum()),
        int((status == "none").sum()),
        ErrorStats.of(np.where(m[:, 0], err[:, 0], np.nan)),
        ErrorStats.of(np.where(m[:, 0], err[:, 1], np.nan)),
        ErrorStats.of(np.where(measured, tip_err, np.nan)),
    )


def format_summary_table(summaries) -> str:
    """A plain-text table: per pipeline and joint, mean / std / MAE (deg) and coverage."""
    summaries = list(summaries)
    wn = max([len("pipeline")] + [len(s.pipeline) for s in summaries])
    head = f"{'pipeline':<{wn}} {'joint':<6} {'mean':>8} {'std':>8} {'MAE':>8} {'n':>6} {'coverage':>9}"
    lines = [head, "-" * len(head)]

    def f(x, unit=""):
        return f"{x:8.3f}" if np.isfinite(x) else f"{'-':>8}"

    for s in summaries:
        for label, st in (("joint1", s.joint1), ("joint2", s.joint2), ("tip mm", s.tip_mm)):
            cov = f"{100 * s.coverage:8.1f}%" if label == "joint1" else ""
            lines.append(f"{s.pipeline:<{wn}} {label:<6} {f(st.mean)} {f(st.std)} {f(st.mae)} "
                         f"{st.n:>6} {cov:>9}")
    lines.append("(degrees for joints, mm for the tip; over measured frames that the encoders "
                 "cover; coverage = measured frames / frames)")
    return "\n".join(lines)
