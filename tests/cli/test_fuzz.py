"""Hostile and broken sessions through the real commands: a one-line error or a skipped frame,
never a traceback, never a hang, never a recording that stops half-way without saying why.

Each example breaks one to three files of a small valid session (`hostile`) and runs one
command in-process. CI runs a few examples per command; the long mode runs thousands::

    SCARA_VIEW_FUZZ_EXAMPLES=1000 pytest -q tests/cli/test_fuzz.py

(failures print the mutations that caused them; Hypothesis shrinks them first).
"""

from __future__ import annotations

import csv
import re
import signal
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hostile import base_session, copy_session, examples, long_mode, mutations, session_files
from scara_view.cli.main import cli

#: Seconds one command may take on a 4-frame 64x48 session before it counts as a hang.
HANG_S = 30

EXIT = {"info": (0, 1, 2), "replay": (0, 2), "compare": (0, 2), "report": (0, 2),
        "calibrate": (0, 2)}


class Hang(BaseException):
    """Raised by the alarm: the command did not finish in `HANG_S` seconds."""


def _alarm(*_):
    raise Hang(f"no result after {HANG_S} s")


@pytest.fixture(scope="module")
def bases(tmp_path_factory):
    d = tmp_path_factory.mktemp("bases")
    return {"folder": base_session(d / "folder"), "video": base_session(d / "video", video=True)}


FUZZ = settings(max_examples=examples(), deadline=None, derandomize=not long_mode(),
                database=None if not long_mode() else settings.default.database,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                       HealthCheck.data_too_large])


def run(command: str, root: Path, out: Path):
    args = {"info": ["info", str(root)],
            "replay": ["replay", str(root), "--save", str(out / "r.rrd"), "--export",
                       str(out / "e.csv")],
            "compare": ["compare", str(root), "--save", str(out / "c.rrd"), "--no-images"],
            "report": ["report", str(root), "--preset", "paper-kf", "--preset", "paper-pf"],
            "calibrate": ["calibrate", str(root), "--force", "--no-log", "-q"]}[command]
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(HANG_S)
    try:
        return CliRunner().invoke(cli, args)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def check(command: str, res, root: Path, out: Path, touched: set[str]) -> None:
    """What every command owes the user on any input."""
    text = res.output
    assert not isinstance(res.exception, Hang), f"{command} hung"
    assert res.exception is None or isinstance(res.exception, SystemExit), (
        f"{command} raised {type(res.exception).__name__}: {res.exception}\n{text}")
    assert "Traceback" not in text, text
    assert res.exit_code in EXIT[command], (res.exit_code, text)
    if res.exit_code == 2:
        last = text.strip().splitlines()[-1]
        assert last.startswith("Error: "), text
        # The line names what is at fault: one of the broken files, or its folder.
        assert any(name in last for name in touched), (touched, last)
    if command == "replay" and res.exit_code == 0:
        rows = list(csv.DictReader((out / "e.csv").open(encoding="utf-8")))
        n = int(re.search(r"(\d+) frames in", text).group(1))
        assert [int(r["frame"]) for r in rows] == list(range(n))  # every frame, in order
        assert (out / "r.rrd").is_file() and not (out / "r.rrd.partial").exists()
        skipped = {int(i) for i in re.findall(r"frame (\d+) skipped: \S", text)}
        unreadable = {int(r["frame"]) for r in rows if "frame-unreadable" in
                      (r["reason_base"] + r["reason_elbow"] + r["reason_tip"])}
        assert unreadable <= skipped  # every frame that could not be read is said so


def _touched(mutated) -> set[str]:
    names = set()
    for m in mutated:
        p = Path(m.file)
        names |= {p.name, *(q.name for q in p.parents if q.name)}
    names.add("session.toml")  # a frame or photo gone can surface as a manifest problem
    return names


def _fuzz(command, bases, tmp_path_factory, data):
    kind = data.draw(st.sampled_from(["folder", "video"]) if command != "calibrate"
                     else st.just("folder"), label="session")
    src = bases[kind]
    mutated = data.draw(mutations(session_files(src)), label="mutations")
    work = tmp_path_factory.mktemp("fuzz")
    root = copy_session(src, work / "s")
    for m in mutated:
        m.apply(root)
    res = run(command, root, work)
    check(command, res, root, work, _touched(mutated) | {root.name})


@FUZZ
@given(data=st.data())
def test_info(bases, tmp_path_factory, data):
    _fuzz("info", bases, tmp_path_factory, data)


@FUZZ
@given(data=st.data())
def test_replay(bases, tmp_path_factory, data):
    _fuzz("replay", bases, tmp_path_factory, data)


@settings(FUZZ, max_examples=max(1, examples() // 3))
@given(data=st.data())
def test_compare(bases, tmp_path_factory, data):
    _fuzz("compare", bases, tmp_path_factory, data)


@settings(FUZZ, max_examples=max(1, examples() // 3))
@given(data=st.data())
def test_report(bases, tmp_path_factory, data):
    _fuzz("report", bases, tmp_path_factory, data)


@FUZZ
@given(data=st.data())
def test_calibrate(bases, tmp_path_factory, data):
    _fuzz("calibrate", bases, tmp_path_factory, data)


def test_the_base_sessions_are_valid(bases, tmp_path):
    """Without a mutation every command succeeds: the fuzz tests start from good input."""
    for kind, root in bases.items():
        for command in ("info", "replay", "compare", "report"):
            res = run(command, root, tmp_path)
            assert res.exit_code == 0, (kind, command, res.output)
