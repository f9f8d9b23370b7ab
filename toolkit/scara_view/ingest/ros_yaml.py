"""The camera_info YAML of ROS (``ost.yaml``), read and written.

The layout is the one ROS's ``camera_calibration`` (``Calibrator.yaml()``)
and ``camera_calibration_parsers`` (``writeCalibrationYml``) write, in this
key order::

    image_width: 1280
    image_height: 720
    camera_name: narrow_stereo
    camera_matrix:
      rows: 3
      cols: 3
      data: [fx, 0., cx,
             0., fy, cy,
             0., 0., 1.]
    distortion_model: equidistant
    distortion_coefficients:
      rows: 1
      cols: 4
      data: [k1, k2, k3, k4]
    rectification_matrix:      # 3x3
    projection_matrix:         # 3x4

Reading is lenient with what other tools write: an OpenCV ``%YAML:1.0``
header and ``!!opencv-matrix`` tags, a matrix given as a bare list (flat or
nested) instead of ``rows/cols/data``, the misspelt
``distortion_coefficents``, ``camera_model`` in place of
``distortion_model``, and no ``distortion_model`` at all (read as
``plumb_bob``, as ``camera_calibration_parsers`` does). ``R`` and ``P`` are
optional. Writing uses full precision (``camera_calibration`` prints 5 to 6
digits).
"""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

import numpy as np

from ..session.errors import SessionError
from .camera_info import RosCameraInfo, lens_of


def _load(path: Path) -> dict:
    from ruamel.yaml import YAML
    from ruamel.yaml.error import YAMLError

    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise SessionError(path, "not UTF-8 text") from None
    except OSError as e:
        raise SessionError(path, f"cannot be read ({e.strerror})") from None
    text = re.sub(r"^%YAML[: ]?\d\.\d\s*$", "", text, flags=re.M)  # OpenCV's header
    text = text.replace("!!opencv-matrix", "")
    try:
        doc = YAML(typ="safe", pure=True).load(text)
    except YAMLError as e:
        first = str(e).strip().splitlines()
        raise SessionError(path, f"not valid YAML ({' '.join(first[:2])})") from None
    if not isinstance(doc, dict):
        raise SessionError(path, "not a camera_info YAML (expected keys such as image_width, "
                           "camera_matrix, distortion_coefficients)")
    return doc


def _matrix(path, doc, keys, shape, required=True) -> np.ndarray | None:
    key = next((k for k in keys if k in doc), None)
    if key is None:
        if required:
            raise SessionError(path, f"missing required field '{keys[0]}'")
        return None
    node = doc[key]
    rows = cols = None
    if isinstance(node, dict):
        if "data" not in node:
            raise SessionError(path, f"'{key}' has no 'data'")
        rows, cols, data = node.get("rows"), node.get("cols"), node["data"]
    else:
        data = node
    try:
        arr = np.asarray(data, dtype=np.float64)
    except (TypeError, ValueError):
        raise SessionError(path, f"'{key}': data must be a list of numbers, got {data!r}") from None
    if rows is not None and cols is not None:
        if not (isinstance(rows, int) and isinstance(cols, int)) or arr.size != rows * cols:
            raise SessionError(path, f"'{key}': rows x cols = {rows} x {cols} but data has "
                               f"{arr.size} values")
    arr = arr.ravel()
    if shape is not None and arr.size != shape[0] * shape[1]:
        raise SessionError(path, f"'{key}' must have {shape[0]}x{shape[1]} values, got {arr.size}")
    if not np.isfinite(arr).all():
        raise SessionError(path, f"'{key}' has values that are not finite")
    return arr.reshape(shape) if shape is not None else arr


def _size(path, doc, keys) -> int:
    key = next((k for k in keys if k in doc), None)
    if key is None:
        raise SessionError(path, f"missing required field '{keys[0]}'")
    v = doc[key]
    if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
        raise SessionError(path, f"'{key}' must be a positive whole number (pixels), got {v!r}")
    return v


def read_ros_yaml(path) -> tuple[RosCameraInfo, list[str]]:
    """Read a ROS camera_info YAML file.

    Returns
    -------
    info : RosCameraInfo
    notes : list of str
        What was read leniently (no distortion model, a misspelt key).

    Raises
    ------
    SessionError
        Naming the file and the field.
    """
    path = Path(path)
    if not path.is_file():
        raise SessionError(path, "no such file")
    doc = _load(path)
    notes = []
    width = _size(path, doc, ("image_width", "width"))
    height = _size(path, doc, ("image_height", "height"))
    K = _matrix(path, doc, ("camera_matrix", "K", "k"), (3, 3))
    D = _matrix(path, doc, ("distortion_coefficients", "distortion_coefficents", "D", "d"), None)
    if "distortion_coefficents" in doc:
        notes.append("read the misspelt key 'distortion_coefficents'")
    R = _matrix(path, doc, ("rectification_matrix", "R", "r"), (3, 3), required=False)
    P = _matrix(path, doc, ("projection_matrix", "P", "p"), (3, 4), required=False)
    dm = doc.get("distortion_model")
    if dm is None and lens_of(str(doc.get("camera_model", ""))) is not None:
        dm = doc["camera_model"]
        notes.append(f"the distortion model is under 'camera_model' ({dm})")
    if dm is None:
        dm = "plumb_bob"
        notes.append("no distortion_model: read as plumb_bob (as ROS's camera_calibration_parsers do)")
    if not isinstance(dm, str):
        raise SessionError(path, f"'distortion_model' must be text, got {dm!r}")
    name = doc.get("camera_name", "")
    return RosCameraInfo(width, height, dm, D, K, np.eye(3) if R is None else R, P,
                         camera_name=str(name) if name is not None else ""), notes


def _num(x: float) -> str:
    return repr(float(x))


def _flow_matrix(m: np.ndarray) -> str:
    rows = [", ".join(_num(v) for v in row) for row in np.atleast_2d(m)]
    return "[" + (",\n         ").join(rows) + "]"


def ros_yaml_text(info: RosCameraInfo) -> str:
    """The camera_info YAML of `info`, in ``camera_calibration``'s layout and key order."""
    P = info.P if info.P is not None else np.hstack([info.K, np.zeros((3, 1))])
    name = info.camera_name or "camera"
    if not re.fullmatch(r"[A-Za-z0-9_./-]+", name):
        name = '"' + name.replace("\\", "\\\\").replace('"', '\\"') + '"'
    D = np.asarray(info.D, dtype=np.float64).ravel()
    lines = [
        f"image_width: {int(info.width)}",
        f"image_height: {int(info.height)}",
        f"camera_name: {name}",
        "camera_matrix:", "  rows: 3", "  cols: 3", f"  data: {_flow_matrix(info.K)}",
        f"distortion_model: {info.distortion_model}",
        "distortion_coefficients:", "  rows: 1", f"  cols: {D.size}",
        f"  data: [{', '.join(_num(v) for v in D)}]",
        "rectification_matrix:", "  rows: 3", "  cols: 3", f"  data: {_flow_matrix(info.R)}",
        "projection_matrix:", "  rows: 3", "  cols: 4", f"  data: {_flow_matrix(P)}",
    ]
    return "\n".join(lines) + "\n"


def write_ros_yaml(path, info: RosCameraInfo) -> None:
    """Write `info` as a camera_info YAML, atomically (a temporary file renamed)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=".yaml", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(ros_yaml_text(info))
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
