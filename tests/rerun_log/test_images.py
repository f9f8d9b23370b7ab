"""Encoded images logged without copying their bytes (rerun_log/images.py)."""

import numpy as np
import pyarrow as pa
import rerun as rr
from rerun.chunk import RrdReader

from scara_view.rerun_log.images import BLOB_TYPE, blob_array, encoded_image


def test_the_blob_type_is_rerun_s():
    # Were it not (a new rerun-sdk), Rerun would convert the blob again: copy it, or refuse it.
    assert BLOB_TYPE == rr.components.BlobBatch._ARROW_DATATYPE


def test_the_blob_is_the_bytes_themselves():
    data = bytes(range(256)) * 40
    blob = blob_array(data)
    assert blob.type == BLOB_TYPE
    assert blob.values.buffers()[1].address == pa.py_buffer(data).address  # no copy
    img = encoded_image(data)
    batch = img.as_component_batches()[0].as_arrow_array()
    assert batch.values.buffers()[1].address == pa.py_buffer(data).address


def test_a_buffer_of_wider_items_is_its_bytes():
    words = np.arange(6, dtype=np.uint32)
    assert len(blob_array(words).values) == 24


def test_it_reads_back_as_the_bytes_and_media_type_logged(tmp_path):
    path = tmp_path / "i.rrd"
    rec = rr.RecordingStream("scara-view-images")
    rec.save(path)
    frames = [b"\xff\xd8" + bytes([i]) * (1000 + i) + b"\xff\xd9" for i in range(3)]
    for i, data in enumerate(frames):
        rec.set_time("frame", sequence=i)
        rec.log("camera/image", encoded_image(data))
    rec.set_time("frame", sequence=3)
    rec.log("camera/png", encoded_image(b"\x89PNG", media_type="image/png"))
    rec.flush()
    rec.disconnect()
    chunks = RrdReader(path).stream().filter(content="/camera/**", is_static=False).to_chunks()
    got = {}
    for c in chunks:
        t = pa.Table.from_batches([c.to_record_batch()])
        names = [n for n in t.column_names if n == "frame" or n.startswith("EncodedImage:")]
        got.update({r["frame"]: r for r in t.select(names).to_pylist()})
    for i, data in enumerate(frames):
        assert bytes(got[i]["EncodedImage:blob"][0]) == data
        assert got[i]["EncodedImage:media_type"] == ["image/jpeg"]
    assert got[3]["EncodedImage:media_type"] == ["image/png"]
