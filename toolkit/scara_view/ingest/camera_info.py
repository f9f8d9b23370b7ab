"""ROS ``sensor_msgs/CameraInfo`` <-> the session's `CameraModel`.

A CameraInfo (a message in a bag, or the camera_info YAML that
``camera_calibration`` writes as ``ost.yaml``) holds the image size, a
``distortion_model`` name, the coefficients ``D``, the camera matrix ``K``,
and for stereo the rectification ``R`` and projection ``P``. scara-view
works on the raw image with ``K`` and ``D`` only.

Lens models::

    ROS distortion_model              scara-view [camera] model
    equidistant (fisheye)             fisheye   (cv2.fisheye, k1..k4)
    plumb_bob, rational_polynomial    pinhole   (cv2 standard, 5 / 8 coefficients)

When the session states its ``[camera] model``, the session decides: some
tools write ``plumb_bob`` for a 4-coefficient fisheye fit, so a file that
disagrees is read as the session says, and the disagreement is reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry.camera import CameraModel

FISHEYE_NAMES = ("equidistant", "fisheye", "kannala_brandt", "kannala-brandt", "kb4")
PINHOLE_NAMES = ("plumb_bob", "rational_polynomial", "radtan", "radial-tangential", "brown")
PINHOLE_SIZES = (4, 5, 8, 12, 14)


class CameraInfoError(ValueError):
    """A CameraInfo that gives no usable camera (the caller names the file or topic)."""


@dataclass
class RosCameraInfo:
    """The fields of a CameraInfo that matter here.

    ``roi`` is ``(x_offset, y_offset, width, height)``; all zero means the
    whole image. ``binning`` is ``(x, y)``; 0 and 1 both mean none.
    """

    width: int
    height: int
    distortion_model: str
    D: np.ndarray
    K: np.ndarray
    R: np.ndarray = field(default_factory=lambda: np.eye(3))
    P: np.ndarray | None = None
    binning: tuple[int, int] = (0, 0)
    roi: tuple[int, int, int, int] = (0, 0, 0, 0)
    camera_name: str = ""


def lens_of(distortion_model: str) -> str | None:
    """``"fisheye"`` / ``"pinhole"`` for a ROS distortion model name, None when unknown."""
    name = (distortion_model or "").strip().lower()
    if name in FISHEYE_NAMES:
        return "fisheye"
    if name in PINHOLE_NAMES:
        return "pinhole"
    return None


def _field(msg, *names):
    for n in names:
        if hasattr(msg, n):
            return getattr(msg, n)
    raise CameraInfoError(f"has no field {' or '.join(names)}")


def from_message(msg) -> RosCameraInfo:
    """A CameraInfo message as rosbags deserializes it (ROS 1 ``D K R P`` or ROS 2 ``d k r p``)."""
    K = np.asarray(_field(msg, "k", "K"), dtype=np.float64)
    R = np.asarray(_field(msg, "r", "R"), dtype=np.float64)
    P = np.asarray(_field(msg, "p", "P"), dtype=np.float64)
    D = np.asarray(_field(msg, "d", "D"), dtype=np.float64).ravel()
    if K.size != 9:
        raise CameraInfoError(f"K has {K.size} values, not 9")
    roi = getattr(msg, "roi", None)
    roi_t = (0, 0, 0, 0) if roi is None else (int(roi.x_offset), int(roi.y_offset),
                                              int(roi.width), int(roi.height))
    return RosCameraInfo(
        width=int(msg.width), height=int(msg.height),
        distortion_model=str(getattr(msg, "distortion_model", "") or ""),
        D=D, K=K.reshape(3, 3),
        R=R.reshape(3, 3) if R.size == 9 else np.eye(3),
        P=P.reshape(3, 4) if P.size == 12 else None,
        binning=(int(getattr(msg, "binning_x", 0)), int(getattr(msg, "binning_y", 0))),
        roi=roi_t,
    )


def _fit_coefficients(D: np.ndarray, model: str, file_lens: str | None, notes: list[str]):
    n = D.size
    if model == "fisheye":
        if n == 4:
            return D
        if n == 0:
            notes.append("no distortion coefficients: an ideal fisheye (k1..k4 = 0)")
            return np.zeros(4)
        if n > 4 and file_lens == "fisheye" and not np.any(D[4:]):
            notes.append(f"{n} coefficients, the last {n - 4} zero: kept k1..k4")
            return D[:4]
        raise CameraInfoError(f"has {n} distortion coefficients; a fisheye lens has 4 (k1..k4)")
    if n in PINHOLE_SIZES:
        return D
    if n == 0:
        notes.append("no distortion coefficients: an ideal pinhole (all 5 zero)")
        return np.zeros(5)
    if n > PINHOLE_SIZES[-1]:
        raise CameraInfoError(f"has {n} distortion coefficients; a pinhole lens has at most 14")
    size = next(s for s in PINHOLE_SIZES if s > n)
    notes.append(f"{n} distortion coefficients: padded with zeros to OpenCV's {size}")
    return np.concatenate([D, np.zeros(size - n)])


def to_camera(info: RosCameraInfo, session_model: str | None = None
              ) -> tuple[CameraModel, list[str]]:
    """The session camera of a CameraInfo.

    Parameters
    ----------
    info : RosCameraInfo
    session_model : {'fisheye', 'pinhole'}, optional
        The ``[camera] model`` the session states. It decides the lens model;
        without it the file's ``distortion_model`` does.

    Returns
    -------
    camera : CameraModel
        For the image as published: binning and a region of interest are
        applied to ``K`` and to the size.
    notes : list of str
        One line for everything the user should know (a model the session
        overrides, coefficients trimmed, R ignored, binning applied).

    Raises
    ------
    CameraInfoError
        No calibration (``K`` all zero), an unknown distortion model with no
        session model to decide, coefficients that do not fit the model.
    """
    notes: list[str] = []
    K = np.array(info.K, dtype=np.float64).reshape(3, 3)
    if not np.any(K):
        raise CameraInfoError("has no calibration (K is all zero: the camera driver "
                              "publishes an uncalibrated CameraInfo)")
    file_lens = lens_of(info.distortion_model)
    dm = info.distortion_model or "(none)"
    if session_model is None:
        if file_lens is None:
            raise CameraInfoError(f"distortion_model {dm!r} is not one scara-view knows "
                                  f"(fisheye: {', '.join(FISHEYE_NAMES[:1])}; pinhole: "
                                  f"{', '.join(PINHOLE_NAMES[:2])}); set [camera] model in "
                                  "session.toml to say which it is")
        model = file_lens
    else:
        model = session_model
        if file_lens != model:
            notes.append(f"distortion_model is {dm} but session.toml [camera] model = {model}: "
                         f"the coefficients are read as a {model} lens")
    D = _fit_coefficients(np.asarray(info.D, dtype=np.float64).ravel(), model, file_lens, notes)
    width, height = int(info.width), int(info.height)
    bx, by = (max(1, int(b)) for b in info.binning)
    x0, y0, rw, rh = info.roi
    if rw > 0 and rh > 0 and (rw, rh) != (width, height):
        K[0, 2] -= x0
        K[1, 2] -= y0
        width, height = rw, rh
        notes.append(f"region of interest {rw}x{rh} at ({x0}, {y0}) applied to K")
    if bx > 1 or by > 1:
        K[0] /= bx
        K[1] /= by
        width, height = width // bx, height // by
        notes.append(f"binning {bx}x{by} applied to K and the image size")
    R = np.asarray(info.R, dtype=np.float64)
    if R.shape == (3, 3) and np.any(R) and not np.allclose(R, np.eye(3), atol=1e-9):
        notes.append("R is not the identity (a stereo rectification): scara-view works on the "
                     "raw image with K and D, and ignores R and P")
    try:
        camera = CameraModel(model, K, D, (width, height))
    except ValueError as e:
        raise CameraInfoError(str(e)) from None
    return camera, notes


def ros_distortion_model(camera: CameraModel) -> str:
    """The ROS ``distortion_model`` name of a camera (as ``camera_calibration`` names them)."""
    if camera.model == "fisheye":
        return "equidistant"
    if camera.D.size <= 5:
        return "plumb_bob"
    if camera.D.size == 8:
        return "rational_polynomial"
    raise CameraInfoError(f"a pinhole camera with {camera.D.size} coefficients has no ROS "
                          "distortion model (plumb_bob has 5, rational_polynomial 8)")


def from_camera(camera: CameraModel, name: str = "camera") -> RosCameraInfo:
    """The CameraInfo of a monocular camera, as ``camera_calibration`` fills it.

    ``R`` is the identity; ``P`` is ``[K | 0]`` for a fisheye (the calibrator's
    choice at alpha 0) and OpenCV's optimal new camera matrix at alpha 0 for a
    pinhole lens.
    """
    import cv2

    dm = ros_distortion_model(camera)
    D = camera.D
    if camera.model == "fisheye":
        newK = camera.K.copy()
    else:
        D = np.concatenate([D, np.zeros(1)]) if D.size == 4 else D
        newK, _ = cv2.getOptimalNewCameraMatrix(camera.K, D, camera.image_size, 0.0)
    P = np.zeros((3, 4))
    P[:, :3] = newK
    return RosCameraInfo(camera.width, camera.height, dm, np.asarray(D, dtype=np.float64),
                         camera.K.copy(), np.eye(3), P, camera_name=name)
