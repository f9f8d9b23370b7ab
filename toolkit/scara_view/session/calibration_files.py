"""``calibration/camera.yaml`` and ``calibration/plane.yaml`` (OpenCV FileStorage YAML).

Both are written by ``cv2.FileStorage``. Writes are atomic: a temporary file
in the same folder is renamed over the target, so a crash never leaves half a
calibration.

They are read by ruamel.yaml, not by ``cv2.FileStorage``: OpenCV's YAML
parser writes past its buffers on some malformed files (a matrix whose
``data`` key is mangled to ``data[``, a ``cols`` key cut up), and a process
that reads one aborts (``malloc(): invalid size``) or goes on with a
corrupted heap. A session is a folder people pass around, so its files are
read by a parser that can only raise. The reader takes what OpenCV 4.x
(``%YAML:1.0``) and 5 (``%YAML 1.2``) write and what OpenCV reads of it:
``!!opencv-matrix`` mappings of ``rows``, ``cols``, ``dt`` and ``data``,
integers and reals, quoted or plain strings, fields it does not know
(ignored, whatever their tags).
"""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

import cv2
import numpy as np

from ..geometry.camera import CameraModel
from ..geometry.plane import PlaneHomography
from .errors import SessionError

#: OpenCV 4.x's header, which is not a YAML directive (YAML's is ``%YAML 1.x``).
_OPENCV4_HEADER = re.compile(r"\A\s*%YAML:\d\.\d[^\n]*\n")


#: The largest image side a calibration may be for (pixels): no camera comes near it, and a
#: size beyond it is a broken file, not a camera.
MAX_IMAGE_SIDE = 1_000_000

#: The largest calibration file read (bytes); OpenCV writes a few kilobytes.
MAX_FILE_BYTES = 16 * 1024 * 1024

#: ``dt`` of a one-channel matrix: OpenCV's type letters (``d`` double, ``f`` float, ``i``
#: int, ...), optionally with a count of 1.
_ONE_CHANNEL = re.compile(r"1?[a-zA-Z]")


class _Matrix(dict):
    """A mapping tagged ``!!opencv-matrix``."""


def _yaml():
    """A pure-Python safe YAML loader that knows OpenCV's matrix tag."""
    from ruamel.yaml import YAML
    from ruamel.yaml.constructor import SafeConstructor
    from ruamel.yaml.nodes import MappingNode, SequenceNode

    class Constructor(SafeConstructor):
        """YAML's safe types, ``!!opencv-matrix`` as `_Matrix`, any other tag untagged."""

    def matrix(loader, node):
        data = _Matrix()
        yield data
        data.update(loader.construct_mapping(node, deep=True))

    def untagged(loader, node):
        if isinstance(node, MappingNode):
            return loader.construct_mapping(node, deep=True)
        if isinstance(node, SequenceNode):
            return loader.construct_sequence(node, deep=True)
        return loader.construct_scalar(node)

    Constructor.add_constructor("tag:yaml.org,2002:opencv-matrix", matrix)
    Constructor.add_constructor(None, untagged)
    yaml = YAML(typ="safe", pure=True)
    yaml.Constructor = Constructor
    return yaml


def _load(path: Path) -> dict:
    """The top-level mapping of an OpenCV FileStorage YAML file (`SessionError` if none)."""
    from ruamel.yaml.error import YAMLError

    if not path.is_file():
        raise SessionError(path, "file does not exist")
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise SessionError(path, f"is {size} bytes; a calibration file is a few kilobytes "
                               f"(at most {MAX_FILE_BYTES} bytes are read)")
        data = path.read_bytes()
    except OSError as e:
        raise SessionError(path, f"cannot be read ({e.strerror})") from None
    if not data:
        raise SessionError(path, "empty file")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise SessionError(path, "not UTF-8 text, as OpenCV FileStorage YAML is") from None
    text = _OPENCV4_HEADER.sub("", text, count=1)
    try:
        doc = next(iter(_yaml().load_all(text)), None)
    except YAMLError as e:
        first = " ".join(str(e).strip().split())
        raise SessionError(path, f"not OpenCV FileStorage YAML ({first[:160]})") from None
    except (ValueError, TypeError, RecursionError) as e:  # what a hostile scalar can raise
        raise SessionError(path, f"not OpenCV FileStorage YAML ({type(e).__name__})") from None
    if not isinstance(doc, dict):
        raise SessionError(path, "cannot be read as OpenCV FileStorage YAML (no top-level "
                           "mapping of fields)")
    return doc


