"""``session.toml`` for a session made from a recording.

A bag has frames, joint angles and perhaps the lens, but not the rig: the
markers' colours and sizes, the link lengths, the calibration targets. They
come from a manifest the user already has (``--manifest``, edited with
`tomlkit` so that its comments survive), or else from the session contract's
example with a comment on top telling the user what to edit.

Either way ``[session] name`` and ``description`` are set to say where the
session came from, and ``[camera] model`` is set from the bag's CameraInfo
when the manifest does not state one.
"""

from __future__ import annotations

from pathlib import Path

from ..session.errors import SessionError
from ..session.handmade import CONTRACT_MANIFEST
from ..session.manifest import load_manifest

EDIT_ME = """\
# Written by scara-view from the session contract's example values: they are not your rig's.
# Edit [arm] link_lengths_mm, each [[markers]] diameter_mm and hsv_ranges, and the
# [calibration.intrinsics] / [calibration.plane] targets before calibrating or replaying
# (or import again with --manifest YOUR_RIG.toml).
"""


def manifest_file(path) -> Path:
    """The ``session.toml`` that ``--manifest`` names (a session folder names its own)."""
    path = Path(path)
    return path / "session.toml" if path.is_dir() else path


def check_user_manifest(path) -> Path:
    """Validate a ``--manifest`` file before any long work; return the file."""
    p = manifest_file(path)
    load_manifest(p)  # raises SessionError naming the file and the field
    return p


def stated_camera_model(raw: dict | None) -> str | None:
    """The ``[camera] model`` a manifest states, None when it leaves it to the default."""
    cam = (raw or {}).get("camera")
    return cam.get("model") if isinstance(cam, dict) else None


def manifest_text(*, name: str, description: str, user_manifest: Path | None = None,
                  camera_model: str | None = None) -> tuple[str, list[str]]:
    """The text of the new session's ``session.toml``.

    Parameters
    ----------
    name, description : str
        ``[session]`` values.
    user_manifest : Path, optional
        A validated manifest (`check_user_manifest`); without it the
        contract's example is used, under a comment saying what to edit.
    camera_model : {'fisheye', 'pinhole'}, optional
        Set as ``[camera] model`` unless the manifest states a model.

    Returns
    -------
    text : str
    notes : list of str
    """
    import tomlkit

    notes = []
    if user_manifest is not None:
        src = user_manifest.read_text(encoding="utf-8-sig")
    else:
        src = EDIT_ME + CONTRACT_MANIFEST
        notes.append("session.toml holds the contract's example rig (markers, link lengths, "
                     "targets): edit it to match yours, or import with --manifest")
    try:
        doc = tomlkit.parse(src)
    except Exception as e:  # tomlkit's parse errors; the manifest was validated by tomllib
        raise SessionError(user_manifest or "session.toml", f"cannot be edited as TOML ({e})") from None
    sess = doc.get("session")
    if sess is None:
        sess = tomlkit.table()
        doc["session"] = sess
    sess["name"] = name
    sess["description"] = description
    if camera_model is not None:
        cam = doc.get("camera")
        stated = cam.get("model") if cam is not None else None
        if user_manifest is None or stated is None:
            if cam is None:
                cam = tomlkit.table()
                doc["camera"] = cam
            cam["model"] = camera_model
            if user_manifest is not None:
                notes.append(f"{user_manifest.name} states no [camera] model: set it to "
                             f"{camera_model}, the bag's CameraInfo lens")
    return tomlkit.dumps(doc), notes
