"""Where recordings go: a file by default, a loopback-only web viewer with --serve."""

import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import click
import pytest
import rerun as rr

from scara_view.rerun_log.sinks import Output, open_recording

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo"


def test_default_sink_is_the_file_named(tmp_path):
    path = tmp_path / "default.rrd"
    said = []
    with open_recording(Output(), recording_name="t", default_path=path, echo=said.append) as rec:
        rec.log("x", rr.Scalars([1.0]))
    assert path.is_file() and path.stat().st_size > 0
    assert any(str(path) in s and "rerun " in s for s in said)


def test_a_viewer_option_alone_writes_no_file(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(click.ClickException, match="display"):
        with open_recording(Output(spawn=True), recording_name="t",
                            default_path=tmp_path / "no.rrd"):
            pass
    assert not (tmp_path / "no.rrd").exists()


def _listeners() -> set[tuple[str, int]]:
    out = set()
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(name).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            if state == "0A":  # LISTEN
                host, port = local.split(":")
                out.add((host, int(port, 16)))
    return out


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc")
def test_serve_listens_on_loopback_only_and_stops_with_the_command():
    proc = subprocess.Popen(
        [sys.executable, "-m", "scara_view", "replay", str(DEMO), "--frames", "0:2", "--no-images",
         "--serve"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        cwd=DEMO.parent.parent)
    try:
        url = None
        deadline = time.time() + 60
        while time.time() < deadline and url is None:
            line = proc.stdout.readline()
            m = re.search(r"web viewer: (\S+)", line)
            if m:
                url = m.group(1)
        assert url, "no viewer address printed"
        ports = [int(p) for p in re.findall(r"127\.0\.0\.1:(\d+)", url)]
        assert len(ports) == 2
        listening = _listeners()
        for port in ports:
            hosts = {h for h, p in listening if p == port}
            assert hosts == {"0100007F"}, (port, hosts)  # 127.0.0.1, nothing on 0.0.0.0
        while "serving on 127.0.0.1" not in proc.stdout.readline():
            pass
        proc.send_signal(signal.SIGTERM)
        proc.wait(20)
        time.sleep(0.5)
        for port in ports:
            with socket.socket() as s:
                assert s.connect_ex(("127.0.0.1", port)) != 0, f"viewer still up on {port}"
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
