"""Sessions written by hand, to the contract, without the simulator.

For tests and examples: `write_session` writes a session folder the way a
third-party producer would. The manifest is the contract's own example
text; frames are small grey images whose level encodes their index
(`frame_value`), so a reader can tell which frame it got.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

# The manifest of the session contract's example, verbatim.
CONTRACT_MANIFEST = """\
format = 1

[session]
name = "exp-i"                 # free text
description = ""

[camera]
model = "fisheye"              # lens model that calibrate fits: fisheye | pinhole
fps = 2.0                      # used when frames.csv is absent: t = index / fps

[arm]
link_lengths_mm = [350.0, 260.0]     # base->elbow marker, elbow->tip marker

[[markers]]                    # exactly one marker per role
name = "base"                  # used as a column suffix and entity name: [a-z0-9_]+
role = "base"                  # base | elbow | tip
diameter_mm = 25.0
hsv_ranges = [[[40, 70, 50], [85, 255, 255]]]   # OpenCV HSV (H 0-179): a list of [low, high] ...
[[markers]]
name = "elbow"
role = "elbow"
diameter_mm = 25.0
hsv_ranges = [[[40, 70, 50], [85, 255, 255]]]
[[markers]]
name = "tip"
role = "tip"
diameter_mm = 25.0
hsv_ranges = [[[0, 90, 60], [10, 255, 255]], [[170, 90, 60], [179, 255, 255]]]   # ... red wraps hue

[calibration.intrinsics]       # target of the photos in calibration/intrinsics/
kind = "charuco"               # charuco | chessboard (a chessboard's inner corners are squares - 1)
squares = [7, 5]               # squares along x, along y
square_mm = 40.0
marker_mm = 30.0
dictionary = "DICT_5X5_100"    # charuco only: a cv2.aruco predefined dictionary name; OpenCV >= 4.7 layout

[calibration.plane]            # target of calibration/plane.*, lying flat in or parallel to the marker plane
kind = "charuco"               # charuco | chessboard
squares = [9, 7]
square_mm = 30.0
marker_mm = 22.0
dictionary = "DICT_4X4_100"
board_to_world = [[1.0, 0.0, -120.0], [0.0, -1.0, 300.0]]
marker_plane_offset_mm = 0.0   # how far the marker-centre plane lies above the target, towards the camera
# corner0_near_px = [410, 980]
"""

# camera.yaml as OpenCV 4.x writes it (the contract's example, filled in).
CONTRACT_CAMERA_YAML = """\
%YAML:1.0
---
image_width: 64
image_height: 48
camera_model: "fisheye"
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 4.1e+01, 0., 3.15e+01, 0., 4.1e+01, 2.35e+01, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 4
   dt: d
   data: [ -3.0e-02, 1.0e-02, -4.0e-03, 5.0e-04 ]
rms_px: 0.15
"""

CONTRACT_PLANE_YAML = """\
%YAML:1.0
---
world_to_normalized: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1.0e-03, 0., 1.0e-02, 0., -8.0e-04, 2.0e-01, 0., 4.0e-04, 1. ]
rms_mm: 0.8
"""

IMAGE_W, IMAGE_H = 64, 48


def frame_value(i: int) -> int:
    """The grey level of frame `i`'s pixels (distinct for i < 25)."""
    return (10 * i + 5) % 250


def frame_image(i: int, size=(IMAGE_W, IMAGE_H)) -> np.ndarray:
    """A BGR image that encodes its frame index."""
    return np.full((size[1], size[0], 3), frame_value(i), np.uint8)


def write_frames(folder: Path, names, size=(IMAGE_W, IMAGE_H)) -> None:
    """Write one image per name (format from its suffix), frame i = names[i]."""
    folder.mkdir(parents=True, exist_ok=True)
    for i, name in enumerate(names):
        ext = Path(name).suffix.lower()
        ok, buf = cv2.imencode(ext, frame_image(i, size))
        if not ok:
            raise RuntimeError(f"OpenCV cannot encode {name}")
        (folder / name).write_bytes(buf.tobytes())


def write_video(path: Path, n: int, fps: float = 5.0, size=(IMAGE_W, IMAGE_H),
                fourcc: str = "MJPG") -> Path:
    """Write a video of `n` frames (frame i = ``frame_image(i)``), MJPG by default."""
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, size)
    if not w.isOpened():
        raise RuntimeError(f"this OpenCV cannot write {fourcc} into {Path(path).suffix}")
    for i in range(n):
        w.write(frame_image(i, size))
    w.release()
    return path


def manifest_text(*, fps: float | None = 2.0, video: str | None = None, extra: str = "") -> str:
    """The contract manifest, with `fps` changed or removed, a video named, `extra` appended."""
    text = CONTRACT_MANIFEST
    if fps is None:
        text = text.replace("fps = 2.0 ", "# no fps ")
    else:
        text = text.replace("fps = 2.0 ", f"fps = {fps!r} ")
    if video is not None:
        text = text.replace("[arm]", f'[frames]\nvideo = "{video}"\n\n[arm]')
    return text + extra


def write_session(root, *, n=5, names=None, fps=2.0, video=False, frames_csv=None,
                  encoders_csv=None, annotations_csv=None, calibration=False, manifest=None,
                  extra="") -> Path:
    """Write a session by hand into `root` and return it.

    Parameters
    ----------
    root : Path
        The session folder (created).
    n : int
        Number of frames.
    names : list of str, optional
        Frame file names (default ``f0.png`` ... in natural order).
    fps : float or None
        ``[camera] fps`` (None: absent).
    video : bool
        Write the frames as ``run.avi`` instead of ``frames/``.
    frames_csv, encoders_csv, annotations_csv : str, optional
        File contents to write as they are.
    calibration : bool
        Write the contract's camera.yaml and plane.yaml (64x48 image).
    manifest : str, optional
        The whole manifest text (default the contract's).
    """
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    if video:
        write_video(root / "run.avi", n)
    else:
        write_frames(root / "frames", names or [f"f{i}.png" for i in range(n)])
    text = manifest if manifest is not None else manifest_text(
        fps=fps, video="run.avi" if video else None, extra=extra)
    (root / "session.toml").write_text(text, encoding="utf-8")
    for fname, content in (("frames.csv", frames_csv), ("encoders.csv", encoders_csv),
                           ("annotations.csv", annotations_csv)):
        if content is not None:
            (root / fname).write_bytes(content.encode("utf-8") if isinstance(content, str)
                                       else content)
    if calibration:
        cal = root / "calibration"
        cal.mkdir()
        (cal / "camera.yaml").write_text(CONTRACT_CAMERA_YAML)
        (cal / "plane.yaml").write_text(CONTRACT_PLANE_YAML)
    return root
