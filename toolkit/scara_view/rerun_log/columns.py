"""Rows of one archetype on one entity, sent as columns every so often (`rr.send_columns`).

A replay logs the encoders' overlays (the arm at the encoder angles, their
rings and labels on the camera image) on every frame. Their colours and sizes
never change (they go out once, static), only the positions do; one
``rec.log`` a frame and entity costs a Python call and an Arrow conversion
(~0.2 ms each at 1920x1440), so `RowColumns` keeps the rows of a second or so
and sends them in one call, as `series.SeriesColumns` does for scalars. A
row may be empty: nothing is drawn at that frame (what ``rr.Clear`` did).
"""

from __future__ import annotations

import time

import numpy as np
import rerun as rr


class RowColumns:
    """Rows of some fields of `archetype` on `path`, on the ``frame`` and ``time`` timelines.

    Parameters
    ----------
    rec : rerun.RecordingStream
    path : str
        The entity.
    archetype : type
        E.g. ``rr.LineStrips2D``; its ``columns(**fields)`` makes the columns.
    fields : dict
        Field name -> dimension of one instance for fields of vectors
        (``{"positions": 2}``), ``"rgba"`` for colours (tuples of 3 or 4
        values, sent as packed RGBA), or None for fields taken as lists
        (strips, labels, radii).
    max_rows, max_age_s : int, float
        Send once this many rows wait, or when the oldest is this old.
    """

    def __init__(self, rec: rr.RecordingStream, path: str, archetype, fields: dict,
                 max_rows: int = 256, max_age_s: float = 1.0):
        self.rec = rec
        self.path = path
        self.archetype = archetype
        self.fields = dict(fields)
        self.max_rows = int(max_rows)
        self.max_age_s = float(max_age_s)
        self._clear()

    def _clear(self) -> None:
        self._frames: list[int] = []
        self._times: list[float] = []
        self._lengths: list[int] = []
        self._items: dict[str, list] = {f: [] for f in self.fields}
        self._since: float | None = None

    def add(self, frame: int, t: float, **values) -> None:
        """One row at `frame` / `t` seconds: each field's instances (all of one length, maybe 0)."""
        n = None
        for f in self.fields:
            items = list(values[f])
            if n is None:
                n = len(items)
            elif len(items) != n:
                raise ValueError(f"{self.path}: {f} has {len(items)} instances, not {n}")
            self._items[f].extend(items)
        self._frames.append(int(frame))
        self._times.append(float(t))
        self._lengths.append(n or 0)
        if self._since is None:
            self._since = time.monotonic()
        if len(self._frames) >= self.max_rows or time.monotonic() - self._since >= self.max_age_s:
            self.flush()

    def flush(self) -> None:
        """Send every waiting row (call before the recording is flushed or closed)."""
        if not self._frames:
            return
        cols = {}
        for f, dim in self.fields.items():
            items = self._items[f]
            if dim == "rgba":
                cols[f] = np.asarray([_packed(c) for c in items], dtype=np.uint32)
            elif dim is not None:
                cols[f] = np.asarray(items, dtype=np.float64).reshape(-1, dim)
            else:
                cols[f] = items
        self.rec.send_columns(
            self.path,
            indexes=[rr.TimeColumn("frame", sequence=np.asarray(self._frames, np.int64)),
                     rr.TimeColumn("time", duration=np.asarray(self._times, np.float64))],
            columns=self.archetype.columns(**cols).partition(self._lengths))
        self._clear()


def _packed(colour) -> int:
    """``0xRRGGBBAA`` of an RGB or RGBA tuple (opaque when it has no alpha)."""
    r, g, b, *a = (int(v) for v in colour)
    return (r << 24) | (g << 16) | (b << 8) | (a[0] if a else 255)
