"""What a sweep says at the end: pipelines ranked over all sessions, and a plot of the figures."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np


def _num(row: dict, key: str) -> float:
    v = row.get(key)
    try:
        return float(v) if v is not None and v != "" else math.nan
    except (TypeError, ValueError):
        return math.nan


def rank_pipelines(rows: Sequence[dict]) -> list[dict]:
    """One entry per pipeline (with its grid point), over all sessions, best first.

    Ranked by the mean over sessions of the per-joint MAE (the mean of joint
    1's and joint 2's), then by coverage; a pipeline with a failed run ranks
    after those without. Failed runs count as failures, not as figures.
    """
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(r.get("label") or "?", []).append(r)
    out = []
    for label, rs in groups.items():
        ok = [r for r in rs if not r.get("error")]

        def mean(key, rows=ok):
            v = np.array([_num(r, key) for r in rows])
            v = v[np.isfinite(v)]
            return float(v.mean()) if v.size else math.nan

        j1, j2 = mean("joint1_mae_deg"), mean("joint2_mae_deg")
        out.append({"pipeline": label, "sessions": len(rs), "failed": len(rs) - len(ok),
                    "joint1_mae_deg": j1, "joint2_mae_deg": j2,
                    "joint1_p95_deg": mean("joint1_p95_deg"),
                    "joint2_p95_deg": mean("joint2_p95_deg"),
                    "tip_mae_mm": mean("tip_mae_mm"), "coverage": mean("coverage"),
                    "mae_deg": float(np.nanmean([j1, j2])) if np.isfinite([j1, j2]).any()
                    else math.nan})
    out.sort(key=lambda e: (e["failed"] > 0, math.isnan(e["mae_deg"]),
                            e["mae_deg"] if math.isfinite(e["mae_deg"]) else 0.0,
                            -(e["coverage"] if math.isfinite(e["coverage"]) else 0.0)))
    return out


def format_ranking(ranking: Sequence[dict]) -> str:
    """The ranked table as aligned text."""
    head = ["rank", "pipeline", "sessions", "failed", "j1 MAE", "j2 MAE", "j1 p95", "j2 p95",
            "tip MAE mm", "coverage"]

    def f(x, fmt=".3f"):
        return format(x, fmt) if isinstance(x, float) and math.isfinite(x) else "-"

    body = [[str(i + 1), e["pipeline"], str(e["sessions"]), str(e["failed"]),
             f(e["joint1_mae_deg"]), f(e["joint2_mae_deg"]), f(e["joint1_p95_deg"]),
             f(e["joint2_p95_deg"]), f(e["tip_mae_mm"], ".2f"),
             f"{100 * e['coverage']:.1f}%" if math.isfinite(e["coverage"]) else "-"]
            for i, e in enumerate(ranking)]
    widths = [max(len(h), *(len(b[k]) for b in body)) if body else len(h)
              for k, h in enumerate(head)]
    left = {1}

    def line(cells):
        return "  ".join(c.ljust(w) if k in left else c.rjust(w)
                         for k, (c, w) in enumerate(zip(cells, widths, strict=True))).rstrip()

    lines = [line(head), "  ".join("-" * w for w in widths)] + [line(b) for b in body]
    lines.append("(degrees; means over the sessions each pipeline ran on; ranked by the mean of "
                 "both joints' MAE, then coverage)")
    return "\n".join(lines)


def plot_sweep(rows: Sequence[dict], path) -> Path:
    """A PNG of joint 1 MAE, joint 2 MAE and coverage per session (groups) and pipeline (bars)."""
    from ..evaluation.plots import _mpl

    Figure, FigureCanvasAgg, _ = _mpl()
    ok = [r for r in rows if not r.get("error")]
    sessions = sorted({Path(r["session_path"]).name for r in ok})
    labels = [e["pipeline"] for e in rank_pipelines(rows)]
    fig = Figure(figsize=(max(8.0, 1.2 * len(sessions) * max(1, len(labels)) / 2 + 4), 9), dpi=100)
    FigureCanvasAgg(fig)
    panels = [("joint1_mae_deg", "joint 1 MAE (deg)"), ("joint2_mae_deg", "joint 2 MAE (deg)"),
              ("coverage", "coverage (measured frames / frames)")]
    width = 0.8 / max(1, len(labels))
    for k, (key, title) in enumerate(panels):
        ax = fig.add_subplot(len(panels), 1, k + 1)
        for j, label in enumerate(labels):
            ys = []
            for s in sessions:
                v = [_num(r, key) for r in ok if r.get("label") == label
                     and Path(r["session_path"]).name == s]
                ys.append(v[0] if v else math.nan)
            ax.bar(np.arange(len(sessions)) + (j - (len(labels) - 1) / 2) * width, ys, width,
                   label=label)
        ax.set_title(title, fontsize=10)
        ax.set_xticks(np.arange(len(sessions)), sessions, fontsize=8)
        ax.grid(axis="y", alpha=0.3)
        if key == "coverage":
            ax.set_ylim(0, 1.05)
    fig.axes[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    return path
