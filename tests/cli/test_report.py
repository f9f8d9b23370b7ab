"""``scara-view report`` on small simulated sessions (480x360, 12 frames)."""

import csv
import io
import json
import shutil

import pytest
from click.testing import CliRunner

from scara_view.cli.main import cli
from scara_view.simulate import write_session

W, H = 480, 360


@pytest.fixture(scope="module")
def exp_i(tmp_path_factory):
    return write_session(tmp_path_factory.mktemp("sim") / "exp-i", experiment="i", n_frames=12,
                         size=(W, H), calibration="truth", n_intrinsics=0, seed=0)


@pytest.fixture(scope="module")
def exp_i_960(tmp_path_factory):
    # At 480x360 the tip is about 8 px across and the contour detector misses it now and then
    # while it is in view (rejected size/shape, depending on the seed); at 960x720 it is found
    # wherever it is in view, so this session tests the gap analysis, not the detector's limits.
    return write_session(tmp_path_factory.mktemp("sim") / "exp-i-960", experiment="i", n_frames=20,
                         size=(2 * W, 2 * H), calibration="truth", n_intrinsics=0, seed=0)


def run(*args):
    r = CliRunner().invoke(cli, ["report", *map(str, args)], catch_exceptions=False)
    return r


def truth_rows(session):
    with open(session / "truth" / "frames.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_acceptance_out_of_view_gaps_on_experiment_i(exp_i_960):
    """Gaps exactly where the tip leaves the view, cause 'outside view', none elsewhere (default)."""
    r = run(exp_i_960, "--preset", "default", "--format", "json")
    assert r.exit_code == 0, r.output
    (row,) = json.loads(r.stdout)["rows"]
    truth = truth_rows(exp_i_960)
    w, h = 2 * W, 2 * H
    invisible = {int(t["frame"]) for t in truth if t["visible_tip"] == "0"}
    # A tip whose centre is in view but whose disc is cut by the image edge may be missed too.
    cut = set()
    for t in truth:
        u, v, rad = float(t["u_tip"]), float(t["v_tip"]), float(t["radius_px_tip"])
        if u - rad < -0.5 or v - rad < -0.5 or u + rad > w - 0.5 or v + rad > h - 0.5:
            cut.add(int(t["frame"]))
    assert invisible, "experiment i must take the tip out of view"
    gap_frames = set()
    for g in row["gaps"]:
        frames = set(range(g["first"], g["last"] + 1))
        gap_frames |= frames
        assert g["cause"] == "outside view", g
        assert frames & invisible, f"gap {g} where the tip is in view"
        assert "tip" in g["missing"] and "tip" in g["out_of_view"]
    assert invisible <= gap_frames
    assert gap_frames <= invisible | cut
    assert row["coverage"] == pytest.approx(1 - len(gap_frames) / len(truth))


def test_text_report_has_the_tables_and_a_row_per_pipeline(exp_i):
    r = run(exp_i, "--preset", "default", "--preset", "paper-kf")
    assert r.exit_code == 0, r.output
    out = r.stdout
    for title in ("Joint-angle error, degrees", "End-effector position error, mm", "Coverage and gaps",
                  "Gaps (runs of frames"):
        assert title in out
    assert out.count("sim-i    paper-kf") == 3 and out.count("sim-i    contour+kalman") == 3
    assert "outside view" in out
    assert "report sim-i" in r.stderr  # the progress bar goes to stderr


def test_csv_and_json_files_parse_back(exp_i, tmp_path):
    r = run(exp_i, "--preset", "default", "-o", tmp_path / "r.csv")
    assert r.exit_code == 0, r.output
    (row,) = list(csv.DictReader(io.StringIO((tmp_path / "r.csv").read_text())))
    assert row["pipeline"] == "contour+kalman" and 0 < float(row["coverage"]) < 1
    # the code gets -0.10 deg (MAE 0.27) and 1.8 mm on these 9 measured frames of 480x360
    assert abs(float(row["joint1_mean_deg"])) < 0.3 and float(row["joint1_mae_deg"]) < 0.5
    assert float(row["tip_mean_mm"]) < 3.0 and int(row["tip_n"]) == int(row["measured"]) == 9
    r = run(exp_i, "--preset", "default", "--format", "json", "-o", tmp_path / "r.txt")
    assert r.exit_code == 0, r.output
    d = json.loads((tmp_path / "r.txt").read_text())
    assert d["rows"][0]["joint1_deg"]["mean"] == pytest.approx(float(row["joint1_mean_deg"]))


def test_frames_option_limits_the_replay(exp_i):
    r = run(exp_i, "--preset", "default", "--frames", "0:5", "--format", "json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["rows"][0]["frames"] == 5


def test_plots_are_written(exp_i, tmp_path):
    pytest.importorskip("matplotlib")
    r = run(exp_i, "--preset", "default", "--plots", tmp_path / "plots", "--format", "csv")
    assert r.exit_code == 0, r.output
    pngs = sorted(p.name for p in (tmp_path / "plots" / "sim-i").glob("*.png"))
    assert pngs == ["contour-kalman-errors.png", "contour-kalman-joints.png"]
    assert all((tmp_path / "plots" / "sim-i" / p).read_bytes()[:4] == b"\x89PNG" for p in pngs)


def test_several_sessions_make_one_table(exp_i, tmp_path):
    other = tmp_path / "again"
    shutil.copytree(exp_i, other)  # same manifest name: rows are told apart by folder name
    r = run(exp_i, other, "--preset", "default", "--format", "csv")
    assert r.exit_code == 0, r.output
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    assert [x["session"] for x in rows] == ["exp-i", "again"]
    assert rows[0]["joint1_mean_deg"] == rows[1]["joint1_mean_deg"]


def test_a_session_without_encoders_reports_coverage_and_gaps(exp_i, tmp_path):
    s = tmp_path / "noenc"
    shutil.copytree(exp_i, s)
    (s / "encoders.csv").unlink()
    r = run(s, "--preset", "default")
    assert r.exit_code == 0, r.output
    assert "no encoders.csv" in r.stderr
    assert "Joint-angle error" not in r.stdout and "Coverage and gaps" in r.stdout
    assert "gap(s)" in r.stdout


def test_a_session_without_calibration_says_to_calibrate(exp_i, tmp_path):
    s = tmp_path / "nocal"
    shutil.copytree(exp_i, s)
    for f in (s / "calibration").glob("*.yaml"):
        f.unlink()
    r = run(s, "--preset", "default")
    assert r.exit_code == 2
    assert "scara-view calibrate" in r.output and "camera.yaml" in r.output


def test_an_unknown_pipeline_lists_the_valid_names(exp_i):
    r = run(exp_i, "-p", "nosuch+kalman")
    assert r.exit_code == 2 and "available" in r.output
