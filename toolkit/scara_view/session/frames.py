"""Frames of a session, streamed one at a time from ``frames/`` or a video file.

Nothing here holds more than one decoded frame: `iter_frames` reads, decodes
and yields. JPEG frames keep their file bytes so that Rerun can log them
without re-encoding.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from .errors import SessionError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
JPEG_SUFFIXES = (".jpg", ".jpeg")


@dataclass
class Frame:
    """One frame as it flows through the pipeline.

    Attributes
    ----------
    index : int
        Position in the session, from 0, counting frames that failed to decode.
    file : str
        File name inside ``frames/`` (for a video, ``<video>#<index>``).
    t : float
        Time in seconds.
    image : ndarray or None
        BGR uint8 ``(H, W, 3)``; None when the frame could not be decoded.
    encoded : bytes or None
        The file's own JPEG bytes, when the frame is a JPEG file.
    error : str or None
        Why `image` is None.
    """

    index: int
    file: str
    t: float
    image: np.ndarray | None = None
    encoded: bytes | None = None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.image is not None


def natural_key(name: str):
    """Sort key where digit runs compare as numbers: ``f2 < f10``."""
    return [int(p) if p.isdigit() else p.lower() for p in re.split(r"(\d+)", name)]


def list_frame_files(frames_dir: Path) -> list[str]:
    """Image file names in ``frames/``, naturally sorted."""
    if not frames_dir.is_dir():
        raise SessionError(frames_dir, "frames/ folder is missing (or name a video in [frames])")
    names = [p.name for p in frames_dir.iterdir()
             if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES]
    if not names:
        raise SessionError(
            frames_dir, f"no images ({' '.join(IMAGE_SUFFIXES)}) in frames/"
        )
    return sorted(names, key=natural_key)


def read_frame_times(path: Path, files: list[str]) -> np.ndarray:
    """Timestamps of `files` from ``frames.csv`` (columns ``file,t``).

    Every frame file needs a row; rows must follow frame order with strictly
    increasing times.
    """
    times: dict[str, float] = {}
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        cols = reader.fieldnames or []
        if "file" not in cols or "t" not in cols:
            raise SessionError(path, f"needs columns file,t; has {','.join(cols) or 'none'}")
        for row_no, row in enumerate(reader, start=2):
            try:
                t = float(row["t"])
            except (TypeError, ValueError):
                raise SessionError(path, f"t {row['t']!r} is not a number", f"line {row_no}")
            if not np.isfinite(t):
                raise SessionError(path, f"t {row['t']!r} is not finite", f"line {row_no}")
            if row["file"] in times:
                raise SessionError(path, f"file {row['file']!r} listed twice", f"line {row_no}")
            times[row["file"]] = t
    missing = [f for f in files if f not in times]
    if missing:
        raise SessionError(
            path, f"{len(missing)} frame(s) have no timestamp, first {missing[0]!r}"
        )
    t = np.array([times[f] for f in files])
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0])
        raise SessionError(
            path, f"timestamps must increase in frame order: {files[i + 1]!r} "
            f"(t={t[i + 1]}) does not come after {files[i]!r} (t={t[i]})",
        )
    return t


def decode(data: bytes, name: str) -> tuple[np.ndarray | None, str | None]:
    """Decode image bytes to BGR uint8; return ``(image, None)`` or ``(None, reason)``."""
    if not data:
        return None, f"{name}: empty file"
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        return None, f"{name}: cannot be decoded as an image"
    return img, None


def iter_image_files(frames_dir: Path, files: list[str], times: np.ndarray,
                     start: int = 0, stop: int | None = None, step: int = 1) -> Iterator[Frame]:
    """Yield decoded frames of an image folder, one at a time."""
    for i in range(start, len(files) if stop is None else min(stop, len(files)), step):
        name = files[i]
        try:
            data = (frames_dir / name).read_bytes()
        except OSError as e:
            yield Frame(i, name, float(times[i]), error=f"{name}: {e.strerror}")
            continue
        img, err = decode(data, name)
        enc = data if (img is not None and name.lower().endswith(JPEG_SUFFIXES)) else None
        yield Frame(i, name, float(times[i]), img, enc, err)


def probe_video(path: Path) -> tuple[int, float, tuple[int, int]]:
    """Frame count, fps and ``(width, height)`` of a video file."""
    if not path.is_file():
        raise SessionError(path, "video file named in [frames] does not exist")
    cap = cv2.VideoCapture(str(path))
    try:
        if not cap.isOpened():
            raise SessionError(path, "cannot be opened as a video")
        n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        fps = float(cap.get(cv2.CAP_PROP_FPS))
        size = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    finally:
        cap.release()
    if n <= 0:
        raise SessionError(path, "video has no frames")
    return n, fps, size


def iter_video(path: Path, times: np.ndarray, start: int = 0, stop: int | None = None,
               step: int = 1) -> Iterator[Frame]:
    """Yield decoded frames of a video file, one at a time."""
    cap = cv2.VideoCapture(str(path))
    try:
        stop = len(times) if stop is None else min(stop, len(times))
        if start:
            cap.set(cv2.CAP_PROP_POS_FRAMES, start)
        for i in range(start, stop):
            ok, img = cap.read()
            if (i - start) % step:
                continue
            name = f"{path.name}#{i}"
            if not ok:
                yield Frame(i, name, float(times[i]), error=f"{name}: cannot be decoded")
                continue
            yield Frame(i, name, float(times[i]), img)
    finally:
        cap.release()
