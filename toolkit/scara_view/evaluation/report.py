"""Reports of replays against the encoders: the paper's tables, coverage and gaps.

One `ReportRow` per session and pipeline holds its `PipelineSummary` (errors
from `summary.summarize`, so every number agrees with ``replay``'s summary and
the Rerun error series) and its gap list (`gaps.trace_gaps`). A list of rows
from several sessions makes one table with a row per session and pipeline,
like the paper's rows for its experiments i-iii.

Tables (text and markdown)::

    Joint-angle error (deg)      mean and std per joint (paper Tables 1, 3, 5),
                                 then MAE, RMSE and 95th percentile of |error|
    End-effector error (mm)      mean and std (paper Tables 2, 4, 6), MAE, RMSE, p95
    Coverage and gaps            frames, measured / predicted / none, coverage,
                                 gaps and the frames they cover by cause
    Gaps                         every gap: frames, length, cause, markers missing

Errors are scored over the frames whose status is ``measured`` and that the
encoders cover; the joint error is ``wrap(estimate - encoder)``, so its mean is
signed, as in the paper. Coverage is the share of frames with a measured
estimate.

Formats: ``text`` (aligned columns), ``markdown``, ``csv`` (one flat row per
session and pipeline) and ``json`` (everything, gaps included).
"""

from __future__ import annotations

import csv
import io
import json
import math
import textwrap
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import ErrorStats
from .gaps import CAUSES, Gap, encoder_visibility, trace_gaps
from .summary import PipelineSummary, summarize

FORMATS = ("text", "markdown", "csv", "json")
#: Bump when the JSON layout changes incompatibly.
JSON_VERSION = 1


@dataclass(frozen=True)
class ReportRow:
    """One session and pipeline.

    Attributes
    ----------
    session : str
        The session's label (its manifest name, or folder name).
    pipeline : str
    summary : PipelineSummary
    gaps : tuple of Gap
    has_encoders : bool
        False when the session has no ``encoders.csv`` (errors are then NaN).
    notes : tuple of str
        Lines printed under the tables (once each).
    """

    session: str
    pipeline: str
    summary: PipelineSummary
    gaps: tuple[Gap, ...] = ()
    has_encoders: bool = True
    notes: tuple[str, ...] = field(default=())

    @property
    def gap_frames(self) -> int:
        """Frames inside gaps (= frames - measured)."""
        return sum(g.length for g in self.gaps)

    def frames_by_cause(self) -> dict[str, int]:
        """Frames in gaps by each frame's most telling cause (`Gap.causes`), most telling first."""
        out: dict[str, int] = {}
        for c in CAUSES:
            n = sum(g.causes.get(c, 0) for g in self.gaps)
            if n:
                out[c] = n
        return out


def report_rows(result, *, label: str | None = None, visibility: bool = True) -> list[ReportRow]:
    """Rows of a `ReplayResult` (one per pipeline).

    Parameters
    ----------
    result : ReplayResult
        From `pipeline.replay.replay`.
    label : str, optional
        Session column (default: the session's name).
    visibility : bool
        When the session has encoders and calibration, also call a gap
        ``outside view`` when the encoders put a marker outside the image
        (`gaps.encoder_visibility`).
    """
    session = result.session
    manifest = session.manifest
    L = manifest.link_lengths_mm
    has_enc = session.encoders is not None
    in_view = names = None
    if visibility and has_enc and session.camera is not None and session.plane is not None:
        in_view = encoder_visibility(result.encoder, L, session.camera, session.plane)
        roles = {m.role: m.name for m in manifest.markers}
        names = [roles["base"], roles["elbow"], roles["tip"]]
    rows = []
    for tr in result.traces:
        a = tr.arrays()
        s = summarize(tr.name, a["status"], a["joints"], a["tip"], result.encoder, L)
        gaps = tuple(trace_gaps(tr, in_view, names))
        rows.append(ReportRow(label or session.name, tr.name, s, gaps, has_enc))
    return rows


# -- columns -----------------------------------------------------------------
@dataclass(frozen=True)
class Column:
    """A table column: header, machine name (csv/json), value getter and text format."""

    header: str
    key: str
    get: Callable[[ReportRow], object]
    fmt: str = ".2f"


def _stat(which: str, attr: str) -> Callable[[ReportRow], float]:
    def get(r: ReportRow) -> float:
        st: ErrorStats = getattr(r.summary, which)
        return getattr(st, attr)

    return get


ID_COLUMNS = [Column("session", "session", lambda r: r.session, "s"),
              Column("pipeline", "pipeline", lambda r: r.pipeline, "s")]

JOINT_COLUMNS = [
    Column("j1 mean", "joint1_mean_deg", _stat("joint1", "mean")),
    Column("j1 std", "joint1_std_deg", _stat("joint1", "std")),
    Column("j2 mean", "joint2_mean_deg", _stat("joint2", "mean")),
    Column("j2 std", "joint2_std_deg", _stat("joint2", "std")),
    Column("j1 MAE", "joint1_mae_deg", _stat("joint1", "mae")),
    Column("j1 RMSE", "joint1_rmse_deg", _stat("joint1", "rmse")),
    Column("j1 p95", "joint1_p95_deg", _stat("joint1", "p95")),
    Column("j2 MAE", "joint2_mae_deg", _stat("joint2", "mae")),
    Column("j2 RMSE", "joint2_rmse_deg", _stat("joint2", "rmse")),
    Column("j2 p95", "joint2_p95_deg", _stat("joint2", "p95")),
    Column("n", "joint_n", _stat("joint1", "n"), "d"),
]

