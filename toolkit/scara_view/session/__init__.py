"""Session I/O: the folder format of ``docs/session-format.md``, read lazily and validated."""

from .annotations import read_annotations
from .calibration_files import read_camera, read_plane, write_camera, write_plane
from .encoders import EncoderTrack, read_encoders
from .errors import SessionError
from .frames import Frame, natural_key
from .manifest import Manifest, MarkerSpec, TargetSpec, load_manifest
from .session import Session

__all__ = [
    "EncoderTrack",
    "Frame",
    "Manifest",
    "MarkerSpec",
    "Session",
    "SessionError",
    "TargetSpec",
    "load_manifest",
    "natural_key",
    "read_annotations",
    "read_camera",
    "read_encoders",
    "read_plane",
    "write_camera",
    "write_plane",
]
