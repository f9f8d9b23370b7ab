"""Time series sent as columns: one chunk per entity every couple of seconds, not one row per call.

A replay logs a dozen scalar series per frame (joint angles, errors, marker
status). Logged one ``rr.Scalars`` at a time, each value costs a Python call
(~0.1-0.3 ms) and becomes a row in Rerun's batcher, and every batch of every
entity becomes a chunk that the file sink indexes until the recording closes
(the footer): the cost and the memory grow with the frame count. `SeriesColumns`
keeps the values of a few hundred frames in plain lists and sends them with
``rr.send_columns`` (which bypasses the batcher), one chunk per entity.
"""

from __future__ import annotations

import time

import numpy as np
import rerun as rr


class SeriesColumns:
    """Scalar series of many entity paths on the ``frame`` and ``time`` timelines.

    Parameters
    ----------
    rec : rerun.RecordingStream
    max_rows : int
        Send once this many values wait on one entity.
    max_age_s : float
        ... or when the oldest waiting value is this old (what a live viewer lags).
    """

    def __init__(self, rec: rr.RecordingStream, max_rows: int = 256, max_age_s: float = 1.0):
        self.rec = rec
        self.max_rows = int(max_rows)
        self.max_age_s = float(max_age_s)
        self._rows: dict[str, tuple[list[int], list[float], list[float]]] = {}
        self._since: float | None = None
        self._longest = 0

    def add(self, path: str, frame: int, t: float, value: float) -> None:
        """Queue one value of `path` at `frame` / `t` seconds (NaN breaks a line)."""
        rows = self._rows.get(path)
        if rows is None:
            rows = self._rows[path] = ([], [], [])
        rows[0].append(frame)
        rows[1].append(t)
        rows[2].append(value)
        if self._since is None:
            self._since = time.monotonic()
        self._longest = max(self._longest, len(rows[0]))
        if self._longest >= self.max_rows or time.monotonic() - self._since >= self.max_age_s:
            self.flush()

    def flush(self) -> None:
        """Send everything queued (call before the recording is flushed or closed)."""
        for path, (frames, ts, values) in self._rows.items():
            if not frames:
                continue
            rr.send_columns(
                path,
                indexes=[rr.TimeColumn("frame", sequence=np.asarray(frames, np.int64)),
                         rr.TimeColumn("time", duration=np.asarray(ts, np.float64))],
                columns=rr.Scalars.columns(scalars=np.asarray(values, np.float64)),
                recording=self.rec)
        self._rows.clear()
        self._since = None
        self._longest = 0
