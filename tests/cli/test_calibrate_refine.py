"""``scara-view calibrate SESSION --refine-plane`` on a small simulated experiment iii."""

import numpy as np
import pytest
from click.testing import CliRunner

from scara_view.cli.main import cli
from scara_view.geometry import PlaneHomography
from scara_view.pipeline.replay import build_pipelines, replay
from scara_view.pipeline.spec import parse_pipeline
from scara_view.session import Session
from scara_view.session.calibration_files import read_plane, write_plane
from scara_view.simulate import write_session
from scara_view.simulate.rig import Rig


@pytest.fixture(scope="module")
def exp_iii(tmp_path_factory):
    """640x480, 14 frames, the true lens; the plane as if its offset were 10 mm wrong."""
    root = write_session(tmp_path_factory.mktemp("sim") / "exp-iii", experiment="iii", n_frames=14,
                         size=(640, 480), calibration="truth", n_intrinsics=0, seed=2)
    write_plane(root / "calibration" / "plane.yaml", PlaneHomography(Rig().world_to_normalized(-10.0)))
    return root


def _tip_error_mm(root, pipeline="contour+kalman"):
    """The tip's error as the plane maps the markers (contour+kalman), or from the joints."""
    s = Session(root)
    res = replay(s, build_pipelines(s, [parse_pipeline(pipeline)]))
    a = res.traces[0].arrays()
    from scara_view.evaluation.errors import tip_error_mm

    ok = a["status"] == "measured"
    return np.abs(tip_error_mm(a["tip"][ok], res.encoder[ok], (350.0, 260.0)))


def run(*args):
    return CliRunner().invoke(cli, ["calibrate", *map(str, args)], catch_exceptions=False)


def test_refine_plane_puts_the_tip_back_within_a_millimetre(exp_iii):
    plane_file = exp_iii / "calibration" / "plane.yaml"
    before = _tip_error_mm(exp_iii)
    assert np.mean(before) > 15
    # The joint-space tracker's tip is forward kinematics of its angles: less hurt, still off.
    assert np.mean(_tip_error_mm(exp_iii, "contour+joints")) > 3
    r = run(exp_iii, "--refine-plane", "-q")
    assert r.exit_code == 0, r.output
    assert "before (RMS / max)" in r.output and "not written" in r.output and "--force" in r.output
    assert read_plane(plane_file) == PlaneHomography(Rig().world_to_normalized(-10.0))  # untouched
    r = run(exp_iii, "--refine-plane", "--force", "-q")
    assert r.exit_code == 0, r.output
    assert f"wrote {plane_file}" in r.output
    after = _tip_error_mm(exp_iii)
    assert np.mean(after) < 1.0, after
    assert np.mean(_tip_error_mm(exp_iii, "contour+joints")) < 1.0


def test_use_encoders_and_friendly_errors(exp_iii, tmp_path):
    r = run(exp_iii, "--use-encoders")
    assert r.exit_code == 2 and "--refine-plane" in r.output
    bare = tmp_path / "bare"
    write_session(bare, experiment="iii", n_frames=2, size=(96, 72), n_intrinsics=0)
    r = run(bare, "--refine-plane")
    assert r.exit_code == 2 and "camera.yaml" in r.output and "Traceback" not in r.output
    r = run(exp_iii, "--refine-plane", "--use-encoders", "-q")
    assert r.exit_code == 0, r.output
    assert "from the encoders" in r.output
