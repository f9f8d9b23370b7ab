"""`Session`: one recording of the arm, opened lazily.

Opening a session reads the manifest and lists the frames (their names and
times); images are decoded only while iterating `Session.frames`. Optional
files (encoders, annotations, calibration) are read on first use.
"""

from __future__ import annotations

from collections.abc import Iterator
from functools import cached_property
from pathlib import Path

import cv2
import numpy as np

from ..geometry.camera import CameraModel
from ..geometry.plane import PlaneHomography
from .annotations import read_annotations
from .calibration_files import read_camera, read_plane
from .encoders import EncoderTrack, read_encoders
from .errors import SessionError
from .frames import (
    IMAGE_SUFFIXES,
    Frame,
    iter_image_files,
    iter_video,
    list_frame_files,
    probe_video,
    read_frame_times,
)
from .manifest import Manifest, load_manifest


def _find_one(folder: Path, stem: str) -> Path | None:
    for suf in (".png", ".jpg", ".jpeg", ".PNG", ".JPG", ".JPEG"):
        p = folder / f"{stem}{suf}"
        if p.is_file():
            return p
    return None


class Session:
    """A session folder (see ``docs/session-format.md``).

    Parameters
    ----------
    path : str or Path
        The session folder.

    Raises
    ------
    SessionError
        When the manifest or the frame list is unusable.

    Examples
    --------
    >>> s = Session("sessions/demo")                     # doctest: +SKIP
    >>> for frame in s.frames():                          # doctest: +SKIP
    ...     print(frame.index, frame.t, frame.image.shape)
    """

    def __init__(self, path):
        self.root = Path(path)
        if not self.root.exists():
            raise SessionError(self.root, "no such folder")
        if not self.root.is_dir():
            raise SessionError(self.root, "a session is a folder, not a file")
        self.manifest: Manifest = load_manifest(self.root)
        m = self.manifest
        if m.video:
            self._video = self.root / m.video
            n, vfps, self._video_size = probe_video(self._video)
            self.files = [f"{self._video.name}#{i}" for i in range(n)]
        else:
            self._video = None
            self._video_size = None
            self.files = list_frame_files(self.root / "frames")
        csv_path = self.root / "frames.csv"
        if csv_path.is_file():
            self.times = read_frame_times(csv_path, self.files)
            self.time_source = "frames.csv"
        else:
            fps = m.fps
            if fps is None and self._video is not None and vfps > 0:
                fps = vfps
            if fps is None:
                raise SessionError(
                    m.path, "no frames.csv and no [camera] fps: frame times are unknown", "[camera]"
                )
            self.times = np.arange(len(self.files)) / fps
            self.time_source = f"fps = {fps:g}"

    def __len__(self) -> int:
        return len(self.files)

    def __repr__(self) -> str:
        return f"Session({str(self.root)!r}, {len(self)} frames)"

    @property
    def name(self) -> str:
        return self.manifest.name

    @property
    def markers(self):
        return self.manifest.markers

    @property
    def calibration_dir(self) -> Path:
        return self.root / "calibration"

    # -- frames -------------------------------------------------------------
    def frames(self, start: int = 0, stop: int | None = None, step: int = 1) -> Iterator[Frame]:
        """Stream frames (decoded one at a time). Undecodable frames come with ``error`` set."""
        if self._video is not None:
            return iter_video(self._video, self.times, start, stop, step)
        return iter_image_files(self.root / "frames", self.files, self.times, start, stop, step)

    @cached_property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` of the frames, from the first frame that decodes."""
        if self._video_size is not None:
            return self._video_size
        for name in self.files:
            path = self.root / "frames" / name
            size = _image_header_size(path)
            if size is None:
                img = cv2.imread(str(path))
                size = None if img is None else (img.shape[1], img.shape[0])
            if size is not None:
                return size
        raise SessionError(self.root / "frames", "no frame can be decoded")

    # -- optional parts -----------------------------------------------------
    @cached_property
    def encoders(self) -> EncoderTrack | None:
        """Encoder ground truth, or None when ``encoders.csv`` is absent."""
        p = self.root / "encoders.csv"
        if not p.is_file():
            return None
        return read_encoders(p, self.manifest.counts_per_rev, self.manifest.zero_counts)

    def encoder_angles(self) -> np.ndarray:
        """``(N, 2)`` encoder angles at the frame times (NaN where not covered)."""
        enc = self.encoders
        if enc is None:
            return np.full((len(self), 2), np.nan)
        return enc.at(self.times)

    @cached_property
    def annotations(self) -> dict[str, dict[str, np.ndarray]] | None:
        p = self.root / "annotations.csv"
        if not p.is_file():
            return None
        return read_annotations(p, self.manifest.marker_names, self.files)

    @cached_property
    def camera(self) -> CameraModel | None:
        """Intrinsics from ``calibration/camera.yaml``, or None when absent."""
        p = self.calibration_dir / "camera.yaml"
        return read_camera(p) if p.is_file() else None

    @cached_property
    def plane(self) -> PlaneHomography | None:
        """Marker-plane homography from ``calibration/plane.yaml``, or None when absent."""
        p = self.calibration_dir / "plane.yaml"
        return read_plane(p) if p.is_file() else None

    def intrinsics_photos(self) -> list[Path]:
        from .frames import natural_key

        d = self.calibration_dir / "intrinsics"
        if not d.is_dir():
            return []
        return sorted((p for p in d.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES),
                      key=lambda p: natural_key(p.name))

    def plane_photo(self) -> Path | None:
        return _find_one(self.calibration_dir, "plane")

    def reload(self) -> None:
        """Forget cached optional parts (after ``calibrate`` wrote new files)."""
        for k in ("encoders", "annotations", "camera", "plane"):
            self.__dict__.pop(k, None)


def _image_header_size(path: Path) -> tuple[int, int] | None:
    """Width and height from a PNG or JPEG header without decoding the pixels."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(64 * 1024)
    except OSError:
        return None
    if head[:8] == b"\x89PNG\r\n\x1a\n" and len(head) >= 24:
        return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    if head[:2] == b"\xff\xd8":
        i = 2
        while i + 9 < len(head):
            if head[i] != 0xFF:
                i += 1
                continue
            marker = head[i + 1]
            if marker in (0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE,
                          0xCF):
                h = int.from_bytes(head[i + 5:i + 7], "big")
                w = int.from_bytes(head[i + 7:i + 9], "big")
                return w, h
            seg = int.from_bytes(head[i + 2:i + 4], "big")
            i += 2 + seg
    return None
