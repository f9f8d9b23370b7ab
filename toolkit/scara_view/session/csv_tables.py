"""The CSV files of a session, read leniently in form and strictly in content.

Every session CSV (``frames.csv``, ``encoders.csv``, ``annotations.csv``) is
read the same way, so that files written by spreadsheets and other tools read:

* UTF-8, with or without a byte-order mark (Excel writes one);
* LF or CRLF line endings;
* whitespace around header names and cells is ignored;
* blank lines are skipped;
* extra columns are allowed and ignored;
* column order does not matter.

What is not accepted: a file that is not UTF-8, a missing header, a header
naming a column twice, a row with more cells than the header.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

from .errors import SessionError


@dataclass(frozen=True)
class Table:
    """A CSV file: its columns and its rows.

    Attributes
    ----------
    path : Path
        The file.
    columns : tuple of str
        Header names, stripped.
    rows : list of (int, dict)
        ``(line number, {column: stripped cell})`` for each non-blank row;
        a cell missing from a short row is ``""``.
    """

    path: Path
    columns: tuple[str, ...]
    rows: list[tuple[int, dict[str, str]]]

    def has(self, *names: str) -> bool:
        """True when every one of `names` is a column."""
        return all(n in self.columns for n in names)


def read_table(path) -> Table:
    """Read a session CSV file.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Table

    Raises
    ------
    SessionError
        The file is not UTF-8, has no header, names a column twice or has a
        row longer than its header.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise SessionError(path, f"not UTF-8 text (byte {e.start})") from None
    except OSError as e:
        raise SessionError(path, f"cannot be read: {e.strerror}") from None
    reader = csv.reader(io.StringIO(text, newline=""))
    columns: tuple[str, ...] | None = None
    rows: list[tuple[int, dict[str, str]]] = []
    try:
        for cells in reader:
            cells = [c.strip() for c in cells]
            if not any(cells):
                continue
            line = reader.line_num
            if columns is None:
                columns = tuple(cells)
                dup = sorted({c for c in columns if columns.count(c) > 1})
                if dup:
                    raise SessionError(path, f"column {dup[0]!r} appears twice in the header",
                                       f"line {line}")
                continue
            if len(cells) > len(columns):
                raise SessionError(
                    path, f"row has {len(cells)} cells but the header has {len(columns)} columns",
                    f"line {line}",
                )
            cells += [""] * (len(columns) - len(cells))
            rows.append((line, dict(zip(columns, cells, strict=True))))
    except csv.Error as e:
        raise SessionError(path, f"not valid CSV: {e}", f"line {reader.line_num}") from None
    if columns is None:
        raise SessionError(path, "empty: needs a header row naming the columns")
    return Table(path, columns, rows)


def number(table: Table, line: int, row: dict[str, str], key: str) -> float:
    """The finite number in cell `key` of a row, or a `SessionError` naming the row."""
    cell = row.get(key, "")
    if cell == "":
        raise SessionError(table.path, f"'{key}' is empty", f"line {line}")
    try:
        v = float(cell)
    except ValueError:
        raise SessionError(table.path, f"'{key}' = {cell!r} is not a number",
                           f"line {line}") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise SessionError(table.path, f"'{key}' = {cell!r} is not finite", f"line {line}")
    return v
