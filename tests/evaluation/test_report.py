import csv
import io
import json
import math

import numpy as np
import pytest

from scara_view.evaluation.gaps import trace_gaps
from scara_view.evaluation.report import (
    FORMATS,
    ReportRow,
    csv_header,
    format_csv,
    format_json,
    format_markdown,
    format_report,
    format_text,
)
from scara_view.evaluation.summary import summarize
from scara_view.geometry.kinematics import forward_kinematics
from scara_view.pipeline.replay import PipelineTrace

L = (350.0, 260.0)


def make_row(session, pipeline, offsets_deg, status, reasons=None, has_encoders=True, seed=0):
    """A row from a hand-built trace: estimate = encoder + offsets, tip from FK of the estimate."""
    rng = np.random.default_rng(seed)
    n = len(status)
    enc = np.stack([np.linspace(-1, 1, n), rng.uniform(-0.5, 0.5, n)], axis=1)
    est = enc + np.radians(np.asarray(offsets_deg, dtype=float))
    est[np.asarray(status) == "none"] = np.nan
    _, tip = forward_kinematics(est[:, 0], est[:, 1], L)
    tr = PipelineTrace(pipeline, pipeline)
    reasons = reasons or {}
    for i in range(n):
        tr.frames.append(i)
        tr.t.append(float(i))
        tr.status.append(status[i])
        tr.joints.append(tuple(est[i]))
        tr.tip.append(tuple(tip[i]))
        for m in ("base", "elbow", "tip"):
            r = reasons.get(i, {}).get(m)
            tr.marker_status.setdefault(m, []).append("measured" if r is None else "lost")
            tr.marker_reason.setdefault(m, []).append(r or "")
    a = tr.arrays()
    if not has_encoders:
        enc = np.full_like(enc, np.nan)
    s = summarize(pipeline, a["status"], a["joints"], a["tip"], enc, L)
    return ReportRow(session, pipeline, s, tuple(trace_gaps(tr)), has_encoders)


@pytest.fixture
def rows():
    status = ["measured"] * 3 + ["none"] * 2 + ["measured"] * 5
    reasons = {3: {"tip": "outside-view: predicted at (500, -20)"}, 4: {"tip": "outside-view: x"}}
    offs = [[1.0, -2.0], [2.0, -1.0], [3.0, 0.0], [0, 0], [0, 0],
            [1.0, 1.0], [2.0, 2.0], [1.5, -0.5], [0.5, 0.5], [2.5, 1.0]]
    r1 = make_row("exp-i", "paper-kf", offs, status, reasons)
    r2 = make_row("exp-i", "contour+kalman", np.array(offs) * 0.5, ["measured"] * 10, seed=1)
    r3 = make_row("exp-ii", "paper-kf", np.array(offs) * 2, status, reasons, seed=2)
    return [r1, r2, r3]


def test_csv_parses_back_with_the_summary_numbers(rows):
    text = format_csv(rows)
    got = list(csv.DictReader(io.StringIO(text)))
    assert list(got[0]) == csv_header()
    assert [(g["session"], g["pipeline"]) for g in got] == [(r.session, r.pipeline) for r in rows]
    for g, r in zip(got, rows, strict=True):
        s = r.summary
        assert float(g["joint1_mean_deg"]) == pytest.approx(s.joint1.mean)
        assert float(g["joint2_std_deg"]) == pytest.approx(s.joint2.std)
        assert float(g["tip_rmse_mm"]) == pytest.approx(s.tip_mm.rmse)
        assert float(g["coverage"]) == pytest.approx(s.coverage)
        assert int(g["frames"]) == s.frames and int(g["gaps"]) == len(r.gaps)
    assert got[0]["gap_list"] == "3-4 outside view" and got[1]["gap_list"] == ""
    assert float(got[0]["coverage"]) == pytest.approx(0.8)


def test_json_parses_back_with_the_gaps(rows):
    d = json.loads(format_json(rows))
    assert d["version"] == 1 and len(d["rows"]) == 3
    r0 = d["rows"][0]
    assert r0["session"] == "exp-i" and r0["coverage"] == pytest.approx(0.8)
    assert r0["joint1_deg"]["mean"] == pytest.approx(rows[0].summary.joint1.mean)
    assert r0["joint1_deg"]["n"] == 8
    (g,) = r0["gaps"]
    got = (g["first"], g["last"], g["length"], g["cause"], g["missing"])
    assert got == (3, 4, 2, "outside view", ["tip"])
    assert r0["gap_frames_by_cause"] == {"outside view": 2}
    assert d["rows"][1]["gaps"] == []


