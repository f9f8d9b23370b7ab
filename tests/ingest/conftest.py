"""Fixtures: real bags of a few frames of sessions/demo, written once per test run."""

from __future__ import annotations

from pathlib import Path

import pytest

from ._bagwriter import KINDS, write_bag

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo"
N_FRAMES = 4


@pytest.fixture(scope="session")
def demo() -> Path:
    return DEMO


@pytest.fixture(scope="session")
def bags(tmp_path_factory) -> dict[str, Path]:
    """``{kind: bag}`` for ROS 1, ROS 2 sqlite3 and ROS 2 MCAP: 4 demo frames, CompressedImage."""
    root = tmp_path_factory.mktemp("bags")
    return {kind: write_bag(DEMO, root, kind, frames=N_FRAMES, name=f"demo_{kind}")
            for kind in KINDS}
