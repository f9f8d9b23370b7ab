from click.testing import CliRunner

from scara_view.cli.main import cli
from scara_view.session import Session


def test_simulate_command_writes_a_session(tmp_path):
    out = tmp_path / "s"
    r = CliRunner().invoke(cli, ["simulate", str(out), "-e", "ii", "-n", "3", "--size", "96x72",
                                 "--intrinsics-photos", "1", "--calibration", "truth"])
    assert r.exit_code == 0, r.output
    assert "3 frames" in r.output
    s = Session(out)
    assert len(s) == 3 and s.camera is not None


def test_simulate_errors_are_one_line(tmp_path):
    out = tmp_path / "s"
    out.mkdir()
    (out / "x").write_text("")
    r = CliRunner().invoke(cli, ["simulate", str(out), "-n", "2", "--size", "64x48"])
    assert r.exit_code == 2
    assert "--force" in r.output and "Traceback" not in r.output
    r = CliRunner().invoke(cli, ["simulate", str(tmp_path / "t"), "--size", "big"])
    assert r.exit_code == 2 and "WIDTHxHEIGHT" in r.output