def test_the_paper_mean_is_signed_and_matches_the_hand_numbers(rows):
    s = rows[0].summary
    measured = [0, 1, 2, 5, 6, 7, 8, 9]
    j1 = np.array([1.0, 2.0, 3.0, 0, 0, 1.0, 2.0, 1.5, 0.5, 2.5])[measured]
    assert s.joint1.mean == pytest.approx(j1.mean()) and s.joint1.std == pytest.approx(j1.std(ddof=1))


def test_text_has_aligned_columns_and_every_row(rows):
    text = format_text(rows)
    lines = text.splitlines()
    i = next(k for k, x in enumerate(lines) if x.startswith("Joint-angle error"))
    header, rule, *body = lines[i + 1:i + 6]
    assert header.split()[:4] == ["session", "pipeline", "j1", "mean"]
    assert set(rule.replace(" ", "")) == {"-"}
    # right-aligned numbers: each column ends where its header ends
    end = header.index("j1 mean") + len("j1 mean")
    for b in body:
        assert b[end - 1] != " " and (len(b) == end or b[end] == " ")
    assert f"{rows[0].summary.joint1.mean:.2f}" in body[0]
    assert "exp-ii" in body[2]
    assert "frames 3-4 (2): outside view; missing tip" in text
    assert "exp-i / contour+kalman: no gaps" in text
    assert "80.0%" in text


def test_markdown_tables_have_one_cell_per_header(rows):
    md = format_markdown(rows)
    table_lines = [x for x in md.splitlines() if x.startswith("|")]
    assert len(table_lines) == 3 * (2 + len(rows))
    for block in range(3):
        part = table_lines[block * 5:(block + 1) * 5]
        counts = {x.count("|") - x.count("\\|") for x in part}
        assert len(counts) == 1
    assert "- exp-i / paper-kf: 1 gap(s), 2 frame(s)" in md


def test_a_session_without_encoders_reports_coverage_and_gaps_only():
    status = ["measured", "none", "measured"]
    r = make_row("rig", "paper-kf", np.zeros((3, 2)), status, {1: {"tip": "no-colour"}},
                 has_encoders=False)
    assert math.isnan(r.summary.joint1.mean) and r.summary.coverage == pytest.approx(2 / 3)
    text = format_text([r])
    assert "Joint-angle error" not in text and "Coverage and gaps" in text
    assert "rig: no encoders.csv" in text and "colour test failed" in text
    got = next(csv.DictReader(io.StringIO(format_csv([r]))))
    assert got["joint1_mean_deg"] == "" and got["has_encoders"] == "False"
    d = json.loads(format_json([r]))
    assert d["rows"][0]["joint1_deg"]["mean"] is None


FORMATTERS = {"text": format_text, "markdown": format_markdown, "csv": format_csv,
              "json": format_json}


def test_every_format_is_produced_by_its_own_formatter(rows):
    assert set(FORMATTERS) == set(FORMATS)
    outputs = {fmt: format_report(rows, fmt) for fmt in FORMATS}
    for fmt, text in outputs.items():
        assert text == FORMATTERS[fmt](rows), fmt
    assert len(set(outputs.values())) == len(FORMATS)  # four different texts
    assert format_report(rows) == outputs["text"]  # the default


def test_an_unknown_format_names_the_valid_ones(rows):
    with pytest.raises(ValueError, match="text, markdown, csv, json"):
        format_report(rows, "html")


def test_gap_frames_by_cause_count_each_frame_once():
    status = ["measured"] + ["none"] * 6 + ["measured"]
    reasons = {i: {"elbow": "rejected-geometry: 1 candidate(s), none at the right distance"}
               for i in range(1, 7)}
    reasons[3]["tip"] = "outside-view: predicted at (-40, 100)"
    r = make_row("s", "p", np.zeros((8, 2)), status, reasons)
    (g,) = r.gaps
    assert g.cause == "outside view" and g.length == 6
    assert r.frames_by_cause() == {"outside view": 1, "rejected by geometry": 5}
    assert "outside view 1, rejected by geometry 5" in format_text([r])


def test_a_one_frame_gap_reads_frame_n():
    status = ["measured", "predicted", "measured"]
    r = make_row("s", "p", np.zeros((3, 2)), status, {1: {"tip": "jump-too-large: 9 sigma > gate 5"}})
    assert "  frame 1: rejected by tracker; missing tip" in format_text([r])
