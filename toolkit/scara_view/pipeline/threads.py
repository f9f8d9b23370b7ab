"""Threads kept between replays, so that a process's later replays reuse their memory.

glibc gives each thread its own malloc arena, and a thread's arena serves
what the thread allocates. A replay's reader thread (`replay.prefetch`)
decodes every frame, so the frames in flight (a few 8 MB blocks at
1920x1440) live in its arena. When a thread ends, glibc hands its arena to
the next thread that starts; after a logged replay the last to end is the
view's worker, so a new reader got the worker's arena, which holds none of
the frames' memory, and the kernel handed that memory out page by page
again: about 7 000 page faults a replay at 1920x1440, 5-9 ms of kernel time
a frame over a 40-frame replay on the 2-core VM of docs/performance.md. A
process that replays many times (``report`` over sessions, a sweep run in
one process, a benchmark's rounds) paid that on every replay.

`KeptThreads` runs each job on a daemon thread left idle by an earlier job
(started anew only when none is idle), so a reader keeps its arena from one
replay to the next. Concurrent jobs each get a thread of their own, so a
replay inside another replay's consumer cannot wait for a busy reader.
"""

from __future__ import annotations

import queue
import sys
import threading
from collections.abc import Callable


class KeptThreads:
    """Daemon threads that run jobs one at a time each and wait, idle, for the next.

    Parameters
    ----------
    name : str
        The threads' name (what `threading.enumerate` shows).
    keep : int
        Idle threads kept at most; a thread that finds this many idle ends.
    """

    def __init__(self, name: str, keep: int = 2):
        self.name = name
        self.keep = int(keep)
        self._jobs: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._idle = 0  # threads waiting for a job and not yet promised one
        self._threads: list[threading.Thread] = []

    def submit(self, fn: Callable[[], object]) -> threading.Event:
        """Run ``fn()`` on a kept thread (a new one if none is idle).

        Returns an event set once `fn` has returned or raised. An error that
        `fn` lets out is reported like any uncaught error of a thread
        (`threading.excepthook`), and the thread goes on; a job whose errors
        matter hands them on itself, as `replay.prefetch`'s reader does.
        """
        done = threading.Event()
        with self._lock:
            if self._idle:
                self._idle -= 1  # promised to this job: a second submit starts a thread
            else:
                t = threading.Thread(target=self._work, name=self.name, daemon=True)
                self._threads = [x for x in self._threads if x.is_alive()] + [t]
                t.start()
        self._jobs.put((fn, done))
        return done

    def idle(self) -> int:
        """Threads waiting for a job."""
        with self._lock:
            return self._idle

    def threads(self) -> list[threading.Thread]:
        """The threads alive (busy or idle)."""
        with self._lock:
            return [t for t in self._threads if t.is_alive()]

    def _work(self) -> None:
        while True:
            fn, done = self._jobs.get()
            try:
                fn()
            except BaseException:  # noqa: BLE001  (reported as a thread's error; the thread goes on)
                threading.excepthook(threading.ExceptHookArgs(
                    (*sys.exc_info(), threading.current_thread())))
            finally:
                done.set()
            with self._lock:
                if self._idle >= self.keep:
                    return
                self._idle += 1
