"""Rows sent as columns: each frame's instances come back at that frame, empty rows too."""

import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from scara_view.rerun_log.columns import RowColumns


def _rows(path, entity):
    chunks = RrdReader(path).stream().filter(content=entity, is_static=False).to_chunks()
    t = pa.Table.from_batches([c.to_record_batch() for c in chunks])
    return sorted(t.to_pylist(), key=lambda r: r["frame"])


def test_rows_of_any_length_come_back_at_their_frames(tmp_path):
    path = tmp_path / "c.rrd"
    rec = rr.RecordingStream("scara-view-columns")
    rec.save(path)
    labels = RowColumns(rec, "labels", rr.Points2D, {"positions": 2, "labels": None}, max_rows=2)
    rings = RowColumns(rec, "rings", rr.LineStrips2D, {"strips": None})
    rows = [[(1.0, 2.0), (3.0, 4.0)], [], [(5.0, 6.0)]]
    for i, pts in enumerate(rows):
        labels.add(10 + i, 0.5 * i, positions=pts, labels=[f"p{i}{k}" for k in range(len(pts))])
        rings.add(10 + i, 0.5 * i, strips=[np.full((3, 2), float(i))] * len(pts))
    labels.flush()  # max_rows=2 sent the first two already; this sends the third
    rings.flush()
    rec.flush()
    rec.disconnect()
    got = _rows(path, "/labels")
    assert [r["frame"] for r in got] == [10, 11, 12]
    assert [r["Points2D:positions"] for r in got] == [[[1.0, 2.0], [3.0, 4.0]], [], [[5.0, 6.0]]]
    assert [r["Points2D:labels"] for r in got] == [["p00", "p01"], [], ["p20"]]
    strips = [r["LineStrips2D:strips"] for r in _rows(path, "/rings")]
    assert [len(s) for s in strips] == [2, 0, 1]
    assert strips[2] == [[[2.0, 2.0]] * 3]


def test_a_row_whose_fields_disagree_is_refused():
    rec = rr.RecordingStream("scara-view-columns")
    cols = RowColumns(rec, "x", rr.Points2D, {"positions": 2, "labels": None})
    with pytest.raises(ValueError, match="labels has 1 instances, not 2"):
        cols.add(0, 0.0, positions=[(0, 0), (1, 1)], labels=["a"])
