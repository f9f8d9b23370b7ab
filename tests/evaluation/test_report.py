import csv
import io
import json
import math

import numpy as np
import pytest

from scara_view.evaluation.gaps import joint_gaps, trace_gaps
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
from scara_view.geometry.kinematics import JOINT_ROLES, forward_kinematics
from scara_view.pipeline.replay import PipelineTrace

L = (350.0, 260.0)


ROLES = {"base": "base", "elbow": "elbow", "tip": "tip"}


def make_row(session, pipeline, offsets_deg, status, reasons=None, has_encoders=True, seed=0):
    """A row from a hand-built trace: estimate = encoder + offsets, tip from FK of the estimate.

    A marker with a reason in a frame is lost there; each joint is ``none`` where
    a marker it needs is lost (joint 1: base, elbow), else the frame's `status`.
    """
    rng = np.random.default_rng(seed)
    n = len(status)
    enc = np.stack([np.linspace(-1, 1, n), rng.uniform(-0.5, 0.5, n)], axis=1)
    est = enc + np.radians(np.asarray(offsets_deg, dtype=float))
    tr = PipelineTrace(pipeline, pipeline)
    reasons = reasons or {}
    for i in range(n):
        lost = set(reasons.get(i, {}))
        js = tuple("none" if lost & set(JOINT_ROLES[j]) or status[i] == "none" and j == "joint2"
                   else ("measured" if status[i] != "predicted" else "predicted")
                   for j in JOINT_ROLES)
        if js[0] == "none":
            est[i, 0] = np.nan
        if js[1] == "none":
            est[i, 1] = np.nan
        tr.frames.append(i)
        tr.t.append(float(i))
        tr.status.append(status[i])
        tr.joint_status.append(js)
        tr.joints.append(tuple(est[i]))
        for m in ("base", "elbow", "tip"):
            r = reasons.get(i, {}).get(m)
            tr.marker_status.setdefault(m, []).append("measured" if r is None else "lost")
            tr.marker_reason.setdefault(m, []).append(r or "")
    _, tip = forward_kinematics(est[:, 0], est[:, 1], L)
    tr.tip = [tuple(x) for x in tip]
    a = tr.arrays()
    if not has_encoders:
        enc = np.full_like(enc, np.nan)
    s = summarize(pipeline, a["status"], a["joints"], a["tip"], enc, L, joint_status=a["joint_status"])
    jg = {j: tuple(joint_gaps(tr, j, ROLES)) for j in JOINT_ROLES}
    return ReportRow(session, pipeline, s, tuple(trace_gaps(tr)), has_encoders, joint_gaps=jg)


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
    assert r0["joint1_deg"]["n"] == 10 and r0["joint2_deg"]["n"] == 8  # the tip was lost twice
    (g,) = r0["gaps"]
    got = (g["first"], g["last"], g["length"], g["cause"], g["missing"])
    assert got == (3, 4, 2, "outside view", ["tip"])
    assert r0["gap_frames_by_cause"] == {"outside view": 2}
    assert d["rows"][1]["gaps"] == []


def test_the_paper_mean_is_signed_and_matches_the_hand_numbers(rows):
    s = rows[0].summary
    # Joint 1 needs no tip: measured in all 10 frames; joint 2 in the 8 with the tip.
    j1 = np.array([1.0, 2.0, 3.0, 0, 0, 1.0, 2.0, 1.5, 0.5, 2.5])
    assert s.joint1.mean == pytest.approx(j1.mean()) and s.joint1.std == pytest.approx(j1.std(ddof=1))
    measured = [0, 1, 2, 5, 6, 7, 8, 9]
    j2 = np.array([-2.0, -1.0, 0.0, 0, 0, 1.0, 2.0, -0.5, 0.5, 1.0])[measured]
    assert s.joint2.mean == pytest.approx(j2.mean()) and s.joint2.n == 8 and s.tip_mm.n == 8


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
    # errors and tip: a row per pipeline; coverage: joint 1, joint 2 and both per pipeline
    assert len(table_lines) == 2 * (2 + len(rows)) + 2 + 3 * len(rows)
    blocks = [table_lines[:5], table_lines[5:10], table_lines[10:]]
    for part in blocks:
        counts = {x.count("|") - x.count("\\|") for x in part}
        assert len(counts) == 1
    assert "- exp-i / paper-kf\n  - joint 1: no gaps\n  - joint 2: 1 gap(s), 2 frame(s)" in md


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