TIP_COLUMNS = [
    Column("mean", "tip_mean_mm", _stat("tip_mm", "mean"), ".1f"),
    Column("std", "tip_std_mm", _stat("tip_mm", "std"), ".1f"),
    Column("MAE", "tip_mae_mm", _stat("tip_mm", "mae"), ".1f"),
    Column("RMSE", "tip_rmse_mm", _stat("tip_mm", "rmse"), ".1f"),
    Column("p95", "tip_p95_mm", _stat("tip_mm", "p95"), ".1f"),
    Column("n", "tip_n", _stat("tip_mm", "n"), "d"),
]


def _causes_text(r: ReportRow) -> str:
    return ", ".join(f"{c} {n}" for c, n in r.frames_by_cause().items())


COVERAGE_COLUMNS = [
    Column("frames", "frames", lambda r: r.summary.frames, "d"),
    Column("measured", "measured", lambda r: r.summary.measured, "d"),
    Column("predicted", "predicted", lambda r: r.summary.predicted, "d"),
    Column("none", "none", lambda r: r.summary.none, "d"),
    Column("coverage", "coverage", lambda r: r.summary.coverage, "%"),
    Column("gaps", "gaps", lambda r: len(r.gaps), "d"),
    Column("gap frames by cause", "gap_frames_by_cause", _causes_text, "s"),
]

TABLES = [
    ("Joint-angle error, degrees (mean and std as in the paper's Tables 1, 3, 5)", JOINT_COLUMNS),
    ("End-effector position error, mm (mean and std as in the paper's Tables 2, 4, 6)", TIP_COLUMNS),
    ("Coverage and gaps (coverage = measured frames / frames)", COVERAGE_COLUMNS),
]

LEGEND = ("Errors are estimate - encoder over the measured frames the encoders cover "
          "(n of them); the mean is signed, MAE, RMSE and p95 are of |error|. "
          "A gap is a run of frames without a measured estimate.")


def _cell(value, fmt: str) -> str:
    if fmt == "s":
        return str(value)
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if fmt == "%":
        return f"{100 * value:.1f}%"
    if fmt == "d":
        return str(int(value))
    text = format(float(value), fmt)
    return text[1:] if text.startswith("-") and float(text) == 0 else text  # no "-0.00"


def _plain(value):
    """JSON/CSV value: NaN -> None, numpy scalars -> Python."""
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


# -- text and markdown ------------------------------------------------------
def _aligned(headers: Sequence[str], body: Sequence[Sequence[str]], left: Sequence[bool]) -> list[str]:
    """Columns padded to a common width; text left-aligned, numbers right-aligned."""
    widths = [max(len(h), *(len(r[k]) for r in body)) if body else len(h)
              for k, h in enumerate(headers)]

    def line(cells):
        return "  ".join(c.ljust(w) if lft else c.rjust(w)
                         for c, w, lft in zip(cells, widths, left, strict=True)).rstrip()

    out = [line(headers), "  ".join("-" * w for w in widths)]
    out += [line(r) for r in body]
    return out


def _table_cells(rows, columns):
    cols = ID_COLUMNS + columns
    return ([c.header for c in cols], [[_cell(c.get(r), c.fmt) for c in cols] for r in rows],
            [c.fmt == "s" for c in cols])


def _notes(rows) -> list[str]:
    notes = []
    seen = set()
    for r in rows:
        if not r.has_encoders and r.session not in seen:
            seen.add(r.session)
            notes.append(f"{r.session}: no encoders.csv, so no errors: coverage and gaps only.")
        for n in r.notes:
            if n not in notes:
                notes.append(n)
    return notes


def _gap_lines(r: ReportRow, max_gaps: int | None) -> list[str]:
    lines = []
    shown = r.gaps if max_gaps is None else r.gaps[:max_gaps]
    for g in shown:
        extra = [f"missing {', '.join(g.missing)}" if g.missing else ""]
        if g.out_of_view:
            extra.append(f"encoders: {', '.join(g.out_of_view)} out of view")
        if len(g.causes) > 1:
            extra.append("frames by cause: " + ", ".join(f"{c} {n}" for c, n in g.causes.items()))
        detail = "; ".join(e for e in extra if e)
        which = f"frame {g.first}" if g.first == g.last else f"frames {g.frames_text} ({g.length})"
        lines.append(f"{which}: {g.cause}" + (f"; {detail}" if detail else ""))
    if max_gaps is not None and len(r.gaps) > max_gaps:
        lines.append(f"... and {len(r.gaps) - max_gaps} more (see --format json)")
    return lines


