"""``encoders.csv``: ground-truth joint angles, interpolated to frame times.

Columns ``t,joint1,joint2`` in radians, or ``t,joint1_counts,joint2_counts``
with ``[arm] counts_per_rev`` (and optional ``zero_counts``) in the manifest:
``angle = 2 pi (counts - zero) / counts_per_rev``.

Samples need not match frame times. `EncoderTrack.at` interpolates linearly
between samples (on the unwrapped angle, so a crossing of +-pi does not swing
through zero) and returns NaN outside ``[t_first, t_last]``: never extrapolate.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..geometry.kinematics import wrap_angle
from .errors import SessionError


@dataclass(frozen=True)
class EncoderTrack:
    """Encoder samples: times ``t (N,)`` and angles ``joints (N, 2)`` in radians."""

    t: np.ndarray
    joints: np.ndarray
    source: str = "radians"  # or "counts"

    def at(self, t) -> np.ndarray:
        """Joint angles ``(..., 2)`` at times `t`; NaN outside the sampled span."""
        t = np.asarray(t, dtype=np.float64)
        flat = t.ravel()
        out = np.full((flat.size, 2), np.nan)
        inside = (flat >= self.t[0]) & (flat <= self.t[-1])
        for j in range(2):
            un = np.unwrap(self.joints[:, j])
            out[inside, j] = wrap_angle(np.interp(flat[inside], self.t, un))
        return out.reshape(t.shape + (2,))

    @property
    def span(self) -> tuple[float, float]:
        return float(self.t[0]), float(self.t[-1])


def read_encoders(path: Path, counts_per_rev=None, zero_counts=(0.0, 0.0)) -> EncoderTrack:
    """Read ``encoders.csv``.

    Raises
    ------
    SessionError
        Wrong columns, a value that is not a number, times that do not increase,
        counts without ``counts_per_rev``.
    """
    path = Path(path)
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        cols = reader.fieldnames or []
        if "t" in cols and "joint1" in cols and "joint2" in cols:
            keys, source = ("joint1", "joint2"), "radians"
        elif "t" in cols and "joint1_counts" in cols and "joint2_counts" in cols:
            keys, source = ("joint1_counts", "joint2_counts"), "counts"
            if counts_per_rev is None:
                raise SessionError(
                    path, "has encoder counts but session.toml [arm] sets no counts_per_rev"
                )
        else:
            raise SessionError(
                path, "needs columns t,joint1,joint2 (radians) or t,joint1_counts,joint2_counts; "
                f"has {','.join(cols) or 'none'}",
            )
        rows = []
        for line, row in enumerate(reader, start=2):
            vals = []
            for k in ("t",) + keys:
                try:
                    v = float(row[k])
                except (TypeError, ValueError):
                    raise SessionError(path, f"{k} {row[k]!r} is not a number", f"line {line}")
                if not np.isfinite(v):
                    raise SessionError(path, f"{k} {row[k]!r} is not finite", f"line {line}")
                vals.append(v)
            rows.append(vals)
    if len(rows) < 2:
        raise SessionError(path, f"needs at least 2 samples to interpolate, has {len(rows)}")
    a = np.asarray(rows)
    bad = np.flatnonzero(np.diff(a[:, 0]) <= 0)
    if bad.size:
        raise SessionError(
            path, f"t must increase: {a[bad[0] + 1, 0]} follows {a[bad[0], 0]}",
            f"line {int(bad[0]) + 3}",
        )
    joints = a[:, 1:3]
    if source == "counts":
        cpr = np.asarray(counts_per_rev, dtype=np.float64)
        joints = 2 * np.pi * (joints - np.asarray(zero_counts, dtype=np.float64)) / cpr
    return EncoderTrack(a[:, 0].copy(), wrap_angle(joints), source)