def test_each_joint_has_its_own_coverage_and_gaps():
    """The tip out of view is joint 2's gap; a lost elbow is both joints'."""
    status = ["measured"] * 3 + ["none"] * 2 + ["measured"] * 5
    reasons = {3: {"tip": "outside-view: predicted at (500, -20)"},
               4: {"tip": "outside-view: x", "elbow": "rejected-geometry: off by 40 mm"}}
    r = make_row("exp-i", "default", np.zeros((10, 2)), status, reasons)
    assert r.summary.joint1.n == 9 and r.summary.joint2.n == 8
    assert r.coverage_of("joint1").fraction == pytest.approx(0.9)
    assert r.coverage_of("joint2").fraction == pytest.approx(0.8) == r.summary.coverage
    (g1,) = r.gaps_of("joint1")
    assert (g1.first, g1.last, g1.cause, g1.missing) == (4, 4, "rejected by geometry", ("elbow",))
    (g2,) = r.gaps_of("joint2")
    assert (g2.first, g2.last, g2.cause) == (3, 4, "outside view")
    text = format_text([r])
    assert "joint 1: 1 gap(s), 1 frame(s)\n    frame 4: rejected by geometry; missing elbow" in text
    assert "joint 2: 1 gap(s), 2 frame(s)\n    frames 3-4 (2): outside view" in text
    cov = [x for x in text.splitlines() if x.startswith("exp-i    default   ") and x.split()[2]
           in ("joint1", "joint2", "both")]
    assert [x.split()[2] for x in cov] == ["joint1", "joint2", "both"]
    assert "90.0%" in cov[0] and "rejected by geometry 1" in cov[0]
    got = next(csv.DictReader(io.StringIO(format_csv([r]))))
    assert float(got["joint1_coverage"]) == pytest.approx(0.9) and got["joint1_gaps"] == "1"
    assert got["joint1_gap_list"] == "4 rejected by geometry"
    assert got["joint2_gap_list"] == got["gap_list"] == "3-4 outside view"
    assert got["joint1_n"] == "9" and got["joint2_n"] == "8"
    j = json.loads(format_json([r]))["rows"][0]["joints"]
    assert j["joint1"]["measured"] == 9 and j["joint1"]["gaps"][0]["missing"] == ["elbow"]
    assert j["joint2"]["gap_frames_by_cause"] == {"outside view": 2}


def test_encoder_offsets_in_every_format():
    from dataclasses import replace

    from scara_view.evaluation.encoder_alignment import Alignment

    status = ["measured"] * 10
    raw = make_row("exp-i", "default", np.tile([2.0, -1.5], (10, 1)), status)
    corrected = make_row("exp-i", "default", np.zeros((10, 2)), status)
    est = Alignment(np.radians([2.0, -1.5]), 0.151, np.radians([0.01, 0.02]), 0.002, True, True,
                    np.array([10, 10]), np.array([0.04, 0.05]))
    still = Alignment(np.radians([2.0, -1.5]), 0.0, np.radians([0.01, 0.02]), float("nan"), True,
                      False, np.array([10, 10]), np.array([0.04, 0.05]),
                      time_note="the arm did not move")
    applied = Alignment(np.zeros(2), 0.151)
    r = replace(raw, estimate=est, applied=applied, applied_from=("none", "auto from default"),
                raw=raw.summary, corrected=corrected.summary)
    r2 = replace(r, pipeline="other", estimate=still)
    text = format_text([r, r2])
    line = next(x for x in text.splitlines() if x.startswith("exp-i    default") and "+2.000" in x)
    assert line.split()[2:8] == ["+2.000", "0.010", "-1.500", "0.020", "+0.1510", "0.0020"]
    assert "exp-i: the tables above apply angle offset none, time offset +0.1510 s (auto from " \
           "default)" in text
    assert "exp-i / other: time offset not estimated: the arm did not move" in text
    other = next(x for x in text.splitlines() if x.startswith("exp-i    other") and "+2.000" in x)
    assert other.split()[6:8] == ["-", "-"]
    got = list(csv.DictReader(io.StringIO(format_csv([r, r2]))))
    assert float(got[0]["encoder_time_offset_s"]) == pytest.approx(0.151)
    assert got[1]["encoder_time_offset_s"] == "" and got[0]["applied_time_offset_from"] == \
        "auto from default"
    assert float(got[0]["raw_joint1_mae_deg"]) == pytest.approx(2.0)
    assert float(got[0]["corrected_joint1_mae_deg"]) == pytest.approx(0.0, abs=1e-9)
    j = json.loads(format_json([r, r2]))["rows"]
    assert j[0]["encoder_offset_deg"] == {"joint1": pytest.approx(2.0), "joint2": pytest.approx(-1.5)}
    assert j[0]["encoder_time_offset_s"] == pytest.approx(0.151)
    assert j[1]["encoder_time_offset_s"] is None
    assert j[1]["encoder_offsets"]["notes"]["time"] == "the arm did not move"
    assert j[0]["encoder_offsets"]["applied"]["time_from"] == "auto from default"
    assert j[0]["errors_raw"]["joint2_deg"]["mae"] == pytest.approx(1.5)
    md = format_markdown([r, r2])
    assert "**Encoder offsets, estimated per pipeline" in md
