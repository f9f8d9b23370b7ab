"""Where the runs of a sweep execute: a local process pool, or a Dask cluster.

Both engines take the same list of `Run` s and call back with each finished
row as it arrives, in completion order. A run whose task raises, or whose
worker dies, is tried once more and then recorded as failed; the sweep goes
on. A stop request (Ctrl-C) submits nothing new, cancels what has not
started, and lets the runs under way finish (their rows are kept); a second
Ctrl-C abandons those too. Either way the results hold only finished runs, so
``--resume`` completes the sweep with every run once.

``LocalEngine`` -- ``concurrent.futures.ProcessPoolExecutor`` with ``jobs``
worker processes (forked while the sweep runs no other thread, else spawned:
`_start_method`), each with OpenCV held to one thread so that ``jobs``
processes share the cores instead of fighting over them.

``DaskEngine`` -- an existing ``distributed`` scheduler (``tcp://HOST:PORT``):
``client.submit(..., retries=1, pure=False)`` and ``as_completed``. Workers
read a session from its path when every worker can see that path (a shared
file system: checked with ``client.run``); otherwise the session folder is
packed once, scattered to the workers, and unpacked into each worker's
temporary folder (`run.unpack_session`).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from .plan import Run
from .run import execute, pack_session

OnRow = Callable[[dict], None]
StopFn = Callable[[], bool]


def _failed_row(run: Run, error: str, attempts: int) -> dict:
    return {"run_id": run.id, "session_path": run.session, "label": run.label or run.pipeline,
            "grid": run.grid_text, "error": error, "attempts": attempts, "wall_s": None}


def _start_method() -> str:
    """``fork`` where it is safe, else ``spawn``.

    A forked worker starts at once, with everything the sweep already imported
    (a spawned one imports scara_view, OpenCV, Rerun and SciPy again: over a
    second, which is most of a short run). Forking is safe while this process
    runs no other thread (no lock can be held by a thread the child would not
    have); otherwise, and where fork does not exist, workers are spawned.
    """
    import threading

    if "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1:
        return "fork"
    return "spawn"


def _worker_init(single_thread: bool) -> None:
    # Ctrl-C reaches the whole process group; the parent decides what stops.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if single_thread:
        import cv2

        from ..pipeline import replay

        cv2.setNumThreads(1)
        replay.DECODE_AHEAD = False  # the other workers have the other cores


class LocalEngine:
    """Runs on this machine, `jobs` at a time.

    `task` is what a worker calls for a run (default `run.execute`; a test
    passes one that misbehaves). It must be importable by name in a fresh
    process.
    """

    def __init__(self, jobs: int | None = None, task: Callable = execute):
        self.jobs = max(1, int(jobs or os.cpu_count() or 1))
        self.task = task

    def describe(self) -> str:
        return f"{self.jobs} local worker process(es)"

    def _pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(self.jobs, mp_context=multiprocessing.get_context(_start_method()),
                                   initializer=_worker_init, initargs=(self.jobs > 1,))

    def run(self, runs: Sequence[Run], on_row: OnRow, should_stop: StopFn,
            save_rrd: Callable[[Run], str | None] = lambda r: None) -> None:
        """Execute `runs`, calling `on_row` with each finished row.

        A worker that dies breaks the whole pool, and every run in flight with
        it: those runs are then tried again one at a time, alone in a fresh
        pool, so that only the run that kills its worker is counted as failing.
        """
        queue = list(runs)
        alone: list[Run] = []          # runs in flight when a pool broke: retried one by one
        failures: dict[str, int] = {}  # attempts that failed, per run
        running: dict[Future, tuple[Run, bool]] = {}
        pool = self._pool()

        def submit():
            if should_stop():
                return
            if alone:
                if not running:
                    r = alone.pop(0)
                    running[pool.submit(self.task, r, save_rrd(r))] = (r, True)
                return
            while queue and len(running) < self.jobs:  # no more: Ctrl-C stops sooner
                r = queue.pop(0)
                running[pool.submit(self.task, r, save_rrd(r))] = (r, False)

        def failed(r: Run, isolated_or_own: bool, error: Exception, retry_to: list):
            failures[r.id] = failures.get(r.id, 0) + (1 if isolated_or_own else 0)
            if failures[r.id] < 2 and not should_stop():
                retry_to.append(r)
                return
            if failures[r.id] >= 2:
                on_row(_failed_row(r, f"{type(error).__name__}: {error or 'worker died'}",
                                   failures[r.id]))

        try:
            submit()
            while running:
                done, _ = wait(list(running), timeout=0.5, return_when=FIRST_COMPLETED)
                died = [f for f in done if isinstance(f.exception(), BrokenProcessPool)]
                # Alone in flight when its worker died: then it is the one that killed it.
                culprit_known = len(running) == 1
                for fut in done:
                    r, isolated = running.pop(fut)
                    try:
                        row = fut.result()
                    except BrokenProcessPool as e:  # a worker died
                        failed(r, isolated or culprit_known, e, alone)
                        continue
                    except Exception as e:  # the task itself raised
                        failed(r, True, e, queue)
                        continue
                    row["attempts"] = failures.get(r.id, 0) + 1
                    on_row(row)
                if died:  # the pool is unusable: what was in flight is tried again alone
                    for fut, (r, _) in list(running.items()):
                        running.pop(fut)
                        alone.append(r)
                    pool.shutdown(wait=False, cancel_futures=True)
                    pool = self._pool()
                if should_stop():
                    for fut in [f for f in running if f.cancel()]:
                        running.pop(fut)
                else:
                    submit()
        except KeyboardInterrupt:  # the second Ctrl-C: abandon the runs under way
            # (concurrent.futures has no public way to end running tasks)
            for proc in list((getattr(pool, "_processes", None) or {}).values()):
                proc.terminate()
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


class DaskEngine:
    """Runs on an existing Dask ``distributed`` cluster.

    Parameters
    ----------
    address : str
        The scheduler, ``tcp://HOST:PORT``.
    ship : bool or None
        Send the session folders to the workers (True), read them from their
        path (False), or decide per session by asking the workers (None).
    """

    def __init__(self, address: str, *, ship: bool | None = None, timeout: float = 20.0):
        try:
            import distributed
        except ImportError:
            raise ValueError("--scheduler needs Dask's distributed package: pip install "
                             "'scara-view[cluster]'") from None
        self._distributed = distributed
        self.address = address
        self.ship = ship
        try:
            self.client = distributed.Client(address, timeout=timeout, set_as_default=False)
        except (OSError, TimeoutError) as e:
            raise ValueError(f"--scheduler {address}: cannot reach a Dask scheduler there "
                             f"({type(e).__name__}: {e})") from None
        self.shipped: list[str] = []

    def describe(self) -> str:
        n = len(self.client.scheduler_info().get("workers", {}))
        return f"Dask scheduler {self.address} with {n} worker(s)"

    def close(self) -> None:
        self.client.close()

    def _payloads(self, runs: Sequence[Run]) -> dict:
        out = {}
        for folder in sorted({r.session for r in runs}):
            ship = self.ship
            if ship is None:
                seen = self.client.run(os.path.isdir, folder)
                ship = not seen or not all(seen.values())
            if ship:
                data = pack_session(folder)
                out[folder] = self.client.scatter(data, broadcast=True, hash=False)
                self.shipped.append(Path(folder).name)
        return out

    def run(self, runs: Sequence[Run], on_row: OnRow, should_stop: StopFn,
            save_rrd: Callable[[Run], str | None] = lambda r: None) -> None:
        payloads = self._payloads(runs)
        futures = {}
        for r in runs:
            fut = self.client.submit(execute, r, save_rrd(r), payloads.get(r.session),
                                     retries=1, pure=False, key=f"scara-view-run-{r.id}")
            futures[fut] = r
        ac = self._distributed.as_completed(list(futures), loop=self.client.loop,
                                            with_results=True, raise_errors=False)
        try:
            for fut, result in ac:
                r = futures.pop(fut)
                if fut.status == "finished" and isinstance(result, dict):
                    row = result
                else:
                    row = _failed_row(r, f"{type(result).__name__}: {result}", 2)
                row.setdefault("attempts", 1 if fut.status == "finished" else 2)
                on_row(row)
                if should_stop():
                    break
        finally:
            for fut in futures:
                fut.cancel()


def sweep(runs: Sequence[Run], engine, results, *, should_stop: StopFn = lambda: False,
          save_rrd_dir: Path | None = None, on_row: OnRow | None = None) -> list[Run]:
    """Execute the runs `results` does not have yet; record each row as it finishes.

    Returns
    -------
    list of Run
        The runs that were to be executed (skipped ones left out).
    """
    todo = [r for r in runs if not results.done(r.id)]

    def rrd_for(r: Run):
        if save_rrd_dir is None:
            return None
        from ..evaluation.plots import safe_name

        save_rrd_dir.mkdir(parents=True, exist_ok=True)
        return str(save_rrd_dir / f"{safe_name(Path(r.session).name)}-{r.id}.rrd")

    def record(row):
        results.add(row)
        if on_row is not None:
            on_row(row)

    if todo:
        engine.run(todo, record, should_stop, rrd_for)
    return todo
