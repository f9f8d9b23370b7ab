"""``calibration/camera.yaml`` and ``calibration/plane.yaml`` (OpenCV FileStorage YAML).

Both are read with ``cv2.FileStorage``, which also reads the ``%YAML:1.0``
files of OpenCV 4.x. Writes are atomic: a temporary file in the same folder
is renamed over the target, so a crash never leaves half a calibration.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import cv2
import numpy as np

from ..geometry.camera import CameraModel
from ..geometry.plane import PlaneHomography
from .errors import SessionError


def _open_read(path: Path) -> cv2.FileStorage:
    if not path.is_file():
        raise SessionError(path, "file does not exist")
    if path.stat().st_size == 0:
        raise SessionError(path, "empty file")
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_FORMAT_YAML)
    except (cv2.error, SystemError) as e:  # the binding raises SystemError on some parse errors
        detail = getattr(e, "err", None) or "parse error"
        raise SessionError(path, f"not OpenCV FileStorage YAML ({detail})") from None
    if not fs.isOpened():
        raise SessionError(path, "cannot be read as OpenCV FileStorage YAML")
    return fs


def _node(fs, path, key):
    try:
        return fs.getNode(key)
    except (cv2.error, SystemError) as e:
        raise SessionError(path, f"'{key}' cannot be read ({_cv_reason(e)})") from None


def _cv_reason(e) -> str:
    """The short reason of an OpenCV error (its message without the source location)."""
    text = getattr(e, "err", None) or str(e)
    return text.strip().splitlines()[-1] if text.strip() else type(e).__name__


def _matrix(fs, path, key, shape=None) -> np.ndarray:
    node = _node(fs, path, key)
    if node.empty():
        raise SessionError(path, f"missing required field '{key}'")
    try:
        m = node.mat()
    except (cv2.error, SystemError) as e:
        # e.g. a file cut short: rows/cols/dt/data missing or of the wrong type
        raise SessionError(path, f"'{key}' is not a valid !!opencv-matrix (rows, cols, dt and "
                           f"data; OpenCV: {_cv_reason(e)})") from None
    if m is None:
        raise SessionError(path, f"'{key}' is not an !!opencv-matrix")
    m = np.asarray(m, dtype=np.float64)
    if shape is not None and m.shape != shape:
        raise SessionError(path, f"'{key}' must be {shape[0]}x{shape[1]}, got {m.shape}")
    if not np.isfinite(m).all():
        raise SessionError(path, f"'{key}' has values that are not finite")
    return m


def _real(fs, path, key, default=float("nan")) -> float:
    node = _node(fs, path, key)
    if node.empty():
        return default
    if not (node.isReal() or node.isInt()):
        raise SessionError(path, f"'{key}' must be a number")
    return float(node.real())


def _size(fs, path, key) -> int:
    node = _node(fs, path, key)
    if node.empty():
        raise SessionError(path, f"missing required field '{key}'")
    if not node.isInt() or node.real() <= 0:
        raise SessionError(path, f"'{key}' must be a positive integer (pixels)")
    return int(node.real())


def read_camera(path, default_model: str | None = None) -> CameraModel:
    """Read ``camera.yaml`` into a `CameraModel`.

    Parameters
    ----------
    path : str or Path
    default_model : {'fisheye', 'pinhole'}, optional
        The model when the file has no ``camera_model`` (files written by
        OpenCV's own samples have none). Without it, 4 distortion coefficients
        mean fisheye and any other number pinhole.

    Raises
    ------
    SessionError
        Naming the field: missing, not a matrix of the right shape, not finite,
        an unknown model, a coefficient count the model does not have.
    """
    path = Path(path)
    fs = _open_read(path)
    try:
        model_node = _node(fs, path, "camera_model")
        model = None
        if not model_node.empty():
            model = model_node.string().strip()
            if model not in ("fisheye", "pinhole"):
                raise SessionError(path, "'camera_model' must be fisheye or pinhole, got "
                                   f"{model or model_node.real()!r}")
        size = (_size(fs, path, "image_width"), _size(fs, path, "image_height"))
        K = _matrix(fs, path, "camera_matrix", (3, 3))
        D = _matrix(fs, path, "distortion_coefficients")
        if min(D.shape) != 1:
            raise SessionError(path, f"'distortion_coefficients' must be 1xN, got {D.shape}")
        D = D.ravel()
        rms = _real(fs, path, "rms_px")
    finally:
        fs.release()
    if model is None:
        model = default_model or ("fisheye" if D.size == 4 else "pinhole")
    try:
        return CameraModel(model, K, D, size, rms)
    except ValueError as e:
        raise SessionError(path, str(e)) from None


def read_plane(path) -> PlaneHomography:
    """Read ``plane.yaml`` into a `PlaneHomography`."""
    path = Path(path)
    fs = _open_read(path)
    try:
        H = _matrix(fs, path, "world_to_normalized", (3, 3))
        rms = _real(fs, path, "rms_mm")
    finally:
        fs.release()
    try:
        return PlaneHomography(H, rms)
    except ValueError as e:
        raise SessionError(path, str(e)) from None


def _default_file_mode() -> int:
    """The mode ``open()`` gives a new file here: 0o666 less the user's umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


#: The plane fit's RMS above which `info` and `replay` say it cannot be right: a sound
#: calibration is well under a millimetre, a rough one a few.
SUSPECT_PLANE_RMS_MM = 5.0


def plane_rms_problem(path, plane: PlaneHomography) -> str | None:
    """A line saying why a ``plane.yaml``'s own RMS is too high to trust, or None."""
    if not np.isfinite(plane.rms_mm) or plane.rms_mm <= SUSPECT_PLANE_RMS_MM:
        return None
    return (f"{path}: the plane fit's RMS is {plane.rms_mm:.1f} mm (a sound calibration is "
            f"well under {SUSPECT_PLANE_RMS_MM:g} mm): every marker is mapped that far off the "
            "arm; check [calibration.plane] (squares, square_mm, dictionary) against the board "
            "in calibration/plane.* and run `scara-view calibrate --force` again")


def _atomic_write(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=".yaml", dir=path.parent)
    os.close(fd)
    try:
        # mkstemp makes the file 0600; the calibration is an output like any other.
        os.chmod(tmp, _default_file_mode())
        fs = cv2.FileStorage(tmp, cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_FORMAT_YAML)
        try:
            write(fs)
        finally:
            fs.release()
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_camera(path, camera: CameraModel, extra: dict | None = None) -> None:
    """Write ``camera.yaml`` atomically. `extra` adds scalar or matrix fields."""

    def write(fs):
        fs.write("image_width", int(camera.width))
        fs.write("image_height", int(camera.height))
        fs.write("camera_model", camera.model)
        fs.write("camera_matrix", camera.K)
        fs.write("distortion_coefficients", camera.D.reshape(1, -1))
        if np.isfinite(camera.rms_px):
            fs.write("rms_px", float(camera.rms_px))
        for k, v in (extra or {}).items():
            fs.write(k, v)

    _atomic_write(Path(path), write)


def write_plane(path, plane: PlaneHomography, extra: dict | None = None) -> None:
    """Write ``plane.yaml`` atomically."""

    def write(fs):
        fs.write("world_to_normalized", plane.world_to_normalized)
        if np.isfinite(plane.rms_mm):
            fs.write("rms_mm", float(plane.rms_mm))
        for k, v in (extra or {}).items():
            fs.write(k, v)

    _atomic_write(Path(path), write)
