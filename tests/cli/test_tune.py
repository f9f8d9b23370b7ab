"""`scara-view tune` as a user runs it: what it prints, --write, and one-line errors."""

from __future__ import annotations

import sys
from pathlib import Path

import rerun as rr
from click.testing import CliRunner
from rerun.chunk import RrdReader

from scara_view.cli.main import cli

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "data" / "real"))
import compose  # noqa: E402


def test_without_write_prints_the_toml_and_changes_nothing(tmp_path):
    s = compose.write_session(tmp_path / "desk", calibrated=False)
    before = (s / "session.toml").read_bytes()
    rrd = tmp_path / "t.rrd"
    r = CliRunner().invoke(cli, ["tune", str(s), "--save", str(rrd)])
    assert r.exit_code == 0, r.output
    assert (s / "session.toml").read_bytes() == before
    assert not (s / "session.toml.bak").exists()
    out = r.stdout
    assert "tip: 3 of 3 clicked sphere(s) found" in out
    assert "before:" in out and "after:" in out and "% of the background" in out
    assert "with --write would read:" in out and "diameter_px = [" in out
    assert "# the ball" in out and "# red wraps hue" in out  # comments stay
    entities = RrdReader(rrd).store().schema().entity_paths()
    for e in ("/tune/frame/image", "/tune/frame/clicks", "/tune/frame/spheres",
              "/tune/frame/tip/before", "/tune/frame/tip/after", "/tune/hist/tip/h/marker",
              "/tune/hist/tip/v/background", "/tune/hist/tip/s/new", "/tune/summary"):
        assert e in entities, e


def test_write_and_point(tmp_path):
    s = compose.write_session(tmp_path / "desk", calibrated=True, clicked=(0,))
    uv, _ = compose.truth()
    pts = [f"{i}:tip:{uv[i, 0]:.1f},{uv[i, 1]:.1f}" for i in (5, 9)]
    r = CliRunner().invoke(cli, ["tune", str(s), "--write", "--save", str(tmp_path / "t.rrd"),
                                 "--point", pts[0], "--point", pts[1]])
    assert r.exit_code == 0, r.output
    assert "3 click(s) of tip in 3 frame(s)" in r.output
    assert (s / "session.toml.bak").is_file() and "wrote" in r.stdout
    from scara_view.session import load_manifest

    tip = load_manifest(s).marker("tip")
    assert tip.diameter_px is not None and tip.diameter_px[0] < 50 < tip.diameter_px[1]
    assert load_manifest(s).marker("base").diameter_px is None  # not clicked: unchanged


def test_one_line_errors(tmp_path):
    s = compose.write_session(tmp_path / "desk", calibrated=False, clicked=())
    r = CliRunner().invoke(cli, ["tune", str(s)])
    assert r.exit_code == 2 and "no clicks to learn from" in r.output
    assert "Traceback" not in r.output
    r = CliRunner().invoke(cli, ["tune", str(s), "--point", "3:wrist:1,2"])
    assert r.exit_code == 2 and "unknown marker 'wrist'" in r.output
    r = CliRunner().invoke(cli, ["tune", str(s), "--point", "3:tip:700,20", "--save",
                                 str(tmp_path / "t.rrd")])
    assert r.exit_code == 2 and "no marker could be learnt" in r.output
    assert "outside the 640x480 frame" in r.output


def test_logging_is_valid_in_strict_mode(tmp_path):
    from scara_view.session.session import Session
    from scara_view.tune.log import TuneLogger
    from scara_view.tune.run import gather_clicks, tune_session

    s = Session(compose.write_session(tmp_path / "desk", calibrated=False))
    rr.set_strict_mode(True)
    try:
        rec = rr.RecordingStream("test-tune")
        mem = rr.memory_recording(recording=rec)
        logger = TuneLogger(rec)
        result = tune_session(s, gather_clicks(s), on_frame=logger.on_frame)
        logger.finish(result)
        rec.flush()
        assert len(mem.drain_as_bytes()) > 10_000  # three frames, masks and plots
    finally:
        rr.set_strict_mode(False)


def test_frames_selects_the_annotated_frames(tmp_path):
    s = compose.write_session(tmp_path / "desk", calibrated=False)
    r = CliRunner().invoke(cli, ["tune", str(s), "--frames", "0:7", "--save",
                                 str(tmp_path / "t.rrd")])
    assert r.exit_code == 0, r.output
    assert "2 click(s) of tip in 2 frame(s)" in r.output  # frames 0 and 6 of 0, 6, 11
    r = CliRunner().invoke(cli, ["tune", str(s), "--frames", "20:30"])
    assert r.exit_code == 2 and "15 frames" in r.output
