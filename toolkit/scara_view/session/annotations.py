"""``annotations.csv``: marker centres clicked by a person, columns ``file,marker,u,v``.

``u, v`` are raw (distorted) pixels, OpenCV convention. A marker absent from a
frame has no row. ``file`` names a frame as the session does: a file name in
``frames/`` (a leading ``frames/`` is allowed), or for a video session
``<video>#<index>`` or the bare frame index. Extra columns are ignored.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .csv_tables import number, read_table
from .errors import SessionError
from .frames import _row_file, video_frame_name


def read_annotations(path: Path, marker_names, frame_files=None, *, video: str | None = None,
                     unknown_frames: str = "error") -> dict[str, dict[str, np.ndarray]]:
    """Read annotations as ``{file: {marker: array([u, v])}}``.

    Parameters
    ----------
    path : Path
    marker_names : iterable of str
        The manifest's marker names.
    frame_files : list of str, optional
        The session's frame names; when given, rows are matched to them.
    video : str, optional
        The video file name of a video session (lets ``file`` be an index).
    unknown_frames : {'error', 'keep'}
        What to do with a row whose file is not one of `frame_files`:
        raise, or keep it under its own name (``scara-view info`` lists them).

    Returns
    -------
    dict
        Frame name -> marker name -> ``(2,)`` pixel. Frames without rows are
        absent; so are markers without a row in a frame.

    Raises
    ------
    SessionError
        Naming the row: wrong columns, an unknown marker name or frame file, a
        pixel that is not a finite number, the same marker twice in one frame.
    """
    if unknown_frames not in ("error", "keep"):
        raise ValueError(f"unknown_frames must be 'error' or 'keep', got {unknown_frames!r}")
    path = Path(path)
    names = set(marker_names)
    files = set(frame_files) if frame_files is not None else None
    table = read_table(path)
    if not table.has("file", "marker", "u", "v"):
        raise SessionError(path, "needs columns file,marker,u,v; has "
                           f"{','.join(table.columns) or 'none'}")
    out: dict[str, dict[str, np.ndarray]] = {}
    first_line: dict[tuple[str, str], int] = {}
    for line, row in table.rows:
        f, m = row["file"], row["marker"]
        if not f:
            raise SessionError(path, "'file' is empty", f"line {line}")
        if m not in names:
            raise SessionError(
                path, f"unknown marker {m!r} (the manifest has {', '.join(sorted(names))})",
                f"line {line}",
            )
        if files is not None:
            f = _row_file(f, files)
            if video and f not in files and re.fullmatch(r"\d+", f):
                f = video_frame_name(video, int(f))
            if f not in files and unknown_frames == "error":
                raise SessionError(path, f"file {row['file']!r} is not a frame of this session",
                                   f"line {line}")
        uv = np.array([number(table, line, row, "u"), number(table, line, row, "v")])
        if (f, m) in first_line:
            raise SessionError(path, f"marker {m!r} annotated twice in {f!r} (first on line "
                               f"{first_line[f, m]})", f"line {line}")
        first_line[f, m] = line
        out.setdefault(f, {})[m] = uv
    return out
