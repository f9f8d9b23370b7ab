"""Hostile sessions: Hypothesis strategies that break one file of a small valid session.

`base_session` writes a small contract session (every optional file present,
JPEG and PNG frames, calibration photos); `mutations` draws a list of
`Mutation` s, each of which rewrites one file the way a broken producer, a
bad copy or a hostile sender would: truncated, garbage, empty, in another
encoding, a hostile value in one field or cell (NaN, huge, negative, text), a
field or column removed, a file replaced by a folder.

How many examples run is `SCARA_VIEW_FUZZ_EXAMPLES` (see `examples`).
"""

from __future__ import annotations

import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import tomlkit
from hypothesis import strategies as st

from scara_view.session.handmade import frame_image, write_session, write_video

#: Examples per test in CI; `SCARA_VIEW_FUZZ_EXAMPLES=3000 pytest tests/cli/test_fuzz.py` runs more.
CI_EXAMPLES = 50


def examples(ci: int = CI_EXAMPLES) -> int:
    """Examples per test: `ci`, or ``$SCARA_VIEW_FUZZ_EXAMPLES`` when set (the long mode)."""
    env = os.environ.get("SCARA_VIEW_FUZZ_EXAMPLES")
    return int(env) if env else ci


def long_mode() -> bool:
    return bool(os.environ.get("SCARA_VIEW_FUZZ_EXAMPLES"))


FRAMES_CSV = "file,t\nf0.jpg,0.0\nf1.png,0.5\nf2.png,1.0\nf3.jpg,1.5\n"
ENCODERS_CSV = "t,joint1,joint2\n0.0,0.1,0.2\n0.7,0.15,0.25\n1.5,0.2,0.3\n"
ANNOTATIONS_CSV = "file,marker,u,v\nf0.jpg,base,10.5,20.25\nf1.png,tip,30,40\nf3.jpg,elbow,5,6\n"


def base_session(root: Path, *, video: bool = False) -> Path:
    """A small valid session with every optional file (64x48 frames)."""
    names = ["f0.jpg", "f1.png", "f2.png", "f3.jpg"]
    write_session(root, n=4, names=names, video=video,
                  frames_csv=None if video else FRAMES_CSV, encoders_csv=ENCODERS_CSV,
                  annotations_csv=None if video else ANNOTATIONS_CSV, calibration=True)
    photos = root / "calibration" / "intrinsics"
    photos.mkdir()
    for i in range(2):
        cv2.imwrite(str(photos / f"p{i}.png"), frame_image(i + 7))
    cv2.imwrite(str(root / "calibration" / "plane.png"), frame_image(9))
    return root


def session_files(root: Path) -> list[str]:
    """The files of a session, relative to it, in a fixed order."""
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())


# -- hostile values ------------------------------------------------------------
HOSTILE_NUMBERS = ["nan", "NaN", "inf", "-inf", "1e308", "-1e308", "1e400", "0", "-0", "-1",
                   "1e-320", "9" * 400, "2147483648", "-9223372036854775809", "0x10", "1_000",
                   "１２", "1,5"]
HOSTILE_TEXT = ["", " ", "x", "\x00", "😀", "é", "\"", "'", ",", ";", "\\", "../../etc/passwd",
                "/etc/passwd", "f0.jpg", "frames/f1.png", "run.avi#2", "base", "tip",
                "a" * 5000, "\r", "\u202e", "None", "null", "true"]
hostile_cell = st.sampled_from(HOSTILE_NUMBERS + HOSTILE_TEXT) | st.text(max_size=12) | \
    st.floats(allow_nan=True, allow_infinity=True).map(repr) | \
    st.integers(min_value=-(2 ** 70), max_value=2 ** 70).map(str)


def _toml_value():
    scalars = (st.floats(allow_nan=True, allow_infinity=True) | st.integers(-(2 ** 63), 2 ** 63 - 1)
               | st.booleans() | st.text(max_size=8) | st.sampled_from(HOSTILE_TEXT))
    return st.recursive(scalars, lambda inner: st.lists(inner, max_size=4)
                        | st.dictionaries(st.text("abcxyz_", min_size=1, max_size=6), inner,
                                          max_size=3), max_leaves=8)


