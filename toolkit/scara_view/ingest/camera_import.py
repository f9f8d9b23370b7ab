"""`import_camera_info`: a ROS camera_info YAML (``ost.yaml``) -> ``calibration/camera.yaml``.

The session's ``[camera] model`` decides the lens model when the manifest
states one (see `scara_view.ingest.camera_info`); the file's image size must
be the frames' size.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..geometry.camera import CameraModel
from ..session.calibration_files import write_camera
from ..session.errors import SessionError
from ..session.session import Session
from .camera_info import CameraInfoError, to_camera
from .manifest import stated_camera_model
from .ros_yaml import read_ros_yaml


@dataclass
class CameraImport:
    """What `import_camera_info` did: the camera, where it went, and what to know."""

    camera: CameraModel
    path: Path
    source: Path
    distortion_model: str
    replaced: bool = False
    notes: list[str] = field(default_factory=list)


def import_camera_info(file, session, *, force: bool = False) -> CameraImport:
    """Write a session's ``calibration/camera.yaml`` from a ROS camera_info YAML.

    Parameters
    ----------
    file : str or Path
        The camera_info YAML (``ost.yaml`` of ``camera_calibration``).
    session : Session or str or Path
    force : bool
        Replace an existing ``camera.yaml``.

    Returns
    -------
    CameraImport

    Raises
    ------
    SessionError
        Naming the file and the field: unreadable YAML, missing fields, a lens
        model it cannot be, an image size that is not the frames', an existing
        ``camera.yaml`` without `force`.
    """
    file = Path(file)
    s = session if isinstance(session, Session) else Session(session)
    info, notes = read_ros_yaml(file)
    stated = stated_camera_model(s.manifest.raw)
    try:
        camera, more = to_camera(info, stated)
    except CameraInfoError as e:
        raise SessionError(file, str(e)) from None
    notes += more
    if stated is None and camera.model != s.manifest.camera_model:
        notes.append(f"session.toml states no [camera] model (calibrate would fit "
                     f"{s.manifest.camera_model}): add model = \"{camera.model}\" under [camera]")
    fw, fh = s.image_size
    if (fw, fh) != camera.image_size:
        raise SessionError(file, f"is for {camera.width}x{camera.height} images but the frames of "
                           f"{s.root} are {fw}x{fh}")
    path = s.calibration_dir / "camera.yaml"
    old = None
    replaced = path.exists()
    if replaced:
        if not force:
            raise SessionError(path, "already exists; use --force to replace it")
        try:
            old = s.camera
        except SessionError:
            old = None
    write_camera(path, camera, {"imported_from": file.name})
    plane = s.calibration_dir / "plane.yaml"
    changed = old is None or old.model != camera.model or not (
        np.array_equal(old.K, camera.K) and np.array_equal(old.D, camera.D))
    if plane.exists() and changed:
        notes.append("calibration/plane.yaml was fitted with another camera: refit it with "
                     f"scara-view calibrate {s.root} --force")
    s.reload()
    return CameraImport(camera, path, file, info.distortion_model, replaced, notes)
