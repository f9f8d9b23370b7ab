"""Where a recording goes: a ``.rrd`` file by default, or a viewer.

Every command that logs (``replay``, ``compare``, ``calibrate``) takes the same
options through `output_options` and opens its recording with
`open_recording`. ``--serve`` starts the ``rerun`` binary bound to 127.0.0.1:
the SDK's own ``serve_grpc`` / ``serve_web_viewer`` bind every interface.
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import click
import rerun as rr

APP_ID = "scara-view"


@dataclass
class Output:
    """The user's choice of sinks (from the command line)."""

    save: Path | None = None
    spawn: bool = False
    connect: str | None = None
    serve: bool = False

    def any_viewer(self) -> bool:
        return self.spawn or self.connect is not None or self.serve


def output_options(fn):
    """Click options ``--save / --spawn / --connect / --serve``, passed on as ``output=Output``."""

    @click.option("--save", "save", type=click.Path(dir_okay=False, path_type=Path),
                  help="Write the recording to this .rrd file (default: ./<session folder>-<command>.rrd,"
                       " unless a viewer option is given).")
    @click.option("--spawn", is_flag=True,
                  help="Open a native Rerun viewer (needs a display).")
    @click.option("--connect", "connect", metavar="URL",
                  help="Stream to a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy.")
    @click.option("--serve", is_flag=True,
                  help="Serve a web viewer on 127.0.0.1 and keep it up until Ctrl-C.")
    @functools.wraps(fn)
    def wrapper(*args, save, spawn, connect, serve, **kwargs):
        return fn(*args, output=Output(save, spawn, connect, serve), **kwargs)

    return wrapper


def has_display() -> bool:
    """True when a native viewer window can open here."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _rerun_exe() -> str:
    exe = shutil.which("rerun") or os.path.join(os.path.dirname(sys.executable), "rerun")
    if not os.path.exists(exe):
        raise OutputError("the 'rerun' viewer binary is not installed (pip install rerun-sdk)")
    return exe


def _start_local_server() -> tuple[subprocess.Popen, str, str]:
    """Start ``rerun --serve-web`` on 127.0.0.1; return (process, grpc url, web url)."""
    grpc_port, web_port = _free_port(), _free_port()
    proc = subprocess.Popen(
        [_rerun_exe(), "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc_port),
         "--web-viewer-port", str(web_port)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )
    deadline = time.time() + 20
    while time.time() < deadline:
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", grpc_port), 0.2):
            break
        if proc.poll() is not None:
            raise OutputError("the rerun web viewer failed to start")
        time.sleep(0.2)
    grpc = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
    return proc, grpc, f"http://127.0.0.1:{web_port}/?url={grpc}"


def _stop_server(proc: subprocess.Popen) -> None:
    """Stop the viewer and its children (it runs in its own process group)."""
    if proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(5)
    except (ProcessLookupError, PermissionError):
        pass
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)


class OutputError(click.ClickException):
    """A recording that cannot go where it was asked to; one line, exit status 2."""

    exit_code = 2


def default_rrd(session_root, command: str) -> Path:
    """``./<session folder>-<command>.rrd``: named after the folder, which is unique on disk.

    (Manifest names are not: every ``simulate -e i`` session is called
    ``sim-i``, and two replays would write over each other.)
    """
    name = Path(session_root).resolve().name or "session"
    return Path.cwd() / f"{name}-{command}.rrd"


@contextlib.contextmanager
def open_recording(output: Output, *, recording_name: str, default_path: Path,
                   blueprint=None, echo=click.echo):
    """Open a recording stream on the chosen sinks.

    Parameters
    ----------
    output : Output
        From `output_options`.
    recording_name : str
        Shown in the viewer (the session name and command).
    default_path : Path
        The ``.rrd`` written when no sink is chosen.
    blueprint : rerun.blueprint.Blueprint, optional
        Default layout; it reaches files and viewers alike.

    Yields
    ------
    rerun.RecordingStream
    """
    if output.spawn and not has_display():
        raise OutputError(
            "--spawn needs a display and there is none here (no DISPLAY); "
            "use --save FILE.rrd and open it elsewhere with `rerun FILE.rrd`, or --serve"
        )
    rec = rr.RecordingStream(APP_ID, recording_id=None)
    rec.send_recording_name(recording_name)
    sinks = []
    path = output.save or (None if output.any_viewer() else default_path)
    replaced = False
    if path is not None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        replaced = path.exists()
        sinks.append(rr.FileSink(str(path)))
    server = None
    if output.serve:
        server, grpc, web = _start_local_server()
        atexit.register(_stop_server, server)
        # A SIGTERM (kill, a CI timeout) must stop the viewer too, not orphan it.
        signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
        sinks.append(rr.GrpcSink(grpc))
        echo(f"web viewer: {web}")
    if output.connect:
        sinks.append(rr.GrpcSink(output.connect))
    if output.spawn:
        rr.spawn(connect=False, recording=rec)
        sinks.append(rr.GrpcSink())
    rr.set_sinks(*sinks, default_blueprint=blueprint, recording=rec)
    ok = False
    try:
        yield rec
        ok = True
    finally:
        rec.flush()
        if path is not None and ok:
            what = "replaced" if replaced else "wrote"
            echo(f"{what} {path}  (open it with: rerun {path})")
        if server is not None:
            try:
                if ok:
                    echo("serving on 127.0.0.1; press Ctrl-C to stop")
                    server.wait()
            except KeyboardInterrupt:
                pass
            finally:
                rec.disconnect()  # before the server goes, so nothing is sent to a closed port
                _stop_server(server)
        else:
            rec.disconnect()
