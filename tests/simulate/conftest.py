"""Fixtures: small simulated sessions, written once per test session."""

from __future__ import annotations

import pytest

from scara_view.simulate import write_session


@pytest.fixture(scope="session")
def sim_session(tmp_path_factory):
    """Experiment i, 10 frames at 480x360, truth calibration, distractors."""
    out = tmp_path_factory.mktemp("sim") / "exp-i"
    return write_session(out, experiment="i", n_frames=10, size=(480, 360), seed=3,
                         distractors=True, calibration="truth", n_intrinsics=2)
