"""``encoders.csv``: ground-truth joint angles, interpolated to frame times.

Columns ``t,joint1,joint2`` in radians, or ``t,joint1_counts,joint2_counts``
with ``[arm] counts_per_rev`` (and optional ``zero_counts``) in the manifest::

    angle = 2 pi (counts - zero_counts) / counts_per_rev

then wrapped to ``(-pi, pi]``. When a file has both sets of columns, the
radians win. Extra columns are ignored.

Samples need not match frame times. `EncoderTrack.at` interpolates linearly
between samples, on the unwrapped angle, so that a crossing of +-pi goes the
short way (``+179 deg -> -179 deg`` passes through 180, not through 0), and
returns NaN outside ``[t_first, t_last]``: never extrapolate.
"""

from __future__ import annotations

from array import array
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from ..geometry.kinematics import wrap_angle
from .csv_tables import cell_number, iter_rows
from .errors import SessionError

#: Rows handled at a time where a whole encoder file would make large temporaries.
_CHUNK = 65536


@dataclass(frozen=True, eq=False)
class EncoderTrack:
    """Encoder samples: times ``t (N,)`` and angles ``joints (N, 2)`` in radians."""

    t: np.ndarray
    joints: np.ndarray
    source: str = "radians"  # or "counts"
    raw_range: np.ndarray | None = None  # (2, 2): min and max per joint of the file's values

    def unit_problems(self, path) -> list[str]:
        """Lines saying why the angles look like degrees, not radians (empty when they do not).

        A SCARA joint turns less than a full turn, so a value outside
        ``[-2 pi, 2 pi]`` or a span wider than ``2 pi`` is not an angle in
        radians; values like these are almost always degrees.
        """
        if self.source != "radians" or self.raw_range is None:
            return []
        out = []
        for j, (lo, hi) in enumerate(self.raw_range, start=1):
            if max(abs(lo), abs(hi)) > 2 * np.pi or hi - lo > 2 * np.pi:
                out.append(
                    f"{path}: joint{j} runs from {lo:g} to {hi:g}, which is not an angle in "
                    "radians (outside [-2 pi, 2 pi] or wider than a turn): encoders.csv holds "
                    "radians; if these are degrees, convert them (radians = degrees * pi / "
                    "180) or give counts with [arm] counts_per_rev")
        return out

    def at(self, t) -> np.ndarray:
        """Joint angles at times `t`, interpolated linearly.

        Parameters
        ----------
        t : float or array_like
            Seconds.

        Returns
        -------
        joints : ndarray, shape ``t.shape + (2,)``
            Radians in ``(-pi, pi]``; exactly the sample at a sample time, NaN
            outside ``[t_first, t_last]`` (and for NaN times).
        """
        t = np.asarray(t, dtype=np.float64)
        flat = t.ravel()
        out = np.full((flat.size, 2), np.nan)
        inside = (flat >= self.t[0]) & (flat <= self.t[-1])
        for j in range(2):
            out[inside, j] = wrap_angle(np.interp(flat[inside], self.t, self.unwrapped[:, j]))
        # At a sample time return the sample itself (unwrap/wrap may move it by an ulp).
        k = np.searchsorted(self.t, flat[inside])
        k = np.minimum(k, len(self.t) - 1)
        exact = self.t[k] == flat[inside]
        rows = np.flatnonzero(inside)[exact]
        out[rows] = self.joints[k[exact]]
        return out.reshape(t.shape + (2,))

    @cached_property
    def unwrapped(self) -> np.ndarray:
        """``(N, 2)`` angles unwrapped along time (what `at` interpolates), made once."""
        u = np.empty_like(self.joints)
        for j in range(2):
            u[:, j] = unwrap_chunked(self.joints[:, j])
        return u

    def covers(self, t) -> np.ndarray:
        """True where a time lies inside the sampled span ``[t_first, t_last]``."""
        t = np.asarray(t, dtype=np.float64)
        return (t >= self.t[0]) & (t <= self.t[-1])

    @property
    def span(self) -> tuple[float, float]:
        """``(t_first, t_last)`` in seconds."""
        return float(self.t[0]), float(self.t[-1])

    def __len__(self) -> int:
        return len(self.t)


