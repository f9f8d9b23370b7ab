"""``results.csv`` and ``results.json`` of a sweep, written as runs finish.

Both files are rewritten atomically (a temporary file renamed over the old)
after every finished run, so an interrupted or killed sweep leaves files that
hold exactly the runs that finished. ``results.json`` is what ``--resume``
reads: a run already there without an error is not run again; a failed run
is run again and its row replaced.
"""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from pathlib import Path

from ..evaluation.report import csv_cell, csv_header

#: Bump when the layout of results.json changes incompatibly.
JSON_VERSION = 1
RUN_COLUMNS = ["run_id", "session_path", "label", "grid"]
TAIL_COLUMNS = ["wall_s", "attempts", "worker", "error"]


def columns() -> list[str]:
    """The columns of results.csv: the run, the report's CSV columns, then timing and error."""
    return RUN_COLUMNS + csv_header() + TAIL_COLUMNS


def _atomic_write_text(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}-", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


class Results:
    """The rows of a sweep's output folder.

    Parameters
    ----------
    folder : path
        ``--out``; created when missing.
    resume : bool
        Read the rows already there (else the files are started afresh, and
        refused when they exist: an earlier sweep is not overwritten by accident).
    """

    def __init__(self, folder, *, resume: bool = False, overwrite: bool = False):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.json_path = self.folder / "results.json"
        self.csv_path = self.folder / "results.csv"
        self.rows: dict[str, dict] = {}
        if self.json_path.exists() and not (resume or overwrite):
            raise FileExistsError(f"{self.json_path} exists: add --resume to go on with that "
                                  "sweep, or --force to start it again")
        if resume and self.json_path.exists():
            try:
                data = json.loads(self.json_path.read_text(encoding="utf-8"))
                rows = data["rows"]
            except (ValueError, KeyError, TypeError) as e:
                raise ValueError(f"{self.json_path}: not the results of a sweep ({e}); move it "
                                 "away or start again with --force") from None
            self.rows = {r["run_id"]: r for r in rows if isinstance(r, dict) and "run_id" in r}

    def done(self, run_id: str) -> bool:
        """True when the run finished without an error in an earlier or this sweep."""
        r = self.rows.get(run_id)
        return r is not None and not r.get("error")

    def add(self, row: dict) -> None:
        """Record a finished run (replacing an earlier failed row of it) and write both files."""
        self.rows[row["run_id"]] = row
        self.write()

    def write(self) -> None:
        rows = list(self.rows.values())
        _atomic_write_text(self.json_path, json.dumps(
            {"version": JSON_VERSION, "columns": columns(), "rows": rows}, indent=1) + "\n")
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        cols = columns()
        w.writerow(cols)
        for r in rows:
            w.writerow([csv_cell(r.get(c)) for c in cols])
        _atomic_write_text(self.csv_path, buf.getvalue())

    @property
    def failures(self) -> int:
        return sum(1 for r in self.rows.values() if r.get("error"))
