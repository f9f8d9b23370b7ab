"""The one error type of session input: says which file, which field or row, and what is wrong."""

from __future__ import annotations

from pathlib import Path


class SessionError(ValueError):
    """Bad session input.

    Parameters
    ----------
    path : str or Path
        The file (or folder) at fault.
    message : str
        What is wrong, in one line.
    where : str, optional
        The field (``markers[2].hsv_ranges``) or row (``row 14``) at fault.
    """

    def __init__(self, path, message: str, where: str | None = None):
        self.path = Path(path)
        self.where = where
        self.message = message
        loc = f"{self.path}" + (f": {where}" if where else "")
        super().__init__(f"{loc}: {message}")
