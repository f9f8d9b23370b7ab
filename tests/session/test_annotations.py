"""annotations.csv: marker pixels by frame; unknown markers and frames are errors naming the row."""

from __future__ import annotations

import numpy as np
import pytest

from scara_view.session import SessionError
from scara_view.session.annotations import read_annotations

NAMES = ("base", "elbow", "tip")
FILES = ["f0.png", "f1.png", "f2.png"]


def _write(tmp_path, text):
    p = tmp_path / "annotations.csv"
    p.write_text(text, encoding="utf-8")
    return p


def test_reads_by_frame_and_marker(tmp_path):
    p = _write(tmp_path, "\ufefffile, marker ,u,v,who\r\nf0.png,tip,1.5,2\r\n"
                         "frames/f0.png,base,3,4,me\r\nf2.png,elbow,5,6,\r\n")
    ann = read_annotations(p, NAMES, FILES)
    assert set(ann) == {"f0.png", "f2.png"}
    np.testing.assert_array_equal(ann["f0.png"]["tip"], [1.5, 2.0])
    np.testing.assert_array_equal(ann["f0.png"]["base"], [3.0, 4.0])
    assert set(ann["f2.png"]) == {"elbow"}


def test_unknown_frames_kept_when_asked(tmp_path):
    p = _write(tmp_path, "file,marker,u,v\nf0.png,tip,1,2\nf9.png,tip,1,2\n")
    ann = read_annotations(p, NAMES, FILES, unknown_frames="keep")
    assert set(ann) == {"f0.png", "f9.png"}


BAD = {
    "columns": ("file,name,x,y\n", ["needs columns file,marker,u,v"]),
    "unknown marker": ("file,marker,u,v\nf0.png,wrist,1,2\n", ["line 2", "wrist", "base, elbow"]),
    "unknown frame": ("file,marker,u,v\nf0.png,tip,1,2\nf7.png,tip,1,2\n",
                      ["line 3", "f7.png", "not a frame"]),
    "not a number": ("file,marker,u,v\nf0.png,tip,1,two\n", ["line 2", "'v'", "'two'"]),
    "nan": ("file,marker,u,v\nf0.png,tip,nan,2\n", ["line 2", "'u'", "not finite"]),
    "twice": ("file,marker,u,v\nf0.png,tip,1,2\nf0.png,tip,1,3\n",
              ["line 3", "twice", "line 2"]),
    "empty file cell": ("file,marker,u,v\n,tip,1,2\n", ["line 2", "'file' is empty"]),
}


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_bad_annotations(tmp_path, case):
    text, words = BAD[case]
    with pytest.raises(SessionError) as info:
        read_annotations(_write(tmp_path, text), NAMES, FILES)
    msg = str(info.value)
    assert "annotations.csv" in msg and "\n" not in msg
    for w in words:
        assert w in msg, f"{w!r} not in {msg!r}"