def _number(value) -> bool:
    """Whether a YAML value is a number as OpenCV reads one (an int or a real, not a bool)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _matrix(doc, path, key, shape=None) -> np.ndarray:
    if key not in doc or doc[key] is None:
        raise SessionError(path, f"missing required field '{key}'")
    m = doc[key]
    if not isinstance(m, _Matrix):
        raise SessionError(path, f"'{key}' is not an !!opencv-matrix")
    rows, cols, data = m.get("rows"), m.get("cols"), m.get("data")
    if not (isinstance(rows, int) and isinstance(cols, int) and not isinstance(rows, bool)
            and not isinstance(cols, bool) and rows > 0 and cols > 0):
        raise SessionError(path, f"'{key}' is not a valid !!opencv-matrix (rows and cols must "
                           f"be positive integers, got {rows!r} and {cols!r})")
    if not (isinstance(m.get("dt"), str) and _ONE_CHANNEL.fullmatch(m["dt"].strip())):
        raise SessionError(path, f"'{key}' is not a valid !!opencv-matrix (dt must be one "
                           f"channel's type such as d, got {m.get('dt')!r})")
    if not isinstance(data, list) or not all(_number(v) for v in data):
        raise SessionError(path, f"'{key}' is not a valid !!opencv-matrix (data must be a "
                           "list of numbers)")
    if len(data) != rows * cols:
        raise SessionError(path, f"'{key}' is not a valid !!opencv-matrix (rows x cols = "
                           f"{rows} x {cols} but data has {len(data)} values)")
    try:
        m = np.array(data, dtype=np.float64).reshape(rows, cols)
    except OverflowError:  # an integer beyond a double
        raise SessionError(path, f"'{key}' has values that are not finite") from None
    if shape is not None and m.shape != shape:
        raise SessionError(path, f"'{key}' must be {shape[0]}x{shape[1]}, got {m.shape}")
    if not np.isfinite(m).all():
        raise SessionError(path, f"'{key}' has values that are not finite")
    return m


def _real(doc, path, key, default=float("nan")) -> float:
    if key not in doc or doc[key] is None:
        return default
    if not _number(doc[key]):
        raise SessionError(path, f"'{key}' must be a number")
    try:
        return float(doc[key])
    except OverflowError:  # an integer beyond a double
        raise SessionError(path, f"'{key}' is too large") from None


def _size(doc, path, key) -> int:
    if key not in doc or doc[key] is None:
        raise SessionError(path, f"missing required field '{key}'")
    v = doc[key]
    if not (isinstance(v, int) and not isinstance(v, bool)) or not 0 < v <= MAX_IMAGE_SIDE:
        raise SessionError(path, f"'{key}' must be a positive integer (pixels) up to "
                           f"{MAX_IMAGE_SIDE}")
    return v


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
    doc = _load(path)
    model = None
    if doc.get("camera_model") is not None:
        value = doc["camera_model"]
        model = value.strip() if isinstance(value, str) else value
        if model not in ("fisheye", "pinhole"):
            raise SessionError(path, f"'camera_model' must be fisheye or pinhole, got {model!r}")
    size = (_size(doc, path, "image_width"), _size(doc, path, "image_height"))
    K = _matrix(doc, path, "camera_matrix", (3, 3))
    D = _matrix(doc, path, "distortion_coefficients")
    if min(D.shape) != 1:
        raise SessionError(path, f"'distortion_coefficients' must be 1xN, got {D.shape}")
    D = D.ravel()
    rms = _real(doc, path, "rms_px")
    if model is None:
        model = default_model or ("fisheye" if D.size == 4 else "pinhole")
    try:
        return CameraModel(model, K, D, size, rms)
    except ValueError as e:
        raise SessionError(path, str(e)) from None


def read_plane(path) -> PlaneHomography:
    """Read ``plane.yaml`` into a `PlaneHomography`."""
    path = Path(path)
    doc = _load(path)
    H = _matrix(doc, path, "world_to_normalized", (3, 3))
    rms = _real(doc, path, "rms_mm")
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