def read_encoders(path: Path, counts_per_rev=None, zero_counts=(0.0, 0.0)) -> EncoderTrack:
    """Read ``encoders.csv``.

    Parameters
    ----------
    path : Path
    counts_per_rev : (float, float), optional
        ``[arm] counts_per_rev``; needed for a file of counts.
    zero_counts : (float, float)
        ``[arm] zero_counts``: the counts at angle 0.

    Returns
    -------
    EncoderTrack

    Raises
    ------
    SessionError
        Naming the row: wrong columns, a value that is not a number, times that
        do not strictly increase, counts without ``counts_per_rev``, no sample.
    """
    path = Path(path)
    columns, rows = iter_rows(path)
    if {"t", "joint1", "joint2"} <= set(columns):
        keys, source = ("joint1", "joint2"), "radians"
    elif {"t", "joint1_counts", "joint2_counts"} <= set(columns):
        keys, source = ("joint1_counts", "joint2_counts"), "counts"
        if counts_per_rev is None:
            rows.close()
            raise SessionError(
                path, "has encoder counts but session.toml [arm] sets no counts_per_rev"
            )
    else:
        rows.close()
        raise SessionError(
            path, "needs columns t,joint1,joint2 (radians) or t,joint1_counts,joint2_counts; "
            f"has {','.join(columns) or 'none'}",
        )
    # Straight into arrays: 24 bytes a sample, however long the file.
    values = array("d")
    prev_t, prev_line = None, None
    for line, row in rows:
        t = cell_number(path, line, row, "t")
        if prev_t is not None and t <= prev_t:
            rows.close()
            raise SessionError(
                path, f"t must strictly increase: t={t:g} follows t={prev_t:g} (line {prev_line})",
                f"line {line}")
        values.extend((t, cell_number(path, line, row, keys[0]),
                       cell_number(path, line, row, keys[1])))
        prev_t, prev_line = t, line
    if not values:
        raise SessionError(path, "has a header but no samples")
    a = np.frombuffer(values, dtype=np.float64).reshape(-1, 3)
    raw_range = np.stack([a[:, 1:3].min(axis=0), a[:, 1:3].max(axis=0)], axis=1)
    scale = offset = None
    if source == "counts":
        scale = 2 * np.pi / np.asarray(counts_per_rev, dtype=np.float64)
        offset = np.asarray(zero_counts, dtype=np.float64)
    joints = np.empty((len(a), 2))
    for lo in range(0, len(a), _CHUNK):  # in chunks: no temporary the size of the file
        q = a[lo:lo + _CHUNK, 1:3]
        if scale is not None:
            q = (q - offset) * scale
        joints[lo:lo + _CHUNK] = wrap_angle(q)
    return EncoderTrack(a[:, 0].copy(), joints, source, raw_range)


def unwrap_chunked(angles, chunk: int | None = None) -> np.ndarray:
    """`numpy.unwrap` of a long 1-D series, a chunk at a time (its temporaries stay small).

    Within a chunk `numpy.unwrap` does the work; across the boundary the
    correction carried so far is added, plus the step's own, by
    `numpy.unwrap`'s rule: a jump ``d`` of at least pi is replaced by
    ``(d + pi) mod 2 pi - pi`` (pi, not -pi, for a positive jump of exactly pi).
    """
    chunk = int(chunk or _CHUNK)
    a = np.asarray(angles, dtype=np.float64)
    out = np.empty_like(a)
    for lo in range(0, len(a), chunk):
        seg = np.unwrap(a[lo:lo + chunk])  # seg[0] == a[lo]
        if lo:
            d = a[lo] - a[lo - 1]
            fix = 0.0
            if abs(d) >= np.pi:
                m = (d + np.pi) % (2 * np.pi) - np.pi
                if m == -np.pi and d > 0:
                    m = np.pi
                fix = m - d
            seg += (out[lo - 1] - a[lo - 1]) + fix
        out[lo:lo + chunk] = seg
    return out