# -- mutations -------------------------------------------------------------------
@dataclass
class Mutation:
    """One change to one file of a session (``apply(root)``); ``file`` is relative to it."""

    file: str
    kind: str
    arg: object = None

    def __repr__(self) -> str:  # short, for Hypothesis' falsifying example
        a = repr(self.arg)
        return f"Mutation({self.file!r}, {self.kind!r}, {a[:80]})"

    def apply(self, root: Path) -> None:
        path = root / self.file
        if path.is_dir():  # an earlier mutation made it a folder
            shutil.rmtree(path)
            if self.kind not in ("folder", "delete"):
                path.write_bytes(b"")
        if not path.exists() and self.kind not in ("folder", "delete"):
            return  # deleted by an earlier mutation
        if self.kind == "delete":
            path.unlink(missing_ok=True)
        elif self.kind == "folder":
            path.unlink(missing_ok=True)
            path.mkdir()
        elif self.kind == "empty":
            path.write_bytes(b"")
        elif self.kind == "garbage":
            path.write_bytes(self.arg)
        elif self.kind == "truncate":
            data = path.read_bytes()
            path.write_bytes(data[: int(self.arg * len(data))])
        elif self.kind == "splice":  # overwrite bytes at a relative position
            pos, junk = self.arg
            data = bytearray(path.read_bytes())
            i = int(pos * len(data))
            data[i:i + len(junk)] = junk
            path.write_bytes(bytes(data))
        elif self.kind == "encoding":
            text = path.read_bytes().decode("utf-8", errors="replace")
            path.write_bytes(text.encode(self.arg, errors="replace"))
        elif self.kind == "text":  # replace the n-th number (or token) of the text
            self._text(path)
        elif self.kind == "csv":
            self._csv(path)
        elif self.kind == "toml":
            self._toml(path)
        elif self.kind == "image":
            path.write_bytes(self.arg)
        else:  # pragma: no cover
            raise ValueError(self.kind)

    def _text(self, path: Path) -> None:
        which, value = self.arg
        text = path.read_text(encoding="utf-8", errors="replace")
        tokens = list(re.finditer(r"-?\d+(\.\d*)?(e[-+]?\d+)?|\b[a-z_]+\b", text))
        if not tokens:
            return
        m = tokens[which % len(tokens)]
        path.write_text(text[:m.start()] + value + text[m.end():], encoding="utf-8")

    def _csv(self, path: Path) -> None:
        op, a, b, value = self.arg
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
        if not lines:
            return
        rows = [line.split(",") for line in lines]
        r = a % len(rows)
        if op == "cell":
            c = b % len(rows[r])
            rows[r][c] = value
        elif op == "drop_column":
            c = b % len(rows[0])
            rows = [row[:c] + row[c + 1:] for row in rows]
        elif op == "drop_row":
            del rows[r]
        elif op == "dup_row":
            rows.insert(r, list(rows[r]))
        elif op == "swap_rows":
            s = b % len(rows)
            rows[r], rows[s] = rows[s], rows[r]
        elif op == "extra_cell":
            rows[r].append(value)
        path.write_text("\n".join(",".join(row) for row in rows) + "\n", encoding="utf-8")

    def _toml(self, path: Path) -> None:
        op, pick, value = self.arg
        try:
            doc = tomlkit.parse(path.read_text(encoding="utf-8"))
        except Exception:
            return  # already broken by an earlier mutation
        slots = []

        def walk(node, trail):
            items = node.items() if isinstance(node, dict) else enumerate(node)
            for k, v in items:
                slots.append((node, k))
                if isinstance(v, (dict, list)):
                    walk(v, trail + [k])

        walk(doc, [])
        if not slots:
            return
        node, key = slots[pick % len(slots)]
        if op == "delete":
            del node[key]
        else:
            try:
                node[key] = value
            except Exception:
                return  # a value tomlkit cannot write there
        try:
            path.write_text(tomlkit.dumps(doc), encoding="utf-8")
        except Exception:
            return


def _images():
    """Bytes of broken or odd images."""
    small = [
        cv2.imencode(".png", frame_image(3, (65, 48)))[1].tobytes(),      # another size
        cv2.imencode(".png", np.zeros((48, 64), np.uint8))[1].tobytes(),  # grey
        cv2.imencode(".png", np.zeros((48, 64, 4), np.uint8))[1].tobytes(),  # alpha
        cv2.imencode(".png", np.zeros((48, 64, 3), np.uint16))[1].tobytes(),  # 16-bit
        cv2.imencode(".jpg", frame_image(2))[1].tobytes()[:200],           # truncated JPEG
        b"\x89PNG\r\n\x1a\n" + bytes(50),                                   # PNG magic, no image
        b"\xff\xd8\xff\xe0" + bytes(100),                                   # JPEG magic, no image
        cv2.imencode(".png", np.zeros((1, 1, 3), np.uint8))[1].tobytes(),  # 1x1
    ]
    return st.sampled_from(small) | st.binary(max_size=300)


def mutation_for(file: str):
    """A strategy of mutations that make sense for `file`."""
    any_file = [
        st.just(Mutation(file, "delete")),
        st.just(Mutation(file, "empty")),
        st.just(Mutation(file, "folder")),
        st.builds(Mutation, st.just(file), st.just("garbage"), st.binary(max_size=200)),
        st.builds(Mutation, st.just(file), st.just("truncate"), st.floats(0.0, 1.0)),
        st.builds(Mutation, st.just(file), st.just("splice"),
                  st.tuples(st.floats(0.0, 1.0), st.binary(min_size=1, max_size=16))),
    ]
    suffix = Path(file).suffix.lower()
    text = suffix in (".toml", ".csv", ".yaml")
    if text:
        any_file += [
            st.builds(Mutation, st.just(file), st.just("encoding"),
                      st.sampled_from(["utf-16", "utf-32", "latin-1", "cp1252", "utf-8-sig"])),
            st.builds(Mutation, st.just(file), st.just("text"),
                      st.tuples(st.integers(0, 400), hostile_cell)),
        ]
    if suffix == ".csv":
        any_file.append(st.builds(Mutation, st.just(file), st.just("csv"), st.tuples(
            st.sampled_from(["cell", "cell", "cell", "drop_column", "drop_row", "dup_row",
                             "swap_rows", "extra_cell"]),
            st.integers(0, 50), st.integers(0, 50), hostile_cell)))
    if suffix == ".toml":
        any_file.append(st.builds(Mutation, st.just(file), st.just("toml"), st.tuples(
            st.sampled_from(["set", "set", "set", "delete"]), st.integers(0, 300), _toml_value())))
    if suffix in (".png", ".jpg"):
        any_file.append(st.builds(Mutation, st.just(file), st.just("image"), _images()))
    return st.one_of(*any_file)


def mutations(files: list[str], max_size: int = 3):
    """1 to `max_size` mutations of the given files (each may hit a different file)."""
    return st.lists(st.sampled_from(files).flatmap(mutation_for), min_size=1, max_size=max_size)


def copy_session(src: Path, dest: Path) -> Path:
    if dest.exists():
        shutil.rmtree(dest)
    return Path(shutil.copytree(src, dest))


__all__ = ["Mutation", "base_session", "copy_session", "examples", "long_mode", "mutations",
           "session_files", "write_video"]
