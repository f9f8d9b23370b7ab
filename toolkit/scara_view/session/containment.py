"""A session stays in its folder: every path it names must resolve inside it.

Sessions are passed around; a manifest that names ``[frames] video =
"../../home/me/.ssh/id_rsa"`` or a ``frames/`` entry that is a symlink to
``/etc`` must not make a command read (and log, and export) files from
elsewhere. `check_inside` refuses such a path with one line naming it; the
user can allow it with ``--allow-outside`` (``Session(..., allow_outside=True)``).
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import SessionError

HOW_TO_ALLOW = "pass --allow-outside to read it anyway"


def resolve_root(root: Path) -> Path:
    """The session folder with every symlink resolved (a symlinked session folder is fine)."""
    return Path(root).resolve()


def check_inside(real_root: Path, path: Path, what: str, where: str | None = None) -> Path:
    """Return `path` when it resolves inside `real_root`, else raise `SessionError`.

    Parameters
    ----------
    real_root : Path
        `resolve_root` of the session folder.
    path : Path
        The path as the session names it (may not exist yet).
    what : str
        What it is, for the message (``"[frames] video"``, ``"calibration file"``).
    where : str, optional
        The field at fault, when the path comes from the manifest.
    """
    real = Path(os.path.realpath(path))
    if real != real_root and real_root not in real.parents:
        raise SessionError(path, f"{what} resolves to {real}, outside the session folder "
                           f"{real_root}: {HOW_TO_ALLOW}", where)
    return path


def check_folder_entries(real_root: Path, folder: Path, names, what: str) -> None:
    """`check_inside` for the entries of one folder, resolving only those that are symlinks.

    One ``scandir`` and no per-file ``realpath`` unless a name is a symlink, so a
    folder of 60 000 frames is checked in milliseconds.
    """
    check_inside(real_root, folder, f"{what} folder")
    wanted = set(names)
    with os.scandir(folder) as it:
        for entry in it:
            if entry.name in wanted and entry.is_symlink():
                check_inside(real_root, Path(entry.path), what)
