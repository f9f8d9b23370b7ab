"""``annotations.csv``: marker centres clicked by a person, columns ``file,marker,u,v``."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .errors import SessionError


def read_annotations(path: Path, marker_names, frame_files=None) -> dict[str, dict[str, np.ndarray]]:
    """Read annotations as ``{file: {marker: array([u, v])}}``.

    A marker absent from a frame has no row, so it is absent from the dict.

    Raises
    ------
    SessionError
        Wrong columns, an unknown marker name or frame file, a non-numeric
        pixel, or the same marker twice in one frame.
    """
    path = Path(path)
    names = set(marker_names)
    files = set(frame_files) if frame_files is not None else None
    out: dict[str, dict[str, np.ndarray]] = {}
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        cols = reader.fieldnames or []
        need = ("file", "marker", "u", "v")
        if any(c not in cols for c in need):
            raise SessionError(path, f"needs columns file,marker,u,v; has {','.join(cols) or 'none'}")
        for line, row in enumerate(reader, start=2):
            f, m = row["file"], row["marker"]
            if m not in names:
                raise SessionError(
                    path, f"unknown marker {m!r} (the manifest has {', '.join(sorted(names))})",
                    f"line {line}",
                )
            if files is not None and f not in files:
                raise SessionError(path, f"file {f!r} is not a frame of this session", f"line {line}")
            try:
                uv = np.array([float(row["u"]), float(row["v"])])
            except (TypeError, ValueError):
                raise SessionError(path, f"u,v {row['u']!r},{row['v']!r} are not numbers",
                                   f"line {line}")
            if not np.isfinite(uv).all():
                raise SessionError(path, "u,v must be finite", f"line {line}")
            if m in out.setdefault(f, {}):
                raise SessionError(path, f"marker {m!r} annotated twice in {f!r}", f"line {line}")
            out[f][m] = uv
    return out
