"""Stop a long job at a frame boundary on Ctrl-C or SIGTERM, keeping what was done.

A replay of hours of frames must not throw its work away when it is
interrupted. Inside `stop_on_signals` the first SIGINT (Ctrl-C) or SIGTERM
only sets a `StopFlag`; the job checks it between frames, finishes the frame
it is on, flushes its recording and export, and the command exits with the
conventional status (130 for SIGINT, 143 for SIGTERM). A second signal while
stopping raises `KeyboardInterrupt` at once, for a job that is stuck.
"""

from __future__ import annotations

import contextlib
import signal
import threading

#: Exit status of a command stopped by a signal: 128 + the signal number.
EXIT_STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143}


class StopFlag:
    """Set when a job was asked to stop; tells which signal asked.

    Call it (``flag()``) to read it, as a job's ``should_stop`` callback.
    """

    def __init__(self):
        self._event = threading.Event()
        self.signum: int | None = None

    def set(self, signum: int | None = None) -> None:
        if self.signum is None:
            self.signum = signum
        self._event.set()

    def __call__(self) -> bool:
        return self._event.is_set()

    @property
    def requested(self) -> bool:
        return self._event.is_set()

    @property
    def exit_status(self) -> int:
        """130 after SIGINT, 143 after SIGTERM, 1 when stopped otherwise."""
        return EXIT_STATUS.get(self.signum, 1)

    @property
    def signal_name(self) -> str:
        return signal.Signals(self.signum).name if self.signum else "a stop request"


@contextlib.contextmanager
def stop_on_signals(flag: StopFlag | None = None, signals=(signal.SIGINT, signal.SIGTERM)):
    """Within the block, SIGINT and SIGTERM set `flag` instead of ending the process.

    Only the main thread can install signal handlers; elsewhere (a worker
    thread, a test runner's thread) the block runs with the handlers as they
    are and the flag is only set by hand.

    Yields
    ------
    StopFlag
    """
    flag = flag or StopFlag()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum, _frame):
        if flag.requested:  # a second signal: stop now
            raise KeyboardInterrupt
        flag.set(signum)

    previous = {s: signal.signal(s, handler) for s in signals}
    try:
        yield flag
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