def format_text(rows: Sequence[ReportRow], *, max_gaps: int | None = 30) -> str:
    """The tables and gap lists as aligned plain text."""
    out = []
    for title, columns in TABLES:
        if columns is not COVERAGE_COLUMNS and not any(r.has_encoders for r in rows):
            continue
        headers, body, left = _table_cells(rows, columns)
        out += [title, *_aligned(headers, body, left), ""]
    out.append("Gaps (runs of frames without a measured estimate)")
    for r in rows:
        gl = _gap_lines(r, max_gaps)
        out.append(f"{r.session} / {r.pipeline}: " + (f"{len(r.gaps)} gap(s), {r.gap_frames} frame(s)"
                                                       if gl else "no gaps"))
        out += [f"  {x}" for x in gl]
    out.append("")
    out += _notes(rows)
    out += textwrap.wrap(LEGEND, 100)
    return "\n".join(out).rstrip() + "\n"


def _md_row(cells) -> str:
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def format_markdown(rows: Sequence[ReportRow], *, max_gaps: int | None = 30) -> str:
    """The tables as GitHub markdown, the gaps as lists."""
    out = []
    for title, columns in TABLES:
        if columns is not COVERAGE_COLUMNS and not any(r.has_encoders for r in rows):
            continue
        headers, body, left = _table_cells(rows, columns)
        out += [f"**{title}**", "", _md_row(headers),
                "|" + "|".join(":---" if lft else "---:" for lft in left) + "|"]
        out += [_md_row(b) for b in body]
        out.append("")
    out += ["**Gaps** (runs of frames without a measured estimate)", ""]
    for r in rows:
        gl = _gap_lines(r, max_gaps)
        out.append(f"- {r.session} / {r.pipeline}: "
                   + (f"{len(r.gaps)} gap(s), {r.gap_frames} frame(s)" if gl else "no gaps"))
        out += [f"  - {x}" for x in gl]
    out.append("")
    out += [f"{n}  " for n in _notes(rows)]
    out.append(LEGEND)
    return "\n".join(out).rstrip() + "\n"


# -- csv and json -----------------------------------------------------------
CSV_COLUMNS = ID_COLUMNS + COVERAGE_COLUMNS[:-1] + JOINT_COLUMNS + TIP_COLUMNS


def csv_header() -> list[str]:
    """The CSV columns, in order."""
    return [c.key for c in CSV_COLUMNS] + ["has_encoders", "gap_frames", "gap_list"]


def csv_record(r: ReportRow) -> dict:
    """One session and pipeline as the flat record of `format_csv` (plain values, None for NaN)."""
    vals = [_plain(c.get(r)) for c in CSV_COLUMNS]
    gap_list = "; ".join(f"{g.frames_text} {g.cause}" for g in r.gaps)
    vals += [r.has_encoders, r.gap_frames, gap_list]
    return dict(zip(csv_header(), vals, strict=True))


def csv_cell(v) -> str:
    """A record's value as a CSV cell: empty for None, floats in full."""
    return "" if v is None else (repr(v) if isinstance(v, float) else str(v))


def format_csv(rows: Sequence[ReportRow]) -> str:
    """One row per session and pipeline; empty cells for values that are undefined.

    Coverage is a fraction (0-1), angles in degrees, positions in mm.
    ``gap_list`` reads ``first-last cause; ...``.
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(csv_header())
    for r in rows:
        w.writerow([csv_cell(v) for v in csv_record(r).values()])
    return buf.getvalue()


def _stats_dict(st: ErrorStats) -> dict:
    return {k: _plain(getattr(st, k)) for k in ("n", "mean", "std", "mae", "rmse", "p95")}


def report_dict(rows: Sequence[ReportRow]) -> dict:
    """Everything in plain types: ``{"version", "units", "rows": [...]}``; NaN is None."""
    out = []
    for r in rows:
        s = r.summary
        out.append({
            "session": r.session, "pipeline": r.pipeline, "has_encoders": r.has_encoders,
            "frames": s.frames, "measured": s.measured, "predicted": s.predicted, "none": s.none,
            "coverage": _plain(s.coverage),
            "joint1_deg": _stats_dict(s.joint1), "joint2_deg": _stats_dict(s.joint2),
            "tip_mm": _stats_dict(s.tip_mm),
            "gap_frames_by_cause": r.frames_by_cause(),
            "gaps": [g.to_dict() for g in r.gaps],
        })
    return {"version": JSON_VERSION,
            "units": {"joint": "degrees, estimate - encoder", "tip": "mm", "coverage": "fraction"},
            "causes": list(CAUSES), "rows": out}


def format_json(rows: Sequence[ReportRow]) -> str:
    """`report_dict` as indented JSON (NaN written as null)."""
    return json.dumps(report_dict(rows), indent=2) + "\n"


def format_report(rows: Sequence[ReportRow], fmt: str = "text") -> str:
    """The report in one of `FORMATS`."""
    if fmt == "text":
        return format_text(rows)
    if fmt == "markdown":
        return format_markdown(rows)
    if fmt == "csv":
        return format_csv(rows)
    if fmt == "json":
        return format_json(rows)
    raise ValueError(f"unknown report format {fmt!r}; valid: {', '.join(FORMATS)}")

