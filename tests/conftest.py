"""Shared fixtures: sessions written by hand to the contract (see `scara_view.session.handmade`)."""

from __future__ import annotations

import pytest

from scara_view.session import handmade


@pytest.fixture
def make_session(tmp_path):
    """Factory ``make_session(name="sess", **kw) -> Path``: a hand-written session in tmp_path.

    Keywords are those of `scara_view.session.handmade.write_session` (``n``,
    ``names``, ``fps``, ``video``, ``frames_csv``, ``encoders_csv``,
    ``annotations_csv``, ``calibration``, ``manifest``, ``extra``). Skips the
    test when this OpenCV cannot write the video codec.
    """

    def make(name="sess", **kw):
        try:
            return handmade.write_session(tmp_path / name, **kw)
        except RuntimeError as e:
            pytest.skip(str(e))

    return make


@pytest.fixture
def hand_session(make_session):
    """A minimal valid session: the contract manifest, 5 PNG frames at 2 fps."""
    return make_session()
