"""Write what `tune` learnt into ``session.toml``, keeping everything else as it was.

The manifest is edited with tomlkit, which keeps comments, blank lines,
key order and number formats: only the ``hsv_ranges`` value of each tuned
marker changes (its trailing comment stays) and a ``diameter_px`` line is
set after it (replaced if present). Every other byte of the file is kept.
The file is written to a temporary name and renamed over the original, after
the original was copied to ``session.toml.bak`` (or ``.bak1``, ``.bak2`` ...
when a backup is already there: no backup is ever overwritten).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import tomlkit
from tomlkit.items import Array

from ..session.errors import SessionError
from ..session.manifest import load_manifest


def _array(value, like=None) -> Array:
    arr = tomlkit.item(value)
    if like is not None and hasattr(like, "trivia"):
        arr.trivia.comment_ws = like.trivia.comment_ws
        arr.trivia.comment = like.trivia.comment
    return arr


def _insert_after(table, after: str, key: str, item, newline: str) -> None:
    """Put ``key = item`` on the line after `after`'s (not at the table's end, which may be past
    comments that belong to the next table)."""
    item.trivia.trail = newline
    body = table.value.body
    idx = next((i for i, (k, _) in enumerate(body) if k is not None and k.key == after), None)
    if idx is None or idx + 1 >= len(body):
        table[key] = item
        table.value.body[-1][1].trivia.trail = newline
        return
    table.value._insert_at(idx + 1, key, item)  # tomlkit has no public insert-after


def updated_text(path, updates: dict[str, dict]) -> str:
    """The manifest's text with `updates` applied.

    Parameters
    ----------
    path : Path
        ``session.toml``.
    updates : dict
        ``{marker name: {"hsv_ranges": [...], "diameter_px": [lo, hi]}}``
        (`TuneResult.updates`).

    Returns
    -------
    str
        The new text; it is read back and validated before it is returned.
    """
    path = Path(path)
    raw = path.read_bytes()
    bom = raw.startswith(b"\xef\xbb\xbf")
    text = raw.decode("utf-8-sig")  # bytes, not read_text: CRLF line ends stay as they are
    newline = "\r\n" if "\r\n" in text else "\n"
    doc = tomlkit.parse(text)
    tables = doc.get("markers")
    done = set()
    for t in tables or []:
        name = t.get("name", t.get("role"))
        if name not in updates:
            continue
        up = updates[name]
        if "hsv_ranges" in up:
            t["hsv_ranges"] = _array(up["hsv_ranges"], t.get("hsv_ranges"))
        if "diameter_px" in up:
            item = _array([float(x) for x in up["diameter_px"]], t.get("diameter_px"))
            if "diameter_px" in t:
                t["diameter_px"] = item
            else:
                _insert_after(t, "hsv_ranges", "diameter_px", item, newline)
        done.add(name)
    missing = set(updates) - done
    if missing:
        raise SessionError(path, f"no [[markers]] table named {', '.join(sorted(missing))}")
    out = tomlkit.dumps(doc)
    return "\ufeff" + out if bom else out


def backup_path(path: Path) -> Path:
    """``session.toml.bak``, or the first ``.bakN`` not yet taken."""
    cand = path.with_name(path.name + ".bak")
    n = 1
    while cand.exists():
        cand = path.with_name(f"{path.name}.bak{n}")
        n += 1
    return cand


def write_updates(path, updates: dict[str, dict]) -> Path:
    """Apply `updates` to ``session.toml`` in place; return the backup's path.

    The new text is validated (`load_manifest` on a temporary copy) before
    the original is touched.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "session.toml"
    new = updated_text(path, updates)
    tmp = path.with_name(f".{path.name}.tune-partial")
    tmp.write_bytes(new.encode("utf-8"))
    try:
        load_manifest(tmp)
    except SessionError as e:
        tmp.unlink(missing_ok=True)
        raise SessionError(path, f"the tuned manifest would not be valid ({e}); nothing "
                           "was written") from None
    bak = backup_path(path)
    shutil.copy2(path, bak)
    os.replace(tmp, path)
    return bak
